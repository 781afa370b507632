# HNE Lab distributed: Postgres and Redis, the API (runs the migrations, then serves) and
# workers. `docker compose up --scale worker=4`; workers on other machines need only
# `hne worker` with the same REDIS_URL and DATABASE_URL (see the README).
services:
  postgres:
    image: postgres:16
    environment:
      POSTGRES_USER: hne
      POSTGRES_PASSWORD: hne
      POSTGRES_DB: hne
    volumes:
      - postgres-data:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U hne"]
      interval: 5s
      retries: 10

  redis:
    image: redis:7
    command: ["redis-server", "--save", "", "--appendonly", "no"]

  api:
    build: .
    # Two API processes on one port; each follows every change (Redis and Postgres notify
    # them, backend/feed.py), so a live stream on either sees what any worker stores.
    command: ["serve", "--host", "0.0.0.0", "--port", "8000", "--workers", "2"]
    environment:
      DATABASE_URL: postgresql+psycopg://hne:hne@postgres:5432/hne
      REDIS_URL: redis://redis:6379/0
      HNE_API_TOKEN: ${HNE_API_TOKEN:-}
    ports:
      - "8000:8000"
    depends_on:
      postgres:
        condition: service_healthy
      redis:
        condition: service_started

  worker:
    build: .
    command: ["worker"]
    environment:
      DATABASE_URL: postgresql+psycopg://hne:hne@postgres:5432/hne
      REDIS_URL: redis://redis:6379/0
    deploy:
      replicas: 2
    depends_on:
      - api

volumes:
  postgres-data:
