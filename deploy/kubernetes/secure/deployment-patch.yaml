# TLS and tokens on top of ../base/deployment.yaml. Kubernetes' gRPC probe speaks
# plaintext only, so with TLS the probes check the port by TCP instead.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: mocastd
spec:
  template:
    spec:
      containers:
        - name: mocastd
          args:
            - --listen=0.0.0.0:50051
            - --metrics-listen=0.0.0.0:9464
            - --default-tiers=$(MOCAST_DEFAULT_TIERS)
            - --max-streams=$(MOCAST_MAX_STREAMS)
            - --subscriber-queue=$(MOCAST_SUBSCRIBER_QUEUE)
            - --quality-window=$(MOCAST_QUALITY_WINDOW)
            - --auth-tokens=/etc/mocast/secret/tokens
            - --tls-cert=/etc/mocast/secret/tls.crt
            - --tls-key=/etc/mocast/secret/tls.key
            - --tls-client-ca=/etc/mocast/secret/ca.crt
          livenessProbe:
            grpc: null
            tcpSocket:
              port: grpc
          readinessProbe:
            grpc: null
            tcpSocket:
              port: grpc
          volumeMounts:
            - name: secret
              mountPath: /etc/mocast/secret
              readOnly: true
      volumes:
        - name: secret
          secret:
            secretName: mocastd-secret
            defaultMode: 0440
