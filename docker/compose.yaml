# One PostgreSQL, one API process and two worker processes sharing a results volume.
#   docker compose -f docker/compose.yaml up --build -d
#   docker compose -f docker/compose.yaml exec api grainflow-server admin user add admin --admin
name: grainflow

x-server: &server
  build:
    context: ..
    dockerfile: docker/Dockerfile
  image: grainflow-server:latest
  restart: unless-stopped
  volumes:
    - results:/data
  depends_on:
    postgres:
      condition: service_healthy

x-env: &env
  DATABASE_URL: postgres://grainflow:grainflow@postgres:5432/grainflow
  GRAINFLOW_DATA_DIR: /data
  GRAINFLOW_LISTEN: 0.0.0.0:8080
  RUST_LOG: info,sqlx=warn

services:
  postgres:
    image: postgres:16
    restart: unless-stopped
    environment:
      POSTGRES_USER: grainflow
      POSTGRES_PASSWORD: grainflow
      POSTGRES_DB: grainflow
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U grainflow -d grainflow"]
      interval: 5s
      timeout: 3s
      retries: 10

  api:
    <<: *server
    environment:
      <<: *env
      GRAINFLOW_ROLE: api
    ports:
      - "8080:8080"

  worker-1:
    <<: *server
    environment:
      <<: *env
      GRAINFLOW_ROLE: worker
      GRAINFLOW_WORKERS: "1"
      GRAINFLOW_SOLVER_THREADS: "4"

  worker-2:
    <<: *server
    environment:
      <<: *env
      GRAINFLOW_ROLE: worker
      GRAINFLOW_WORKERS: "1"
      GRAINFLOW_SOLVER_THREADS: "4"

volumes:
  results:
  pgdata:
