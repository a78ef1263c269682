# mocastd's settings, handed to it as flags (see mocastd --help) through the
# Deployment's environment.
apiVersion: v1
kind: ConfigMap
metadata:
  name: mocastd
  labels:
    app.kubernetes.io/name: mocastd
data:
  MOCAST_DEFAULT_TIERS: "1000,4000,16000"
  MOCAST_MAX_STREAMS: "64"
  MOCAST_SUBSCRIBER_QUEUE: "2"
  MOCAST_QUALITY_WINDOW: "10"
