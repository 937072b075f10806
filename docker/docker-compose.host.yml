# Host networking for docker/docker-compose.yml: no bridge network, no private-range
# addresses; the service binds 127.0.0.1:${WMDS_PORT:-8000} of the host itself and the
# regression client reaches it over the host's loopback.
#
#   docker compose -f docker/docker-compose.yml -f docker/docker-compose.host.yml \
#       up --exit-code-from regression
services:
  wmds:
    network_mode: host
    build:
      network: host
  regression:
    network_mode: host
    build:
      network: host
