# WMDS simulation service image: the `wmds` CLI, the HTTP/WebSocket service and SUMO (PyPI
# wheels), installed from the project's wheel into a venv and run as a non-root user.
#
#   docker build -f docker/Dockerfile -t wmds .                  # official python base
#   docker build -f docker/Dockerfile --build-arg BASE_IMAGE=my-debian-python -t wmds .
#
# BASE_IMAGE needs python3 (3.11+) with the venv module and CA certificates. pip behind a TLS
# proxy or a mirror: pass the CA bundle and a pip.conf as BuildKit secrets (nothing of the
# build machine ends up in the image):
#   --secret id=pip_cert,src=/path/to/ca-bundle.crt --secret id=pip_conf,src=/path/to/pip.conf
# `make compose-test` (docker/compose_test.sh) passes the host pip's own.
ARG BASE_IMAGE=python:3.11-slim

# ---- the wheel, built from the build context (a checkout) ----------------------------------
FROM ${BASE_IMAGE} AS wheel
ENV PIP_DISABLE_PIP_VERSION_CHECK=1 PIP_ROOT_USER_ACTION=ignore PYTHONDONTWRITEBYTECODE=1
COPY pyproject.toml README.md /src/
COPY plant /src/plant
COPY wmds_service /src/wmds_service
COPY api /src/api
COPY scenarios /src/scenarios
RUN --mount=type=secret,id=pip_cert,required=false \
    --mount=type=secret,id=pip_conf,required=false \
    --mount=type=cache,target=/root/.cache/pip \
    set -eu; \
    if [ -s /run/secrets/pip_cert ]; then export PIP_CERT=/run/secrets/pip_cert; fi; \
    if [ -s /run/secrets/pip_conf ]; then export PIP_CONFIG_FILE=/run/secrets/pip_conf; fi; \
    python3 -m venv /tmp/build-venv; \
    /tmp/build-venv/bin/pip wheel --quiet --no-deps /src -w /wheels; \
    ls /wheels/wmds-*.whl

# ---- the runtime image ----------------------------------------------------------------------
FROM ${BASE_IMAGE}
ENV PATH=/opt/wmds/bin:$PATH \
    PYTHONDONTWRITEBYTECODE=1 PIP_DISABLE_PIP_VERSION_CHECK=1 PIP_ROOT_USER_ACTION=ignore \
    NUMBA_CACHE_DIR=/opt/wmds-numba WMDS_CACHE_DIR=/cache MPLCONFIGDIR=/tmp/matplotlib \
    WMDS_HOST=0.0.0.0 WMDS_PORT=8000
# shared libraries the SUMO wheels (netconvert, libsumo) link against, from apt when the base
# lacks them (python:3.11-slim does; the debootstrap base of compose_test.sh has them)
RUN set -eu; missing=""; \
    for lib in libatomic.so.1 libX11.so.6 libXext.so.6 libXrender.so.1 libGL.so.1; do \
        ldconfig -p | grep -q "$lib" || missing="$missing $lib"; \
    done; \
    if [ -n "$missing" ]; then \
        echo "installing the packages of:$missing"; \
        apt-get update -q; \
        DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends \
            libatomic1 libx11-6 libxext6 libxrender1 libgl1; \
        rm -rf /var/lib/apt/lists/*; \
    fi
# the dependencies first, from pyproject.toml alone, so that a source change reuses this layer
# (plus the optional `dask` extra when the project declares one)
COPY pyproject.toml /tmp/pyproject.toml
RUN --mount=type=secret,id=pip_cert,required=false \
    --mount=type=secret,id=pip_conf,required=false \
    --mount=type=cache,target=/root/.cache/pip \
    set -eu; \
    if [ -s /run/secrets/pip_cert ]; then export PIP_CERT=/run/secrets/pip_cert; fi; \
    if [ -s /run/secrets/pip_conf ]; then export PIP_CONFIG_FILE=/run/secrets/pip_conf; fi; \
    python3 -m venv /opt/wmds; \
    python3 -c "import tomllib; p = tomllib.load(open('/tmp/pyproject.toml', 'rb'))['project']; \
print('\n'.join(p['dependencies'] + p.get('optional-dependencies', {}).get('dask', [])))" \
        > /tmp/requirements.txt; \
    /opt/wmds/bin/pip install --quiet -r /tmp/requirements.txt; \
    rm /tmp/requirements.txt /tmp/pyproject.toml
RUN --mount=type=bind,from=wheel,source=/wheels,target=/wheels \
    set -eu; \
    /opt/wmds/bin/pip install --quiet --no-deps --no-index /wheels/wmds-*.whl; \
    /opt/wmds/bin/pip check; \
    useradd --create-home --uid 1000 --user-group wmds; \
    mkdir -p /data /cache /reports "$NUMBA_CACHE_DIR"; \
    chown wmds:wmds /data /cache /reports "$NUMBA_CACHE_DIR"
COPY docker/healthcheck.py /opt/wmds-healthcheck.py
USER wmds
WORKDIR /home/wmds
# warm the numba cache (kept in the image, not in a volume: it belongs to this code) so that
# the first job pays no compile: both MC families, closed and open loop
RUN wmds run --scenario standstill --setup dynCLC --duration 1 --no-mcap --out /tmp/warm >/dev/null \
    && wmds run --scenario standstill --setup kinOLC --duration 1 --no-mcap --out /tmp/warm >/dev/null \
    && rm -rf /tmp/warm /tmp/matplotlib
EXPOSE 8000
VOLUME ["/data", "/cache", "/reports"]
HEALTHCHECK --interval=5s --timeout=5s --start-period=120s --retries=6 \
    CMD ["python3", "/opt/wmds-healthcheck.py"]
# WMDS_HOST: 0.0.0.0 on a bridge network (the port is published), 127.0.0.1 on the host
# network (docker/docker-compose.host.yml); a non-loopback bind needs WMDS_API_KEY
CMD ["sh", "-c", "exec wmds serve --host \"$WMDS_HOST\" --port \"$WMDS_PORT\" --data-dir /data"]
