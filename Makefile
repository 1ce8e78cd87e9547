# The README's two commands: `make demo` (the main job) and `make test` (the whole suite, as CI runs it).
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
OUT ?= out/paper

.PHONY: demo test lint bench clean

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[plots,test]'
	touch $@

demo: $(VENV)/.installed
	$(PY) -m gcs fly paper --sitl --speed 2 --report $(OUT)

test: lint
	$(PY) -m pytest -n 3  # three workers, each test on its own free ports; plain `pytest` runs them one by one

bench: $(VENV)/.installed  # the source, then a compiled copy of it (build_support/compiled.py)
	$(PY) tests/bench/bench_inprocess.py
	$(PY) -m build_support.compiled build/compiled
	$(PY) build/compiled/tests/bench/bench_inprocess.py

# The static checks CI runs before the tests (pinned in pyproject.toml's test extra).
lint: $(VENV)/.installed
	$(PY) -m ruff check .
	$(PY) -m ruff format --check .
	$(PY) -m mypy
	$(VENV)/bin/lint-imports

clean:
	rm -rf $(VENV) out .pytest_cache
