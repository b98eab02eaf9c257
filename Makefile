# Two commands do all the set-up on a fresh machine with Python 3.11 and pip:
#   make demo   - create .venv, install ocskills, run the main job (`ocskills demo`)
#   make test   - create .venv, install ocskills with the dev, gym, ray and bench extras, run
#                 lint, types and tests
#   make mutation - mutation testing (mutmut) of the numerical packages; not part of `make test`.
#                 Narrow it with MUTATE (globs of files to mutate) and MUTATION_TESTS (pytest
#                 arguments), e.g. make mutation MUTATE='ocskills/movement/synergies/*'
#                 MUTATION_TESTS='tests/movement/test_synergies.py'; MUTATION_CHILDREN (default 2)
#                 sets mutmut's parallel test runs
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test lint install clean mutation

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev,gym,ray,bench]'
	$(BIN)/python -m pip check
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(BIN)/ocskills demo

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/mypy

test: $(STAMP) lint
	$(BIN)/python -m pytest -q -n 2 tests

MUTATE ?= ocskills/symbolic/* ocskills/control/* ocskills/movement/* ocskills/learn/* \
	ocskills/tasks/*
MUTATION_TESTS ?= tests
MUTATION_DIR ?= build/mutation
MUTATION_CHILDREN ?= 2
# mutmut works in a copy of the tracked files (its `mutants/` folder goes there, not into the
# work tree) configured by a generated setup.cfg; the editable install is shadowed by the copy.
# mutmut forks a child per mutant from a process that already ran the tests: numba's default
# GNU OpenMP threading layer then SIGTERMs the child at its first parallel kernel ("fork()
# called from a process already using GNU OpenMP"; mutmut counts it "suspicious"), so the
# fork-safe workqueue layer is used (results do not depend on the layer).
mutation: $(STAMP)
	rm -rf $(MUTATION_DIR) && mkdir -p $(MUTATION_DIR)
	git ls-files -z | xargs -0 cp --parents -t $(MUTATION_DIR)
	set -f; { echo '[mutmut]'; echo 'source_paths = ocskills'; \
	  echo 'also_copy ='; printf '    %s\n' models tutorials benchmarks README.md; \
	  echo 'only_mutate ='; printf '    %s\n' $(MUTATE); \
	  echo 'pytest_add_cli_args ='; printf '    %s\n' -p no:cacheprovider -q; \
	  echo 'pytest_add_cli_args_test_selection ='; printf '    %s\n' $(MUTATION_TESTS); \
	} > $(MUTATION_DIR)/setup.cfg
	cd $(MUTATION_DIR) && MPLBACKEND=Agg NUMBA_THREADING_LAYER=workqueue $(abspath $(BIN))/mutmut run --max-children $(MUTATION_CHILDREN); \
	  $(abspath $(BIN))/mutmut results > mutation-results.txt; tail -n 40 mutation-results.txt

clean:
	rm -rf $(VENV) build dist *.egg-info .pytest_cache .mypy_cache .ruff_cache
