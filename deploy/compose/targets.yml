# mocastd in compose.yaml (service mocastd, --metrics-listen 0.0.0.0:9464).
- targets: ["mocastd:9464"]
  labels:
    service: mocast
