# Two commands for a newcomer: `make run` and `make test` (README).
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-dev

.PHONY: run test lint venv clean compose-test

$(STAMP): pyproject.toml
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

venv: $(STAMP)

run: $(STAMP)
	$(VENV)/bin/wmds run --scenario horizontal8 --setup dynCLC --out out/horizontal8-dynCLC

test: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/mypy plant wmds_service api
	$(PY) -m pytest -q

lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/mypy plant wmds_service api

# Builds the Docker image (on a debootstrap base unless WMDS_BASE_IMAGE names one) and runs the
# compose regression suite against a real engine, twice (docker/compose_test.sh; needs root or
# sudo for apt, dockerd and debootstrap). Outputs in out/compose-test/.
compose-test:
	docker/compose_test.sh

clean:
	rm -rf out build *.egg-info
