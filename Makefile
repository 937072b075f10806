# Two commands for a newcomer: `make run` and `make test` (README).
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-dev

.PHONY: run test lint venv clean browser compose-test

$(STAMP): pyproject.toml
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

venv: $(STAMP)

# the product's shape: every SUMO and highway-env scenario x dynCLC and kinOLC, locally on all
# cores, judged against the shipped baseline (per-scenario table, pass/fail, report path)
run: $(STAMP)
	$(VENV)/bin/wmds build-kernels || echo "kernels: no ahead-of-time module, runs use the JIT"
	$(VENV)/bin/wmds regress --suite urban --report out/regress/urban --junit out/regress/urban/junit.xml

# The browser tests drive Debian's chromium (a test tool's own browser download does not work
# everywhere). Installed here when missing and apt-get is usable as root; otherwise the browser
# tests skip and say so loudly. CHROMIUM=/path overrides the binary.
browser:
	@if command -v chromium >/dev/null 2>&1 || [ -x /usr/bin/chromium ]; then \
		echo "browser: $$(command -v chromium || echo /usr/bin/chromium)"; \
	elif [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
		echo "browser: installing Debian's chromium (apt-get)"; \
		(apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium) \
			|| echo "browser: *** apt-get could not install chromium: BROWSER TESTS WILL BE SKIPPED ***"; \
	else \
		echo "browser: *** no chromium and no root apt-get: BROWSER TESTS WILL BE SKIPPED ***"; \
	fi

test: $(STAMP) browser
	$(VENV)/bin/ruff check .
	$(VENV)/bin/mypy plant wmds_service api benchmarks
	$(PY) -m pytest -q

lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/mypy plant wmds_service api benchmarks

# Builds the Docker image (on a debootstrap base unless WMDS_BASE_IMAGE names one) and runs the
# compose regression suite against a real engine, twice (docker/compose_test.sh; needs root or
# sudo for apt, dockerd and debootstrap). Outputs in out/compose-test/.
compose-test:
	docker/compose_test.sh

clean:
	rm -rf out build *.egg-info
