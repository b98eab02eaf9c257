# Two commands do all the set-up on a fresh machine with Python 3.11 and pip:
#   make demo   - create .venv, install ocskills, run the main job (`ocskills demo`)
#   make test   - create .venv, install ocskills with the dev, gym, ray and bench extras, run
#                 lint, types and tests
#   make mutation - mutation testing (mutmut) of the numerical packages; not part of `make test`.
#                 Narrow it with MUTATE (globs of files to mutate) and MUTATION_TESTS (pytest
#                 arguments), e.g. make mutation MUTATE='ocskills/movement/synergies/*'
#                 MUTATION_TESTS='tests/movement/test_synergies.py'; MUTATION_CHILDREN (default 2)
#                 sets mutmut's parallel test runs, MUTATION_ISOLATION (forkserver or fork) its isolation,
#                 MUTATION_TIMEOUT (default 900) pytest-timeout's limit in seconds per test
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
MUTATION_ISOLATION ?= forkserver
MUTATION_TIMEOUT ?= 900
MUTATION_PRELOAD ?= numpy scipy scipy.linalg scipy.optimize casadi pinocchio mujoco hypothesis \
	ocskills ocskills.robots.catalog ocskills.symbolic.model ocskills.control.costs.casadi_cost
# mutmut works in a copy of the tracked files (its `mutants/` folder goes there, not into the
# work tree) configured by a generated setup.cfg; the editable install is shadowed by the copy.
# Each mutant's tests run in a child forked from a fork server that has only imported
# MUTATION_PRELOAD (mutmut's default forks from the process that ran the stats pass, whose
# module-level caches - the robot models' compiled CasADi functions - would hide mutants of
# the code that built them); timeouts at 60x the clean run's time (the default 15x marks
# plain failures as timeouts on loaded cores); PYTHONDONTWRITEBYTECODE is unset (with it
# every child recompiles the imports: ~5x the CPU per mutant). The fork server costs more CPU
# per mutant (each child collects its tests: 1.4-2 CPU-s against 0.2-0.5 s forked from the
# stats process); MUTATION_ISOLATION=fork is the faster choice for code without such caches.
# numba's default GNU OpenMP threading layer SIGTERMs a child forked from a process that
# already used it ("fork() called from a process already using GNU OpenMP"; mutmut counts the
# mutant "suspicious", seen with the default fork isolation), so the fork-safe workqueue layer
# is used (results do not depend on the layer). A mutant that loops forever (a budget set to
# None, a line-search factor above 1) can outlast mutmut's own timeout on loaded cores;
# pytest-timeout fails its test after MUTATION_TIMEOUT seconds (the mutant counts as killed).
# The limit also applies to the coverage pass, where a test's first numba compilation took
# 113 s wall at load 16 and one of AICO's passed 300 s: keep it well above that.
mutation: $(STAMP)
	rm -rf $(MUTATION_DIR) && mkdir -p $(MUTATION_DIR)
	git ls-files -z | xargs -0 cp --parents -t $(MUTATION_DIR)
	set -f; { echo '[mutmut]'; echo 'source_paths = ocskills'; \
	  echo 'also_copy ='; printf '    %s\n' models tutorials benchmarks README.md; \
	  echo 'only_mutate ='; printf '    %s\n' $(MUTATE); \
	  echo 'pytest_add_cli_args ='; printf '    %s\n' -p no:cacheprovider -q --timeout=$(MUTATION_TIMEOUT); \
	  echo 'pytest_add_cli_args_test_selection ='; printf '    %s\n' $(MUTATION_TESTS); \
	  echo 'timeout_multiplier = 60'; echo 'process_isolation = $(MUTATION_ISOLATION)'; \
	  echo 'forkserver_warmup = import'; \
	  echo 'preload_modules_file = $(abspath $(MUTATION_DIR))/preload.txt'; \
	} > $(MUTATION_DIR)/setup.cfg
	printf '%s\n' $(MUTATION_PRELOAD) > $(MUTATION_DIR)/preload.txt
	cd $(MUTATION_DIR) && env -u PYTHONDONTWRITEBYTECODE MPLBACKEND=Agg NUMBA_THREADING_LAYER=workqueue $(abspath $(BIN))/mutmut run --max-children $(MUTATION_CHILDREN); \
	  $(abspath $(BIN))/mutmut results > mutation-results.txt; tail -n 40 mutation-results.txt

clean:
	rm -rf $(VENV) build dist *.egg-info .pytest_cache .mypy_cache .ruff_cache
