# One uavplan service on one host. From the repo root:
#   docker compose -p uavplan -f docker/compose.yaml up --build -d
#   curl -fsS http://127.0.0.1:8000/healthz
# Offline hosts: build the image first as docker/README.md shows, then
#   UAVPLAN_IMAGE=localhost/uavplan:latest docker compose -f docker/compose.yaml up -d --no-build
# For more than one machine use the Kubernetes manifests in docker/k8s/.

services:
  uavplan:
    image: ${UAVPLAN_IMAGE:-uavplan:latest}
    build:
      context: ..
      dockerfile: docker/Dockerfile
      args:
        RUST_IMAGE: ${RUST_IMAGE:-docker.io/library/rust:1-slim-bookworm}
        PYTHON_IMAGE: ${PYTHON_IMAGE:-docker.io/library/python:3.11-slim-bookworm}
        WHEEL_SOURCE: build
    ports:
      - "${UAVPLAN_HOST_PORT:-8000}:8000"
    environment:
      UAVPLAN_PORT: "8000"
      UAVPLAN_WORKERS: ${UAVPLAN_WORKERS:-2}
      UAVPLAN_LOG_LEVEL: ${UAVPLAN_LOG_LEVEL:-info}
      # Concurrent solves per worker; keep workers x threads near the CPU limit below.
      UAVPLAN_SOLVER_THREADS: ${UAVPLAN_SOLVER_THREADS:-1}
      # Passed through from the shell only when set there; unset means no key required.
      UAVPLAN_API_KEY:
    user: "10001:10001"
    read_only: true
    tmpfs:
      - /tmp
    cap_drop:
      - ALL
    security_opt:
      - no-new-privileges:true
    restart: unless-stopped
    stop_grace_period: 25s
    healthcheck:
      test:
        - CMD
        - python3
        - -c
        - "import sys, urllib.request as r; sys.exit(0 if r.urlopen('http://127.0.0.1:8000/healthz', timeout=2).status == 200 else 1)"
      interval: 10s
      timeout: 3s
      retries: 3
      start_period: 15s
    deploy:
      resources:
        limits:
          cpus: "2"
          memory: 1g
