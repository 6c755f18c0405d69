# reglab: two commands do all the set-up and the work.
#   make demo   create .venv, install reglab, run every lab headless, write runs/*.rrd, print the specs
#   make test   the whole test suite in the same venv
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.reglab-installed
SOURCES := pyproject.toml CMakeLists.txt $(wildcard assets/mjcf/*.xml plugins/*.c plugins/*.h)

.PHONY: demo test bench lint clean

$(STAMP): $(SOURCES)
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[test]"
	touch $@

demo: $(STAMP)
	$(BIN)/reglab demo --out-dir runs

test: $(STAMP)
	$(BIN)/python -m pytest -q

bench: $(STAMP)
	$(BIN)/python bench/bench_overhead.py

lint: $(STAMP)
	$(BIN)/ruff check .

clean:
	rm -rf $(VENV) runs build dist *.egg-info
