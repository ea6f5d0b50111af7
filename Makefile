# unsgran — the README's commands. Every target sets up .venv itself when needed
# (needs only python3 >= 3.11 with its venv module, and PyPI) and installs what it needs:
# demo and bench the core with the paper extra, the others every extra ('.[test]').
#
#   make demo [ARGS="--quick"]   the paper's test problems -> paper-out/
#   make test                    every test, the slow validation runs too (what CI runs);
#                                installs QGIS first where it can (make qgis); QGIS=0 skips that
#   make test-fast               skip the tests marked slow
#   make test-qgis               only the QGIS tests
#   make qgis                    Debian's python3-qgis + qgis with apt-get, if QGIS is missing
#   make qgis-plugin             build/unsgran_qgis.zip, for QGIS's "Install from ZIP"
#   make lint                    ruff check + ruff format --check
#   make bench [ARGS=...]        triangle-updates/s (benchmarks/throughput.py --help)
#   make bench-anuga [ARGS=...]  unsgran vs ANUGA (benchmarks/vs_anuga.py; ANUGA in its own .venv-bench)
#   make clean                   outputs and caches; make distclean also removes .venv

PYTHON ?= python3
VENV   := .venv
BENCH_VENV := .venv-bench
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
DEMO_STAMP := $(VENV)/.installed-demo
ARGS   ?=
PYTEST_ARGS ?=

.DEFAULT_GOAL := help
.PHONY: help venv demo test test-fast test-qgis qgis qgis-plugin lint format bench bench-anuga clean distclean
SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)
QGIS_PYTHON ?= /usr/bin/python3
# apt-get waits this long for another apt or dpkg (an unattended upgrade) to let go of its lock
APT_WAIT := -o DPkg::Lock::Timeout=300

help:
	@echo "make demo [ARGS=--quick] | test | test-fast | test-qgis | qgis | qgis-plugin | lint | bench [ARGS=...] | bench-anuga [ARGS=...] | clean | distclean"

venv: $(STAMP)

# Creates .venv when it is missing or broken (python3 >= 3.11 with its venv module).
define MAKE_VENV
@command -v $(PYTHON) >/dev/null 2>&1 || { \
  echo "error: '$(PYTHON)' not found; install Python >= 3.11 or run make PYTHON=/path/to/python3.11" >&2; \
  exit 1; }
@$(PYTHON) -c 'import sys; sys.exit(sys.version_info < (3, 11))' || { \
  echo "error: unsgran needs Python >= 3.11, but $(PYTHON) is $$($(PYTHON) -V 2>/dev/null);" \
       "run make PYTHON=/path/to/python3.11 (or newer)" >&2; \
  exit 1; }
@if [ ! -x $(BIN)/python ] || ! $(BIN)/python -m pip --version >/dev/null 2>&1; then \
  rm -rf $(VENV); \
  if ! $(PYTHON) -c 'import ensurepip, venv' >/dev/null 2>&1; then \
    echo "error: $(PYTHON) cannot create virtual environments: its venv/ensurepip module" \
         "is missing. On Debian/Ubuntu install it with" >&2; \
    echo "    sudo apt-get install python3-venv   (or python3.X-venv for your version)" >&2; \
    echo "then run make again." >&2; \
    exit 1; \
  fi; \
  echo "$(PYTHON) -m venv $(VENV)"; \
  $(PYTHON) -m venv $(VENV) || { \
    rm -rf $(VENV); \
    echo "error: '$(PYTHON) -m venv $(VENV)' failed (see above). If it says ensurepip is" \
         "not available, install python3-venv (Debian/Ubuntu: sudo apt-get install" \
         "python3-venv) and run make again." >&2; \
    exit 1; }; \
fi
endef

# What each target installs (pyproject.toml): the tests need every extra, the demo only the
# core and the paper's report figures. (Re)installed when pyproject.toml is newer than the
# stamp; the test install includes the demo's, so it stamps both.
$(DEMO_STAMP): pyproject.toml
	$(MAKE_VENV)
	$(BIN)/python -m pip install -e '.[paper]'
	@touch $@

