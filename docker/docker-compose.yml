# Regression suite against the service image:
#
#   WMDS_API_KEY=$(openssl rand -hex 16) \
#     docker compose -f docker/docker-compose.yml up --build --exit-code-from regression
#
# `wmds` serves the HTTP/WebSocket API on 127.0.0.1 only; `regression` shares its network
# namespace (so 127.0.0.1 is the service), waits for its HEALTHCHECK and runs `wmds regress`
# on the suite through the API. compose exits with the regression's code: 0 every case passes,
# 1 a regression, 2 a bad suite or baseline, 3 infrastructure (README, "Regression suites in
# Docker"). JUnit and the Markdown report go to the `wmds-reports` volume, or to the host
# directory WMDS_REPORTS names (it must be writable by uid 1000, the image's `wmds` user).
# Where bridge networks are not wanted (CI here): add -f docker/docker-compose.host.yml.
#
# Settings (environment or an .env file next to this one):
#   WMDS_API_KEY       required; the key of the service and the regression client
#   WMDS_IMAGE         image to run/build (default wmds:latest)
#   WMDS_BASE_IMAGE    base of the build (default python:3.11-slim)
#   WMDS_PORT          service port on 127.0.0.1 (default 8000)
#   WMDS_MAX_WORKERS   simulation worker processes of the service (default 2)
#   WMDS_SUITE         suite name or a path inside the container (default urban)
#   WMDS_REGRESS_ARGS  more `wmds regress` options (e.g. "--rtol 0.1 --baseline /suites/b.json")
#   WMDS_REPORTS       host directory for the reports (default: the wmds-reports volume)
#   WMDS_REGRESS_CMD   the regression program (default `wmds regress`), given the options above
# one image for both services (built once, the second build is all cache hits)
x-build: &build
  context: ..
  dockerfile: docker/Dockerfile
  args:
    BASE_IMAGE: ${WMDS_BASE_IMAGE:-python:3.11-slim}
services:
  wmds:
    image: ${WMDS_IMAGE:-wmds:latest}
    build: *build
    environment:
      WMDS_API_KEY: ${WMDS_API_KEY:?set WMDS_API_KEY (any secret string)}
      WMDS_MAX_WORKERS: ${WMDS_MAX_WORKERS:-2}
      WMDS_HOST: 127.0.0.1
      WMDS_PORT: ${WMDS_PORT:-8000}
    volumes:
      - wmds-data:/data
      - wmds-cache:/cache
  regression:
    image: ${WMDS_IMAGE:-wmds:latest}
    build: *build
    network_mode: "service:wmds"
    depends_on:
      wmds:
        condition: service_healthy
    environment:
      WMDS_API_KEY: ${WMDS_API_KEY:?set WMDS_API_KEY (any secret string)}
      WMDS_PORT: ${WMDS_PORT:-8000}
      WMDS_SUITE: ${WMDS_SUITE:-urban}
      WMDS_REGRESS_ARGS: ${WMDS_REGRESS_ARGS:-}
    healthcheck:
      disable: true
    volumes:
      - ${WMDS_REPORTS:-wmds-reports}:/reports
    command:
      - sh
      - -c
      - >-
        exec ${WMDS_REGRESS_CMD:-wmds regress} --server http://127.0.0.1:$$WMDS_PORT
        --suite "$$WMDS_SUITE" --junit /reports/junit.xml --report /reports $$WMDS_REGRESS_ARGS
volumes:
  wmds-data:
  wmds-cache:
  wmds-reports:
