# mocast with Prometheus and Grafana, for podman compose or docker compose:
#
#   scripts/image                       # builds localhost/mocast:dev
#   podman compose -f deploy/compose.yaml up -d    # or: docker compose ...
#   open http://localhost:3000/d/mocast-quality    # the dashboard (anonymous view)
#
# Services: mocastd (gRPC on 50051, /metrics on 9464), Prometheus with the
# repo's deploy/prometheus.yml and deploy/alerts.yml (on 9090), Grafana with
# the provisioned datasource and dashboard (on 3000), a synthetic publisher
# and a subscriber so that every panel has data at once. `--profile cluster`
# adds a NATS server for the cluster relay.
#
# Prometheus reads the repo's prometheus.yml and alerts.yml; its target file
# is compose/targets.yml (mocastd:9464) in place of targets/mocastd.yml.
# Debian 12's podman-compose (1.0.3) ignores profiles and starts nats too.
name: mocast

services:
  mocastd:
    image: localhost/mocast:dev
    build:
      context: ..
      dockerfile: deploy/Dockerfile
    command: ["--listen", "0.0.0.0:50051", "--metrics-listen", "0.0.0.0:9464"]
    ports:
      - "50051:50051"   # gRPC: MotionService, grpc.health.v1, reflection
      - "9464:9464"     # mocastd's /metrics
    restart: unless-stopped

  prometheus:
    image: docker.io/prom/prometheus:v2.42.0
    depends_on: [mocastd]
    ports:
      - "9090:9090"
    command:
      - --config.file=/etc/prometheus/prometheus.yml
      - --storage.tsdb.path=/prometheus
      - --storage.tsdb.retention.time=7d
      - --web.listen-address=0.0.0.0:9090
    volumes:
      - ./prometheus.yml:/etc/prometheus/prometheus.yml:ro
      - ./alerts.yml:/etc/prometheus/alerts.yml:ro
      - ./compose/targets.yml:/etc/prometheus/targets/mocastd.yml:ro
      - prometheus-data:/prometheus
    restart: unless-stopped

  grafana:
    image: docker.io/grafana/grafana-oss:10.2.3
    depends_on: [prometheus]
    ports:
      - "3000:3000"
    environment:
      GF_AUTH_ANONYMOUS_ENABLED: "true"
      GF_AUTH_ANONYMOUS_ORG_ROLE: Viewer
      GF_DASHBOARDS_DEFAULT_HOME_DASHBOARD_PATH: /var/lib/grafana/dashboards/mocast-quality.json
    volumes:
      - ./grafana/provisioning:/etc/grafana/provisioning:ro
      - ./grafana/dashboards:/var/lib/grafana/dashboards:ro
      - grafana-data:/var/lib/grafana
    restart: unless-stopped

  # The synthetic source of chapter 5 (dance), endless, at the server's
  # default ladder (1, 4 and 16 kbit/s).
  publisher:
    image: localhost/mocast:dev
    depends_on: [mocastd]
    entrypoint: ["/usr/local/bin/mocast"]
    command: ["ingest", "--server", "mocastd:50051", "--stream", "synthetic-dance",
              "--synthetic", "dance"]
    restart: on-failure

  # One subscriber at 4 kbit/s, so that subscribers, sent bytes and the
  # ingest-to-send latency have data.
  subscriber:
    image: localhost/mocast:dev
    depends_on: [mocastd]
    entrypoint: ["/usr/local/bin/mocast"]
    command: ["play", "--server", "mocastd:50051", "--stream", "synthetic-dance",
              "--rate", "4000", "--wait"]
    restart: on-failure

  # For a cluster of mocastd nodes (the cluster relay speaks NATS):
  # podman compose -f deploy/compose.yaml --profile cluster up -d
  nats:
    image: docker.io/library/nats:2.9
    profiles: ["cluster"]
    command: ["--http_port", "8222"]
    ports:
      - "4222:4222"
      - "8222:8222"
    restart: unless-stopped

volumes:
  prometheus-data:
  grafana-data:
