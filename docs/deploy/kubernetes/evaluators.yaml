# The evaluator fleet (docs/deploy.md): a Deployment of stateless
# `evod evaluator`s and a headless Service, whose DNS name resolves to every
# ready pod, for the coordinator's gRPC round_robin balancing.
apiVersion: v1
kind: Service
metadata:
  name: evaluators
  namespace: evo
spec:
  clusterIP: None   # headless: one DNS record per pod, balanced by gRPC itself
  selector:
    app: evo-evaluator
  ports:
    - name: grpc
      port: 50052
      targetPort: grpc
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: evo-evaluator
  namespace: evo
spec:
  replicas: 4
  selector:
    matchLabels:
      app: evo-evaluator
  template:
    metadata:
      labels:
        app: evo-evaluator
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9464"
    spec:
      # SIGTERM: the evaluator reports NOT_SERVING, coordinators stop sending,
      # batches in flight finish within 2 s.
      terminationGracePeriodSeconds: 10
      containers:
        - name: evaluator
          image: evo:latest
          command: ["evod", "evaluator", "--listen", "0.0.0.0:50052",
                    "--token-file", "/etc/evo/fleet-token",
                    "--metrics", "0.0.0.0:9464"]
          ports:
            - name: grpc
              containerPort: 50052
            - name: metrics
              containerPort: 9464
          # Kubernetes' gRPC probes call grpc.health.v1.Health/Check.
          readinessProbe:
            grpc:
              port: 50052
            periodSeconds: 5
          livenessProbe:
            grpc:
              port: 50052
            periodSeconds: 10
            failureThreshold: 6
          resources:
            # Whole cores: one evaluation thread per core (--workers defaults
            # to the cores the container sees).
            requests:
              cpu: "2"
              memory: 512Mi
            limits:
              cpu: "2"
              memory: 2Gi
          volumeMounts:
            - name: fleet-token
              mountPath: /etc/evo
              readOnly: true
      volumes:
        - name: fleet-token
          secret:
            secretName: evo-fleet-token
            defaultMode: 0400
