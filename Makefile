# reglab: two commands do all the set-up and the work.
#   make demo   create .venv, install reglab, run every lab headless, write runs/*.rrd, print the specs
#   make test   lint (ruff), type-check (mypy) and the whole test suite, in the same venv
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.reglab-installed
# The editable install maps each module to its file when it is made: reinstall when files come or go,
# or when the build (C plugins, MJCF assets, package layout) changes.
MODULES := $(sort $(wildcard reglab/*.py reglab/*/*.py labs/*.py controllers/*.py analysis/*.py))
MODULE_LIST := $(VENV)/.reglab-modules
SOURCES := pyproject.toml CMakeLists.txt $(wildcard assets/mjcf/*.xml plugins/*.c plugins/*.h) $(MODULE_LIST)
# mypy reads the packages where they install: a tree of links, build/typecheck/reglab/{labs,controllers,analysis},
# beside reglab's own modules and sub-packages.
TYPECHECK := build/typecheck

.PHONY: demo test lint typecheck bench clean FORCE

$(MODULE_LIST): FORCE
	@mkdir -p $(VENV)
	@echo '$(MODULES)' | cmp -s - $@ || echo '$(MODULES)' > $@

$(STAMP): $(SOURCES)
	@echo "reglab: installing into $(VENV) (the first time about two minutes: packages, then the C plugins)"
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(PYTHON) tools/install.py -- $(BIN)/python -m pip install --progress-bar off --upgrade pip
	$(PYTHON) tools/install.py -- $(BIN)/python -m pip install --progress-bar off -e ".[test]"
	touch $@

demo: $(STAMP)
	$(BIN)/reglab demo --out-dir runs

# Two test processes, each test file in one of them (its module fixtures made once): the suite's wall time
# on two cores is about 60 % of one process's.
test: lint typecheck
	$(BIN)/python -m pytest -q -n 2 --dist loadfile

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

typecheck: $(STAMP)
	rm -rf $(TYPECHECK) && mkdir -p $(TYPECHECK)/reglab
	for f in reglab/*.py; do ln -s ../../../$$f $(TYPECHECK)/reglab/; done
	for d in reglab/*/; do case $$d in *__pycache__*) ;; *) ln -s ../../../$${d%/} $(TYPECHECK)/reglab/;; esac; done
	ln -s ../../../labs ../../../controllers ../../../analysis $(TYPECHECK)/reglab/
	cd $(TYPECHECK) && ../../$(BIN)/mypy --config-file ../../pyproject.toml -p reglab

bench: $(STAMP)
	$(BIN)/python bench/bench_overhead.py

clean:
	rm -rf $(VENV) runs build dist *.egg-info
