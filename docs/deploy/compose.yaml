# evo on one machine: a coordinator and a fleet of two evaluators
# (docs/deploy.md).
#
#   (umask 077; openssl rand -hex 32 > docs/deploy/fleet-token)   # once
#   docker compose -f docs/deploy/compose.yaml up --scale evaluator=2
#
# The image is built from this repository (docs/deploy.md, "The image"). The
# coordinator keeps its SQLite database on the evo-data volume; evaluators keep
# nothing. The service name "evaluator" resolves to every replica's address,
# and the coordinator's gRPC DNS resolver balances over all of them.
# tests/deploy_test.py runs these command lines as processes on loopback.
name: evo

services:
  evaluator:
    image: evo:latest
    command: ["evod", "evaluator", "--listen", "0.0.0.0:50052",
              "--token-file", "/run/secrets/fleet-token",
              "--metrics", "0.0.0.0:9464"]
    deploy:
      replicas: 2
    secrets: [fleet-token]
    restart: unless-stopped
    stop_grace_period: 10s

  coordinator:
    image: evo:latest
    command: ["evod", "--db", "/var/lib/evo/evo.db",
              "--listen", "0.0.0.0:50051",
              "--http", "0.0.0.0:8080",
              "--evaluators", "dns:///evaluator:50052",
              "--evaluator-token-file", "/run/secrets/fleet-token",
              "--metrics", "0.0.0.0:9464"]
    depends_on: [evaluator]
    ports:
      - "127.0.0.1:50051:50051"   # the gRPC API, for evo and the clients
      - "127.0.0.1:8080:8080"     # the studio and the JSON API
      - "127.0.0.1:9464:9464"     # the coordinator's metrics
    volumes:
      - evo-data:/var/lib/evo
    secrets: [fleet-token]
    restart: unless-stopped
    stop_grace_period: 10s

volumes:
  evo-data:

secrets:
  fleet-token:
    file: ./fleet-token
