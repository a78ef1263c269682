# Prometheus scrape configuration for mocastd's metrics endpoint
# (mocastd --metrics-listen, default 127.0.0.1:9464, path /metrics).
# The targets are in targets/*.yml beside this file (targets/mocastd.yml:
# 127.0.0.1:9464; compose.yaml mounts compose/targets.yml over it), the
# alert rules in alerts.yml.
# Check it with: promtool check config deploy/prometheus.yml
global:
  scrape_interval: 5s
  evaluation_interval: 15s

rule_files:
  - alerts.yml

scrape_configs:
  - job_name: mocastd
    metrics_path: /metrics
    file_sd_configs:
      - files: ["targets/*.yml"]
        refresh_interval: 1m
