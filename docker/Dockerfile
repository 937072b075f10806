# WMDS simulation service image: the CLI, the HTTP/WebSocket API and SUMO (PyPI wheels).
FROM python:3.11-slim
ENV PYTHONDONTWRITEBYTECODE=1 PIP_NO_CACHE_DIR=1 \
    WMDS_CACHE_DIR=/cache XDG_CACHE_HOME=/cache
WORKDIR /app
COPY pyproject.toml README.md ./
COPY plant ./plant
COPY wmds_service ./wmds_service
COPY api ./api
COPY scenarios ./scenarios
RUN pip install ".[dask]" && useradd --create-home wmds && mkdir -p /data /cache && chown wmds /data /cache
USER wmds
# warm the numba cache so the first job pays no compile
RUN wmds run --scenario standstill --setup dynCLC --duration 1 --no-mcap --out /tmp/warm
EXPOSE 8000
VOLUME ["/data", "/cache"]
CMD ["wmds", "serve", "--host", "0.0.0.0", "--port", "8000", "--data-dir", "/data"]
