# Dask override for the regression compose file: a Dask scheduler and two Dask workers (the
# same image, host networking) run the service's jobs.
#
#   docker compose -f docker/docker-compose.yml -f docker/docker-compose.dask.yml up
#
# The workers share no volume with the service: each job's frames and artifacts go back to the
# API over its internal WebSocket (WMDS_DASK_CALLBACK_URL), see README "Running on Dask".
# Host networking: the scheduler listens on 127.0.0.1:8786, the API on 127.0.0.1:8000.
# Not run by the project's CI (no Docker engine there); written against Compose v2.24+ (!reset).
x-wmds-image: &wmds-image
  build:
    context: ..
    dockerfile: docker/Dockerfile
  image: wmds:latest

services:
  dask-scheduler:
    <<: *wmds-image
    network_mode: host
    command: ["dask", "scheduler", "--host", "127.0.0.1", "--port", "8786", "--no-dashboard"]
    healthcheck:
      test: ["CMD", "python", "-c", "import socket; socket.create_connection(('127.0.0.1', 8786), 2)"]
      interval: 5s
      retries: 12

  dask-worker-1: &dask-worker
    <<: *wmds-image
    network_mode: host
    # one thread per worker process (libsumo: one simulation per process); the preload imports
    # the stack and loads the compiled kernels before the first task; the nanny restarts a
    # worker that a job crashed
    command: ["dask", "worker", "tcp://127.0.0.1:8786", "--host", "127.0.0.1", "--nthreads", "1",
              "--nworkers", "1", "--name", "wmds-1", "--no-dashboard",
              "--preload", "wmds_service.studies.worker_preload",
              "--local-directory", "/tmp/dask-worker"]
    depends_on:
      dask-scheduler:
        condition: service_healthy

  dask-worker-2:
    <<: *dask-worker
    command: ["dask", "worker", "tcp://127.0.0.1:8786", "--host", "127.0.0.1", "--nthreads", "1",
              "--nworkers", "1", "--name", "wmds-2", "--no-dashboard",
              "--preload", "wmds_service.studies.worker_preload",
              "--local-directory", "/tmp/dask-worker"]

  wmds:
    network_mode: host
    ports: !reset []
    command: ["wmds", "serve", "--host", "127.0.0.1", "--port", "8000", "--data-dir", "/data"]
    environment:
      WMDS_DASK_SCHEDULER: tcp://127.0.0.1:8786
      WMDS_DASK_CALLBACK_URL: http://127.0.0.1:8000
      WMDS_MAX_WORKERS: "4"  # jobs handed to the cluster at a time (>= its 2 worker threads)
    depends_on:
      dask-scheduler:
        condition: service_healthy
      dask-worker-1:
        condition: service_started
      dask-worker-2:
        condition: service_started
