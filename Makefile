# The only set-up a newcomer needs: `make run` and `make test`.
PYTHON ?= python3
VENV ?= .venv
# Extra flags for venv creation, e.g. VENV_FLAGS=--system-site-packages to keep a torch you have.
VENV_FLAGS ?=
# torch requirement installed only when the venv cannot import torch yet. A pinned
# release lets pip take a CPU wheel from a local wheel directory (PIP_FIND_LINKS) where
# one exists; see the README for a CPU-only index elsewhere.
TORCH_SPEC ?= torch==2.13.0
PY := $(VENV)/bin/python
PIP := $(PY) -m pip
OUT ?= runs/reproduce

.PHONY: run test test-slow lint docs bench clean

$(VENV)/bin/python:
	$(PYTHON) -m venv $(VENV_FLAGS) $(VENV)

$(VENV)/.torch: | $(VENV)/bin/python
	$(PY) -c "import torch" 2>/dev/null || $(PIP) install -q "$(TORCH_SPEC)"
	touch $@

$(VENV)/.installed: pyproject.toml $(VENV)/.torch
	$(PIP) install -q -e .
	touch $@

$(VENV)/.installed-test: pyproject.toml $(VENV)/.torch
	$(PIP) install -q -e ".[test]"
	touch $@ $(VENV)/.installed

run: $(VENV)/.installed
	MUJOCO_GL=$${MUJOCO_GL:-egl} $(VENV)/bin/neuromanip reproduce --scale quick --out $(OUT)
	@echo "report: $(OUT)/report.html  results: $(OUT)/results.json"

lint: $(VENV)/.installed-test
	$(VENV)/bin/ruff check src tests benchmarks
	$(VENV)/bin/ruff format --check src tests benchmarks
	$(VENV)/bin/mypy

# Both cores: two pytest-xdist workers, a test file per worker at a time (module
# fixtures, such as a trained network, are built once).
PYTEST_WORKERS ?= 2

test: lint
	MUJOCO_GL=$${MUJOCO_GL:-egl} $(VENV)/bin/pytest -q -n $(PYTEST_WORKERS) --dist loadfile
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict -q

# Render the generated tables of the docs pages and the README from docs/results and
# benchmarks/results, then build the site into site/ (a broken link or page fails).
docs: $(VENV)/.installed-test
	$(PY) -m neuromanip.docs_render
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict

test-slow: $(VENV)/.installed-test
	MUJOCO_GL=$${MUJOCO_GL:-egl} $(VENV)/bin/pytest -q -n $(PYTEST_WORKERS) --dist loadfile -m slow

clean:
	rm -rf $(VENV) build site src/*.egg-info .pytest_cache .mypy_cache .ruff_cache
