# Grafana datasource provisioning: the compose file's Prometheus (service
# prometheus, port 9090).
apiVersion: 1
datasources:
  - name: Prometheus
    uid: mocast-prometheus
    type: prometheus
    access: proxy
    url: http://prometheus:9090
    isDefault: true
    jsonData:
      timeInterval: 5s
