# make test  - create .venv, install tetsprite with its test extra, run the suite
# make demo  - sort and render the embedded 1.25M-tet seismic grid to demo.png
# make bench - the throughput benchmarks (writes bench/results/)
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
PIP    := $(BIN)/python -m pip

.PHONY: test demo bench clean gl-libs

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(PIP) install -q --upgrade pip

# Mesa's EGL + llvmpipe (headless OpenGL without a GPU); installed only if missing
gl-libs:
	@if ! ldconfig -p 2>/dev/null | grep -q libEGL_mesa; then \
	  echo "installing Mesa EGL (libegl1 libegl-mesa0 libgl1-mesa-dri)"; \
	  apt-get update -qq && apt-get install -y -qq libegl1 libegl-mesa0 libgl1-mesa-dri; \
	fi

$(VENV)/.test: setup.cfg pyproject.toml | $(BIN)/python
	$(PIP) install -q -e '.[test,io]'
	touch $@

$(VENV)/.bench: setup.cfg pyproject.toml | $(BIN)/python
	$(PIP) install -q -e '.[test,bench]'
	touch $@

test: gl-libs $(VENV)/.test
	$(BIN)/python -m pytest -q

demo: gl-libs $(VENV)/.test
	$(BIN)/tetsprite demo -o demo.png

bench: gl-libs $(VENV)/.bench
	$(BIN)/python bench/sort_throughput.py

clean:
	rm -rf $(VENV) build *.egg-info bench/build demo.png
