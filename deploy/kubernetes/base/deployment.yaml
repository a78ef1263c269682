apiVersion: apps/v1
kind: Deployment
metadata:
  name: mocastd
  labels:
    app.kubernetes.io/name: mocastd
    app.kubernetes.io/part-of: mocast
spec:
  # One replica: streams live in one process's memory (a cluster of nodes
  # shares them over NATS once the cluster relay is configured).
  replicas: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: mocastd
  template:
    metadata:
      labels:
        app.kubernetes.io/name: mocastd
        app.kubernetes.io/part-of: mocast
    spec:
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: mocastd
          image: localhost/mocast:dev
          imagePullPolicy: IfNotPresent
          args:
            - --listen=0.0.0.0:50051
            - --metrics-listen=0.0.0.0:9464
            - --default-tiers=$(MOCAST_DEFAULT_TIERS)
            - --max-streams=$(MOCAST_MAX_STREAMS)
            - --subscriber-queue=$(MOCAST_SUBSCRIBER_QUEUE)
            - --quality-window=$(MOCAST_QUALITY_WINDOW)
          envFrom:
            - configMapRef:
                name: mocastd
          ports:
            - name: grpc
              containerPort: 50051
              protocol: TCP
            - name: metrics
              containerPort: 9464
              protocol: TCP
          # Kubernetes' own gRPC probes (grpc.health.v1.Health/Check) on the
          # server as a whole (service "", the name mocastd's health service
          # knows): NOT_SERVING from the start of its shutdown.
          livenessProbe:
            grpc:
              port: 50051
              service: ""
            initialDelaySeconds: 5
            periodSeconds: 10
            timeoutSeconds: 5
            failureThreshold: 3
          readinessProbe:
            grpc:
              port: 50051
              service: ""
            periodSeconds: 5
            timeoutSeconds: 5
            failureThreshold: 2
          # ESTIMATE, not yet the load benchmark's figures (bench/, being
          # measured): mocastd used 0.046 core and 25 MiB RSS for 4 streams
          # (the 120 Hz CMU clip, 3 tiers each) with 4 subscribers, over 30 s
          # (RelWithDebInfo, a loaded 2-core machine); about 0.012 core and
          # 1 MiB per stream. Replace with the benchmark's per-stream cost
          # times your stream count.
          resources:
            requests:
              cpu: 100m
              memory: 64Mi
            limits:
              memory: 512Mi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
      terminationGracePeriodSeconds: 15
