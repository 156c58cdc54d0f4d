# make test         - create .venv, install tetsprite (editable) with the versions of
#                     constraints.txt, run the whole suite
# make test-fast    - the same without the tests marked slow
# make test-latest  - the suite against the newest release of every dependency (.venv-latest)
# make demo         - sort and render the embedded 1.25M-tet seismic grid to demo.png
# make bench        - every benchmark, one after the other (writes bench/results/)
# make wheel-check  - build the wheel, install it in a fresh venv, run the command line from
#                     outside the checkout
# make constraints  - record the versions of .venv as constraints.txt
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
PIP    := $(BIN)/python -m pip
LATEST := .venv-latest
DATA   ?= ../shared/data

.PHONY: test test-fast test-latest demo bench wheel-check constraints clean gl-libs browser

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(PIP) install -q --upgrade pip

# Mesa's EGL + llvmpipe (headless OpenGL without a GPU); installed only if missing
gl-libs:
	@if ! ldconfig -p 2>/dev/null | grep -q libEGL_mesa; then \
	  echo "installing Mesa EGL (libegl1 libegl-mesa0 libgl1-mesa-dri)"; \
	  apt-get update -qq && apt-get install -y -qq libegl1 libegl-mesa0 libgl1-mesa-dri; \
	fi

# Headless Chromium and its WebDriver (the viewer's browser test); installed only if missing
browser:
	@if ! command -v chromedriver >/dev/null 2>&1; then \
	  echo "installing Chromium (chromium chromium-driver)"; \
	  apt-get update -qq && apt-get install -y -qq chromium chromium-driver; \
	fi

$(VENV)/.test: setup.cfg setup.py pyproject.toml constraints.txt | $(BIN)/python
	$(PIP) install -q -c constraints.txt -e '.[test,io,view,movie,plot,pyvista,mpi]'
	touch $@

$(VENV)/.bench: setup.cfg setup.py pyproject.toml constraints.txt | $(BIN)/python
	$(PIP) install -q -c constraints.txt -e '.[test,io,view,movie,plot,pyvista,mpi,bench]'
	touch $@

test: gl-libs browser $(VENV)/.test
	$(BIN)/python -m pytest -q --durations=15

test-fast: gl-libs browser $(VENV)/.test
	$(BIN)/python -m pytest -q -m "not slow"

test-latest: gl-libs browser
	test -x $(LATEST)/bin/python || $(PYTHON) -m venv $(LATEST)
	$(LATEST)/bin/python -m pip install -q --upgrade pip
	$(LATEST)/bin/python -m pip install -q --upgrade --upgrade-strategy eager -e '.[test,io,view,movie,plot,pyvista,mpi]'
	@$(LATEST)/bin/python -m pip freeze --exclude-editable | sort > $(LATEST)/versions.txt
	@echo "newer than constraints.txt:"; grep -v -x -F -f constraints.txt $(LATEST)/versions.txt || true
	$(LATEST)/bin/python -m pytest -q

demo: gl-libs $(VENV)/.test
	$(BIN)/tetsprite demo -o demo.png

# Every benchmark, in this order (each writes bench/results/<name>.{json,md,png}):
# sort throughput (in two parts, the second appending 5M and 17M tets), cycle releases,
# where the order lands (numpy's allocation or a mapping),
# render throughput, speed against error, real meshes, time series, viewer
# latency, distributed (mpiexec, P = 1..4), PyVista side by side, end to end at scale
# (up to 10^8 tets: ~20 GiB and tens of minutes); then the
# README's measured tables are regenerated from those files.
bench: gl-libs $(VENV)/.bench
	$(BIN)/tetsprite bench sort --grids 40 59 70 --meshes delaunay:200000
	$(BIN)/tetsprite bench sort --grids --large --append
	$(BIN)/tetsprite bench release-cost
	$(BIN)/tetsprite bench order-memory
	$(BIN)/tetsprite bench render
	$(BIN)/tetsprite bench termination
	$(BIN)/tetsprite bench speed-vs-error
	$(BIN)/tetsprite bench real-meshes --data $(DATA)
	$(BIN)/tetsprite bench time-series
	$(BIN)/tetsprite bench viewer-latency --data $(DATA)
	$(BIN)/python -m tetsprite.bench.distributed
	$(BIN)/tetsprite bench pyvista
	$(BIN)/tetsprite bench scale
	$(BIN)/python -m tetsprite.bench.readme README.md

wheel-check: $(BIN)/python
	$(BIN)/python .ci/wheel_check.py --data $(DATA)

constraints: $(VENV)/.test
	$(PIP) freeze --exclude-editable | sort > constraints.txt

clean:
	rm -rf $(VENV) $(LATEST) build dist *.egg-info bench/build bench/cache demo.png
