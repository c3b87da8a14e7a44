# kr5sim: `make demo` runs the main job, `make test` runs the test suite (the cases not marked slow).
# Both create .venv on first use (python3 >= 3.10 with venv and pip is all they need); `make
# system-deps` installs the system packages the tests and the viewer use (apt).
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
VENV_MIN ?= .venv-min

.PHONY: demo test test-slow test-all test-min test-plain system-deps docs lint mutate bench clean

RUN_STAMP := $(VENV)/.installed-run

$(RUN_STAMP): pyproject.toml  # what the main job needs: a plain install (pip says what it fetches)
	@echo "demo: installing kr5sim and what it needs into $(VENV) (about a minute on a fresh machine)"
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --progress-bar off --upgrade pip
	$(BIN)/python -m pip install --progress-bar off -e .
	$(BIN)/python -c 'import kr5sim.experiment'  # fails here, not in the job, if the install did not work
	touch $(RUN_STAMP)

$(STAMP): pyproject.toml  # the test, developer and docs tools and the extras the tests cover
	@echo "test: installing kr5sim with its test, dev, docs, sweep, mink and bench extras into $(VENV)"
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --progress-bar off --upgrade pip
	$(BIN)/python -m pip install --progress-bar off -e '.[test,dev,docs,sweep,mink,bench]'
	$(BIN)/python -c 'import kr5sim, pytest, xdist, mkdocs, nbclient, py_opw_kinematics'
	touch $(STAMP) $(RUN_STAMP)

demo: $(RUN_STAMP)  ## the main job (a plain install: no test or developer tools)
	$(BIN)/kr5sim paper --out renders/paper
	@echo
	@echo "demo: open renders/paper/report.html in a browser (file://$(CURDIR)/renders/paper/report.html)"
	@echo "demo: \`. $(VENV)/bin/activate\` puts kr5sim on your PATH (or run $(BIN)/kr5sim)"

PYTEST_N ?= auto
test: $(STAMP)  ## the test suite without the cases marked slow, across the cores (pytest-xdist)
	@echo "test: the cases not marked slow, across $(PYTEST_N) workers (about 2-3 minutes on 2 cores); make test-slow runs the rest"
	$(BIN)/python -m pytest -n $(PYTEST_N) -m "not slow"

test-slow: $(STAMP)  ## the cases marked slow (heavy end-to-end runs, browsers, viewers, the docs' slow pages)
	$(BIN)/python -m pytest -n $(PYTEST_N) -m slow

test-all: test test-slow  ## both

system-deps:  ## the system packages the tests and the viewer use (apt; sudo when not root)
	bash .ci/system-deps

docs: $(STAMP)  ## the documentation site into site/ (warnings are errors)
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict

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

test-plain:  ## a plain `pip install .` (no extras) in a fresh venv runs the documented features and refuses the extras' with exit 2
	bash .ci/plain-install

lint: $(STAMP)  ## ruff (lint + format check), mypy and the layer contract (import-linter)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy
	$(BIN)/lint-imports

# Mutation testing of the core modules ([tool.mutmut] in pyproject.toml); not run by CI. A fresh run
# (mutants/ is rebuilt) takes about 45 minutes on 2 cores; `$(BIN)/mutmut run NAME` re-checks one mutant
# and `$(BIN)/mutmut show NAME` prints its diff.
MUTATE_JOBS ?= 2
define MUTATION_SCORE
import collections, re, sys
by = collections.defaultdict(collections.Counter)
missed = []
for line in sys.stdin:
    name, _, status = line.strip().rpartition(": ")
    if not name:
        continue
    by[re.match(r"(.*?)\.x[_\u01c1]", name).group(1)][status] += 1
    if status != "killed":
        missed.append(f"  {status:10s} {name}")
total = collections.Counter()
for module, count in sorted(by.items()):
    total.update(count)
    n = sum(count.values())
    rest = ", ".join(f"{v} {k}" for k, v in sorted(count.items()) if k != "killed")
    print(f"{module:32s} {count['killed']:5d} / {n:4d} killed {100 * count['killed'] / n:5.1f} %  {rest}")
n = sum(total.values())
print("\n".join(["not killed:", *missed]))
print(f"mutation score: {total['killed']} / {n} killed = {100 * total['killed'] / max(n, 1):.1f} %")
endef
export MUTATION_SCORE

mutate: $(STAMP)  ## mutation testing (mutmut): the score (killed / total) per module and every survivor
	rm -rf mutants
	$(BIN)/mutmut run --max-children $(MUTATE_JOBS) > mutants.log 2>&1 || (tail -50 mutants.log; exit 1)
	$(BIN)/mutmut results --all true | $(BIN)/python -c "$$MUTATION_SCORE"

clean:
	rm -rf $(VENV) $(VENV_MIN) .venv-plain .pytest_cache .mypy_cache .ruff_cache mutants mutants.log
