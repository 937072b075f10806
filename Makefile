# Two commands for a newcomer: `make run` and `make test` (README).
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-dev

.PHONY: run test lint venv clean

$(STAMP): pyproject.toml
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

venv: $(STAMP)

# the product's shape: every SUMO and highway-env scenario x dynCLC and kinOLC, locally on all
# cores, judged against the shipped baseline (per-scenario table, pass/fail, report path)
run: $(STAMP)
	$(VENV)/bin/wmds regress --suite urban --report out/regress/urban --junit out/regress/urban/junit.xml

test: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/mypy plant wmds_service api
	$(PY) -m pytest -q

lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/mypy plant wmds_service api

clean:
	rm -rf out build *.egg-info
