apiVersion: v1
kind: Service
metadata:
  name: mocastd
  labels:
    app.kubernetes.io/name: mocastd
    app.kubernetes.io/part-of: mocast
spec:
  selector:
    app.kubernetes.io/name: mocastd
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
      protocol: TCP
      appProtocol: grpc
    - name: metrics
      port: 9464
      targetPort: metrics
      protocol: TCP
