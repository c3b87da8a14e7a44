# kr5sim: `make demo` runs the main job, `make test` runs the whole test suite.
# Both create .venv on first use (python3 >= 3.10 with venv and pip is all they need).
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
VENV_MIN ?= .venv-min

.PHONY: demo test test-min lint bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test,dev]'
	touch $(STAMP)

demo: $(STAMP)  ## the main job
	$(BIN)/kr5sim paper

test: $(STAMP)  ## the whole test suite
	$(BIN)/python -m pytest

test-min:  ## the test suite against the oldest supported versions (requirements-min.txt), in a fresh venv
	rm -rf $(VENV_MIN)
	$(PYTHON) -m venv $(VENV_MIN)
	$(VENV_MIN)/bin/python -m pip install --quiet --upgrade pip
	$(VENV_MIN)/bin/python -m pip install --quiet -c requirements-min.txt -e '.[test]'
	$(VENV_MIN)/bin/python -c 'import importlib.metadata as m, re; \
	  names = [re.split("[=;# ]", l.strip())[0] for l in open("requirements-min.txt") if l.strip()[:1].isalpha()]; \
	  print("test-min:", *(f"{n}=={m.version(n)}" for n in names))'
	$(VENV_MIN)/bin/python -c 'import os, kr5sim; print("test-min: MUJOCO_GL =", os.environ["MUJOCO_GL"])'
	$(VENV_MIN)/bin/python -m pytest -q

lint: $(STAMP)  ## ruff (lint + format check), mypy and the layer contract (import-linter)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy
	$(BIN)/lint-imports

clean:
	rm -rf $(VENV) $(VENV_MIN) .pytest_cache .mypy_cache .ruff_cache
