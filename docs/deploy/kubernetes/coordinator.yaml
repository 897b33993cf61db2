# The coordinator (docs/deploy.md): one evod holding the populations in SQLite
# on a PersistentVolume, sending its batches to the evaluators' Service. One
# replica, replaced with Recreate: one server owns the database file.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: evo-data
  namespace: evo
spec:
  accessModes: [ReadWriteOnce]
  resources:
    requests:
      storage: 20Gi
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: evo-coordinator
  namespace: evo
spec:
  replicas: 1
  strategy:
    type: Recreate   # never two evods on one database file
  selector:
    matchLabels:
      app: evo-coordinator
  template:
    metadata:
      labels:
        app: evo-coordinator
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9464"
    spec:
      terminationGracePeriodSeconds: 30
      containers:
        - name: coordinator
          image: evo:latest
          command: ["evod", "--db", "/var/lib/evo/evo.db",
                    "--listen", "0.0.0.0:50051",
                    "--http", "0.0.0.0:8080",
                    "--evaluators", "dns:///evaluators.evo.svc.cluster.local:50052",
                    "--evaluator-token-file", "/etc/evo/fleet-token",
                    "--metrics", "0.0.0.0:9464"]
          ports:
            - name: grpc
              containerPort: 50051
            - name: http
              containerPort: 8080
            - name: metrics
              containerPort: 9464
          readinessProbe:
            grpc:
              port: 50051
            periodSeconds: 5
          resources:
            requests:
              cpu: "2"
              memory: 1Gi
          volumeMounts:
            - name: data
              mountPath: /var/lib/evo
            - name: fleet-token
              mountPath: /etc/evo
              readOnly: true
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: evo-data
        - name: fleet-token
          secret:
            secretName: evo-fleet-token
            defaultMode: 0400
---
apiVersion: v1
kind: Service
metadata:
  name: evo
  namespace: evo
spec:
  selector:
    app: evo-coordinator
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
    - name: http
      port: 8080
      targetPort: http