$(STAMP): pyproject.toml
	$(MAKE_VENV)
	$(BIN)/python -m pip install -e '.[test]'
	@touch $@ $(DEMO_STAMP)

demo: $(DEMO_STAMP)
	$(BIN)/unsgran paper --out paper-out $(ARGS)

# QGIS=0: do not install QGIS (its tests are then skipped, with the reason).
QGIS ?= 1
test: $(STAMP) $(if $(filter 0,$(QGIS)),,qgis)
	UNSGRAN_QGIS_PYTHON=$(QGIS_PYTHON) $(BIN)/python -m pytest -q $(PYTEST_ARGS)

test-fast: $(STAMP)
	$(BIN)/python -m pytest -q -m "not slow" $(PYTEST_ARGS)

# QGIS's Python bindings are built for the system Python: the tests run them in a subprocess.
# Installed with apt-get where there is one and we may use it (root, or sudo without a
# password); elsewhere make says so and the QGIS tests are skipped with that reason.
qgis:
	@if $(QGIS_PYTHON) -c 'import qgis.core' 2>/dev/null; then :; \
	elif ! command -v apt-get >/dev/null 2>&1; then \
	  echo "note: QGIS is not installed for $(QGIS_PYTHON) and there is no apt-get:" \
	       "the QGIS tests will be skipped (install QGIS with its Python bindings to run them)"; \
	elif [ -n "$(SUDO)" ] && ! sudo -n true 2>/dev/null; then \
	  echo "note: QGIS is not installed for $(QGIS_PYTHON); run 'sudo apt-get install" \
	       "python3-qgis qgis' to run the QGIS tests (they will be skipped)"; \
	else \
	  echo "QGIS not found for $(QGIS_PYTHON); installing python3-qgis and qgis with apt-get"; \
	  { $(SUDO) apt-get $(APT_WAIT) update -q && \
	    $(SUDO) env DEBIAN_FRONTEND=noninteractive apt-get $(APT_WAIT) install -y -q python3-qgis qgis; } || \
	  echo "note: apt-get could not install QGIS (see above): the QGIS tests will be skipped"; \
	fi

test-qgis: $(STAMP) qgis
	UNSGRAN_QGIS_PYTHON=$(QGIS_PYTHON) $(BIN)/python -m pytest -q -s tests/test_qgis.py tests/test_qgis_command.py $(PYTEST_ARGS)

qgis-plugin:
	@mkdir -p build
	find qgis_plugin -name __pycache__ -type d -prune -exec rm -rf {} +
	cd qgis_plugin && rm -f ../build/unsgran_qgis.zip && $(PYTHON) -m zipfile -c ../build/unsgran_qgis.zip unsgran_qgis
	@echo "build/unsgran_qgis.zip: QGIS > Plugins > Manage and Install Plugins > Install from ZIP"

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

format: $(STAMP)
	$(BIN)/ruff check --fix .
	$(BIN)/ruff format .

bench: $(DEMO_STAMP)
	$(BIN)/python benchmarks/throughput.py $(ARGS)

# ANUGA (the `bench` extra) goes into a venv of its own, never into .venv
$(BENCH_VENV)/.installed: pyproject.toml
	@test -x $(BENCH_VENV)/bin/python || $(PYTHON) -m venv $(BENCH_VENV)
	$(BENCH_VENV)/bin/python -m pip install -e '.[bench]'
	@touch $@

bench-anuga: $(BENCH_VENV)/.installed
	$(BENCH_VENV)/bin/python benchmarks/vs_anuga.py $(ARGS)

clean:
	rm -rf paper-out out build .pytest_cache .ruff_cache .hypothesis .cache
	find . -path ./$(VENV) -prune -o -name __pycache__ -type d -prune -exec rm -rf {} +

distclean: clean
	rm -rf $(VENV) $(BENCH_VENV) *.egg-info
