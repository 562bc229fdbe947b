# The README's two set-up commands: `make demo` and `make test`, each from a fresh clone.
VENV ?= .venv
PY := $(VENV)/bin/python
PYTHON ?= python3

# The packages install with uv (from PyPI, into the venv): on a fresh clone here the test install took
# 15 s against pip's 82 s (both from empty caches, wall). --compile-bytecode, and compileall for the
# package itself: a process then reads bytecode instead of compiling the sources (casadi.py is 2 MB),
# also where PYTHONDONTWRITEBYTECODE keeps Python from caching it (this machine): `import casadi, numpy,
# pinocchio` took 0.59-0.71 s of CPU without, 0.22-0.25 s with (two runs each, 2026-12-24).
UV := $(VENV)/bin/uv pip install -q --compile-bytecode --python $(PY)

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q uv

$(VENV)/.installed: pyproject.toml | $(PY)
	$(UV) -e .
	$(PY) -m compileall -q ernie_rws
	touch $@

$(VENV)/.installed-test: pyproject.toml | $(PY)
	$(UV) -e '.[test]'
	$(PY) -m compileall -q ernie_rws
	touch $@

$(VENV)/.installed-docs: pyproject.toml | $(PY)
	$(UV) -e '.[docs]'
	touch $@

.PHONY: demo test test-slow lint bench docs
demo: $(VENV)/.installed
	$(VENV)/bin/ernie-rws demo --out out

# the fast tier (at most 5 minutes on a fresh clone with 2 cores); test-slow: the slow tier; CI runs both.
# Both run on one pytest-xdist worker per core, a test file to a worker (its module fixtures solve once), but
# for the files of tests/conftest.py's SPREAD, whose tests go to either worker one by one.
XDIST ?= -n auto --dist loadgroup
# The fast tier solves on CasADi's virtual machine (ERNIE_RWS_COMPILE=0; set it to 1 to compile): measured on a
# fresh clone, 449 s of CPU for the tier so, against 739 s compiling (load 5-8); the tests of the
# compiled path compile explicitly, and the slow tier compiles as the studies do.
test: $(VENV)/.installed-test
	ERNIE_RWS_COMPILE=$${ERNIE_RWS_COMPILE:-0} $(PY) -m pytest -m "not slow" $(XDIST) --durations=25

# test-slow: its tests' default timeout is 1200 s (a hang guard: they share the cores). --no-loadscope-reorder
# keeps the order of tests/conftest.py (the longest declared timeouts first), so the two quick reproductions
# start at once, one on each worker; xdist's default reorder puts the files with the most tests first.
test-slow: $(VENV)/.installed-test
	$(PY) -m pytest -m slow $(XDIST) --no-loadscope-reorder --timeout=1200 --durations=25

# docs: the documentation site (docs/site, Sphinx) into build/docs, every warning an error (--keep-going: all of
# them listed before it fails); open build/docs/index.html
DOCS_OUT ?= build/docs
docs: $(VENV)/.installed-docs
	$(VENV)/bin/sphinx-build -b html -W --keep-going -q docs/site $(DOCS_OUT)

lint: $(VENV)/.installed-test
	$(VENV)/bin/ruff check .

bench: $(VENV)/.installed
	$(PY) benchmarks/dynamics.py
	$(PY) benchmarks/solve.py
	$(PY) benchmarks/compile.py
