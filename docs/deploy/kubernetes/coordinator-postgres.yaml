# The coordinator on PostgreSQL (docs/deploy.md), instead of coordinator.yaml:
# evod's store is a PostgreSQL 15 database run outside this cluster (a managed
# service or your own server), reached through the ExternalName Service
# "postgres". Set externalName to your database server's DNS name, and make
# the Secret evo-postgres with its password and CA certificate:
#   kubectl -n evo create secret generic evo-postgres \
#       --from-literal=password=... --from-file=ca.crt=server-ca.pem
# libpq reads the password from PGPASSWORD, so it is in no command line, and
# verify-full checks the server's certificate against that CA and its name.
# Several replicas share the database (--shared-db): each drives the
# populations whose lease it holds and answers every call; a pod that stops
# releases its leases and another takes its runs over at once, and one that
# dies loses them after --lease-ms (10 s). So pods are replaced one at a
# time (RollingUpdate), with no gap in service. See docs/deploy.md for how
# many coordinators one database keeps up with.
apiVersion: v1
kind: Service
metadata:
  name: postgres
  namespace: evo
spec:
  type: ExternalName
  externalName: postgres.example.internal
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: evo-coordinator
  namespace: evo
spec:
  replicas: 2
  strategy:
    type: RollingUpdate
    rollingUpdate:
      maxUnavailable: 0
      maxSurge: 1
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
          command: ["evod",
                    "--db", "postgresql://evo@postgres.evo.svc.cluster.local:5432/evo?sslmode=verify-full&sslrootcert=/etc/evo-postgres/ca.crt",
                    "--shared-db",
                    "--listen", "0.0.0.0:50051",
                    "--http", "0.0.0.0:8080",
                    "--evaluators", "dns:///evaluators.evo.svc.cluster.local:50052",
                    "--evaluator-token-file", "/etc/evo/fleet-token",
                    "--metrics", "0.0.0.0:9464"]
          env:
            - name: PGPASSWORD
              valueFrom:
                secretKeyRef:
                  name: evo-postgres
                  key: password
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
              memory: 512Mi
          volumeMounts:
            - name: fleet-token
              mountPath: /etc/evo
              readOnly: true
            - name: postgres-ca
              mountPath: /etc/evo-postgres
              readOnly: true
      volumes:
        - name: fleet-token
          secret:
            secretName: evo-fleet-token
            defaultMode: 0400
        - name: postgres-ca
          secret:
            secretName: evo-postgres
            items:
              - key: ca.crt
                path: ca.crt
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
