# Regression suite: the service plus a one-shot job that reproduces the paper's comparison and
# the scenario report against the same image. `docker compose -f docker/docker-compose.yml up`
# (needs a Docker engine; the project's own CI runs `make test` instead).
services:
  wmds:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    environment:
      WMDS_API_KEY: ${WMDS_API_KEY:?set WMDS_API_KEY}
      WMDS_MAX_WORKERS: "2"
    ports:
      - "8000:8000"
    volumes:
      - wmds-data:/data
      - wmds-cache:/cache
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/healthz')"]
      interval: 5s
      retries: 12
  regression:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    command: ["sh", "-c", "wmds reproduce --out /data/repro && wmds scenarios-report --out /data/scenarios"]
    volumes:
      - wmds-data:/data
      - wmds-cache:/cache
volumes:
  wmds-data:
  wmds-cache:
