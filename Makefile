# fenicsvoid — install, demo, test, benchmarks.  Debian 12 (dolfinx 0.5) or Debian 13 (dolfinx 0.9).
# The numerical stack comes from Debian's packages and is seen by a venv with system site packages.

SHELL := /bin/bash
PYTHON := /usr/bin/python3
VENV := .venv
VPY := $(VENV)/bin/python
NP ?= 2
DEMO_CASE ?= cases/lsam_multiscale.toml
DEMO_OUT ?= results/demo
APT_PACKAGES := python3-dolfinx-real python3-dolfinx-mpc python3-petsc4py-real python3-mpi4py \
  python3-gmsh python3-meshio python3-skimage python3-scipy python3-matplotlib python3-tifffile \
  python3-pytest python3-hypothesis python3-dask python3-distributed python3-zarr python3-h5py \
  python3-venv python3-pip python3-setuptools python3-wheel openmpi-bin \
  python3-rich libopenblas0-pthread libgl1 libxrender1 libosmesa6 xvfb xauth python3-sphinx
# Installed from Debian where the release has it (Debian 13); otherwise pip brings it.
APT_OPTIONAL := python3-pyvista
PIP := $(VPY) -m pip --disable-pip-version-check
STAMP := $(VENV)/.fenicsvoid-installed

# Open MPI refuses to start as root unless told; CI and the Debian roots run as root.
export OMPI_ALLOW_RUN_AS_ROOT := 1
export OMPI_ALLOW_RUN_AS_ROOT_CONFIRM := 1
export OMPI_MCA_rmaps_base_oversubscribe := 1
export MPLBACKEND := Agg

.PHONY: install demo test bench lint clean system-packages docs

install: $(STAMP)

system-packages:
	@installed() { dpkg-query -W -f='$${Status}\n' $$1 2>/dev/null | grep -q '^install ok installed'; }; \
	missing=$$(for p in $(APT_PACKAGES); do installed $$p || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  if [ "$$(id -u)" != 0 ]; then echo "make: run as root, or: sudo apt-get install" $$missing; exit 1; fi; \
	  apt-get update -qq; \
	fi; \
	for p in $(APT_OPTIONAL); do \
	  installed $$p || ! apt-cache show $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
	  echo "make: installing Debian packages:" $$missing; \
	  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq -o Dpkg::Use-Pty=0 \
	    --no-install-recommends $$missing > .apt-install.log 2>&1 \
	    || { tail -30 .apt-install.log; echo "make: apt-get install failed"; exit 1; }; \
	  rm -f .apt-install.log; \
	fi

# --no-build-isolation: the build backend is Debian's setuptools, so nothing is fetched to build.
# pyvista (the viz extra) comes from Debian 13 (then pip must not chase its dependencies, which
# Debian's VTK does not register with pip) or from PyPI; where neither is reachable the package
# is installed without it and 3D figures are drawn with matplotlib (the message says so).
$(STAMP): pyproject.toml | system-packages
	@test -x $(VPY) || $(PYTHON) -m venv --system-site-packages $(VENV)
	@if $(VPY) -c "import pyvista" 2>/dev/null; then \
	  $(PIP) install -q --no-build-isolation --no-deps -e '.[viz]'; \
	else \
	  $(PIP) install -q --no-build-isolation --retries 2 --timeout 30 -e '.[viz]' \
	  || { echo "make: pyvista could not be installed (PyPI unreachable?): installing without"\
	       "the viz extra; 3D figures will be drawn with matplotlib"; \
	       $(PIP) install -q --no-build-isolation --no-deps --no-index -e .; }; \
	fi
	@# fiberoripy: the orientation peer the tests compare with (pure Python; numpy and scipy
	@# from Debian). Without PyPI its live comparison is skipped; the recorded one still runs.
	@$(VPY) -c "import fiberoripy" 2>/dev/null \
	  || $(PIP) install -q --no-deps --retries 2 --timeout 30 'fiberoripy==1.4.0' \
	  || echo "make: fiberoripy could not be installed (PyPI unreachable?): the live" \
	          "comparison with it is skipped"
	@touch $(STAMP)

demo: install
	mpirun -n $(NP) $(VENV)/bin/fenicsvoid run $(DEMO_CASE) --out $(DEMO_OUT)

test: install
	@$(VPY) -c "import dolfinx, sys; print('dolfinx', dolfinx.__version__, 'python', sys.version.split()[0])"
	mpirun -n $(NP) $(VPY) -m pytest -p no:cacheprovider tests

# Benchmarks: speed against error, JSON + PNG in results/bench_<scene>/ (BENCH_ARGS=--quick for
# a short run where a script offers it).
BENCHES := jeffery orientation fibre microct deposition multiscale rve
bench: $(addprefix bench-,$(BENCHES))

bench-%: install
	$(VPY) scripts/bench_$*.py --out results/bench_$* $(BENCH_ARGS)

lint: install
	$(VPY) -m pip install -q ruff && $(VPY) -m ruff check fenicsvoid tests scripts examples

# API reference from the docstrings, warnings as errors: docs/_build/html/index.html
docs: install
	$(VPY) -m sphinx -b html -W --keep-going -j 1 docs docs/_build/html

clean:
	rm -rf results .pytest_cache docs/_build docs/generated
