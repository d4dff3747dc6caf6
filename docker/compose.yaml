# A two-node Embody cluster with Redis as the room directory.
#   docker compose -f docker/compose.yaml up --build      (or: podman-compose -f docker/compose.yaml up --build)
# Node 1 on http://localhost:8081, node 2 on http://localhost:8082; a client that joins a room owned
# by the other node is redirected there (EMBODY_PUBLIC_URL is the URL it is sent to: set it to the
# address browsers reach the node at, e.g. wss://node1.example.org/ws behind a TLS proxy).
name: embody

x-node: &node
  build:
    context: ..
    dockerfile: docker/Dockerfile
  image: embody-server:latest
  restart: unless-stopped
  depends_on:
    redis:
      condition: service_healthy
  # Own avatars instead of the bundled ones: uncomment (the folder must be readable by uid 10001).
  # volumes:
  #   - ../assets/avatars:/app/assets/avatars:ro
  healthcheck:
    test: ["CMD", "curl", "-fsS", "-o", "/dev/null", "http://127.0.0.1:8080/healthz"]
    interval: 10s
    timeout: 3s
    start_period: 30s
    retries: 3

services:
  redis:
    image: redis:7-bookworm
    # Reachable only on the compose network (no published port).
    command: ["redis-server", "--save", "", "--appendonly", "no", "--protected-mode", "no"]
    restart: unless-stopped
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 3s
      retries: 10

  node1:
    <<: *node
    environment:
      EMBODY_REDIS: redis:6379
      EMBODY_PUBLIC_URL: ws://localhost:8081/ws
      EMBODY_NODE_ID: node1
    ports:
      - "8081:8080"

  node2:
    <<: *node
    environment:
      EMBODY_REDIS: redis:6379
      EMBODY_PUBLIC_URL: ws://localhost:8082/ws
      EMBODY_NODE_ID: node2
    ports:
      - "8082:8080"
