# Prometheus scrape configuration for mocastd's metrics endpoint
# (mocastd --metrics-listen, default 127.0.0.1:9464, path /metrics).
# Check it with: promtool check config deploy/prometheus.yml
global:
  scrape_interval: 5s
  evaluation_interval: 15s

scrape_configs:
  - job_name: mocastd
    metrics_path: /metrics
    static_configs:
      - targets: ["127.0.0.1:9464"]
        labels:
          service: mocast
