# mocastd on this machine (its default --metrics-listen).
- targets: ["127.0.0.1:9464"]
  labels:
    service: mocast
