# Grafana dashboard provisioning: every JSON file of deploy/grafana/dashboards
# (mounted at /var/lib/grafana/dashboards), in the folder "mocast".
apiVersion: 1
providers:
  - name: mocast
    folder: mocast
    type: file
    disableDeletion: true
    allowUiUpdates: false
    options:
      path: /var/lib/grafana/dashboards
