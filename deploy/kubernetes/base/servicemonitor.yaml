# For the Prometheus Operator: scrape the Service's metrics port. Load the
# alert rules of deploy/alerts.yml with a PrometheusRule of the same groups.
apiVersion: monitoring.coreos.com/v1
kind: ServiceMonitor
metadata:
  name: mocastd
  labels:
    app.kubernetes.io/name: mocastd
    app.kubernetes.io/part-of: mocast
spec:
  selector:
    matchLabels:
      app.kubernetes.io/name: mocastd
  endpoints:
    - port: metrics
      path: /metrics
      interval: 5s
