# The study server with PostgreSQL (docs/deployment.md). First: cp .env.example .env, fill it
# in, then `docker compose up -d --build`. The app is published on 127.0.0.1 only: put a
# reverse proxy with HTTPS in front of it.
services:
  db:
    image: postgres:16-alpine
    restart: unless-stopped
    environment:
      POSTGRES_USER: study
      POSTGRES_DB: study
      POSTGRES_PASSWORD: ${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD in .env}
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD", "pg_isready", "-U", "study", "-d", "study"]
      interval: 5s
      timeout: 3s
      retries: 10
      start_period: 10s

  # one-shot: brings the schema to the newest migration, then exits; the app waits for it
  migrate:
    build: .
    image: mixed-initiative-study:latest
    command: ["python", "-m", "alembic", "-c", "alembic.ini", "upgrade", "head"]
    environment:
      STUDY_DATABASE_URL: postgresql+psycopg://study:${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD in .env}@db:5432/study
    depends_on:
      db:
        condition: service_healthy
    restart: "no"

  app:
    build: .
    image: mixed-initiative-study:latest
    restart: unless-stopped
    env_file: .env
    environment:
      # the database is the db service whatever .env says (that line is for running
      # without Docker)
      STUDY_DATABASE_URL: postgresql+psycopg://study:${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD in .env}@db:5432/study
      STUDY_ENVIRONMENT: production
      # robot decisions run on the decisions service (scale it: docker compose up -d
      # --scale decisions=N), through the redis service
      STUDY_DECISION_ENGINE: celery
      STUDY_CELERY_BROKER_URL: redis://redis:6379/0
    ports:
      - "127.0.0.1:${STUDY_PORT:-8000}:8000"
    depends_on:
      db:
        condition: service_healthy
      migrate:
        condition: service_completed_successfully
      redis:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/health', timeout=2)"]
      interval: 10s
      timeout: 3s
      retries: 3
      start_period: 30s

  # the broker between the app and the decision workers; it keeps nothing on disk (a lost
  # decision is answered by the fallback, never stored)
  redis:
    image: redis:7-alpine
    restart: unless-stopped
    command: ["redis-server", "--save", "", "--appendonly", "no"]
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 3s
      retries: 10

  # robot decisions: one process per core each; more machines or replicas add capacity
  decisions:
    build: .
    image: mixed-initiative-study:latest
    restart: unless-stopped
    command: ["python", "-m", "backend", "decision-worker"]
    environment:
      STUDY_CELERY_BROKER_URL: redis://redis:6379/0
    depends_on:
      redis:
        condition: service_healthy

volumes:
  pgdata:
