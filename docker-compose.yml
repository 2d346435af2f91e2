# VesselMotion, production set-up: PostgreSQL + Redis + the API + N workers.
#
#   cp .env.example .env        # then fill in POSTGRES_PASSWORD and VM_SECRET_KEY
#   docker compose up -d --build
#   docker compose up -d --scale worker=4
#
# The API migrates the database before it serves. http://localhost:8000/api/health says
# "ok" for the database and the queue once a worker answers.

x-app: &app
  build:
    context: .
    dockerfile: Dockerfile
  image: vesselmotion:latest
  env_file: .env
  environment:
    VM_ENVIRONMENT: production
    VM_DATA_DIR: /data
    VM_DATABASE_URL: postgresql+psycopg://vesselmotion:${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD in .env}@postgres:5432/vesselmotion
    VM_BROKER_URL: redis://redis:6379/0
    VM_RESULT_BACKEND: redis://redis:6379/1
    VM_REDIS_URL: redis://redis:6379/2
  volumes:
    - vmdata:/data
  depends_on:
    postgres:
      condition: service_healthy
    redis:
      condition: service_healthy
  restart: unless-stopped

services:
  postgres:
    image: postgres:15
    environment:
      POSTGRES_USER: vesselmotion
      POSTGRES_DB: vesselmotion
      POSTGRES_PASSWORD: ${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD in .env}
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U vesselmotion -d vesselmotion"]
      interval: 5s
      timeout: 5s
      retries: 20
    restart: unless-stopped

  redis:
    image: redis:7
    command: ["redis-server", "--appendonly", "yes"]
    volumes:
      - redisdata:/data
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 5s
      retries: 20
    restart: unless-stopped

  api:
    <<: *app
    command: ["sh", "-c", "alembic upgrade head && exec vesselmotion serve --host 0.0.0.0 --port 8000"]
    ports:
      - "8000:8000"
    healthcheck:
      # 200 only when the database is migrated and a worker answered a ping.
      test: ["CMD", "python", "-c", "import urllib.request as u; u.urlopen('http://127.0.0.1:8000/api/health', timeout=10)"]
      interval: 30s
      timeout: 15s
      start_period: 30s
      retries: 3

  worker:
    # No container_name and no ports: `--scale worker=N` starts N of these.
    <<: *app
    command: ["celery", "-A", "vesselmotion.workers.celery_app", "worker", "--loglevel", "INFO", "--concurrency", "1"]
    healthcheck:
      test: ["CMD-SHELL", "celery -A vesselmotion.workers.celery_app inspect ping --destination celery@$$HOSTNAME --timeout 10"]
      interval: 30s
      timeout: 20s
      start_period: 30s
      retries: 3

  streams:
    # Live camera streams (RTSP / MJPEG): each stream is held by one of these processes
    # through a lease in Redis, so several may run; they resume every live stream on start.
    <<: *app
    command: ["vesselmotion", "streams", "run"]
    healthcheck:
      # No port to ask: healthy while the 'vesselmotion streams run' process is alive.
      test: ["CMD", "python", "-c", "import os,sys; sys.exit(0 if any(b'streams' in open('/proc/%s/cmdline' % p, 'rb').read() for p in os.listdir('/proc') if p.isdigit()) else 1)"]
      interval: 30s
      timeout: 10s
      start_period: 30s
      retries: 3

volumes:
  pgdata:
  redisdata:
  vmdata:
