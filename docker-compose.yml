# Distributed tethernet: PostgreSQL for results, Redis as the Celery broker, a one-shot migration step,
# the API, and workers you can scale:  docker compose up --scale worker=4
# Only settings differ from the embedded mode (README, "Settings"). Redis keeps its queue on a volume with
# append-only persistence (README, "What each mode guarantees"); every long-running service restarts
# after a crash, and a worker that stops beating its heartbeat into the database is reported unhealthy.
x-tethernet-env: &tethernet-env
  TETHERNET_DATABASE_URL: postgresql+psycopg://tethernet:tethernet@postgres:5432/tethernet
  TETHERNET_BROKER_URL: redis://redis:6379/0
  TETHERNET_WORKER_CONCURRENCY: "2"
  # The API answers these Host names: the published port on this machine, and "api" inside the network.
  TETHERNET_ALLOWED_HOSTS: localhost,127.0.0.1,api

services:
  postgres:
    image: postgres:16
    environment:
      POSTGRES_USER: tethernet
      POSTGRES_PASSWORD: tethernet
      POSTGRES_DB: tethernet
    volumes:
      - pgdata:/var/lib/postgresql/data
    restart: unless-stopped
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U tethernet -d tethernet"]
      interval: 2s
      timeout: 3s
      retries: 30

  redis:
    image: redis:7
    command: ["redis-server", "--appendonly", "yes", "--appendfsync", "everysec", "--dir", "/data"]
    volumes:
      - redisdata:/data
    restart: unless-stopped
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 2s
      timeout: 3s
      retries: 30

  migrate:
    build: .
    image: tethernet:latest
    command: ["tethernet", "db", "upgrade"]
    environment: *tethernet-env
    depends_on:
      postgres:
        condition: service_healthy
    restart: "no"

  api:
    image: tethernet:latest
    command: ["tethernet", "serve", "--host", "0.0.0.0", "--port", "8000", "--workers", "2"]
    environment:
      <<: *tethernet-env
      TETHERNET_AUTH: required
      TETHERNET_ADMIN_KEY: ${TETHERNET_ADMIN_KEY:?set TETHERNET_ADMIN_KEY to an admin API key of 20+ characters}
    ports:
      - "8000:8000"
    restart: unless-stopped
    depends_on:
      migrate:
        condition: service_completed_successfully
      redis:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/v1/health/ready')"]
      interval: 5s
      timeout: 5s
      retries: 12

  worker:
    image: tethernet:latest
    command: ["tethernet", "worker"]
    environment: *tethernet-env
    depends_on:
      migrate:
        condition: service_completed_successfully
      redis:
        condition: service_healthy
    restart: unless-stopped
    healthcheck:
      test: ["CMD", "tethernet", "worker", "--healthcheck"]
      interval: 15s
      timeout: 10s
      start_period: 60s
      retries: 3
    stop_grace_period: 60s

volumes:
  pgdata:
  redisdata:
