# marine-fmu: build FMUs, co-simulate, test. Quick start: `make run`, then `make test`.
PY       ?= python3
VENV     ?= .venv
VPY      := $(VENV)/bin/python
STAMP    := $(VENV)/.installed-stamp
SCENARIO ?= scenarios/auv/case1_ic1.toml
# Two pytest workers on a 2-core machine (pytest-xdist); override with JOBS=1.
JOBS     ?= 2
COMPONENT_SOURCES := $(shell find components -type f -not -path '*/__pycache__/*' 2>/dev/null)

.PHONY: help venv fmus run test test-all bench check auv helideck mpc catalogue clean

help:
	@echo "make run       build what is needed and run the default scenario ($(SCENARIO))"
	@echo "make test      run the test suite (what CI runs)"
	@echo "make fmus      build every block as an FMU into fmus/ (only what changed)"
	@echo "make bench     benchmarks: FMU vs no-FMI, real-time factors"
	@echo "make check     validate every shipped scenario"
	@echo "make auv | helideck | mpc   run a seed system's full cases, metrics and figures"

$(STAMP): pyproject.toml setup.py orchestration/fmi/_fmicall.c
	@test -x $(VPY) || $(PY) -m venv $(VENV)
	$(VPY) -m pip install -q --upgrade pip
	$(VPY) -m pip install -q -e '.[test,sweep,exchange]'
	@touch $(STAMP)

venv: $(STAMP)

fmus/.built: $(STAMP) $(COMPONENT_SOURCES) orchestration/build.py
	$(VPY) -m orchestration.build
	@touch fmus/.built

fmus: fmus/.built

run: fmus
	$(VPY) -m orchestration run $(SCENARIO)

test: fmus
	$(VPY) -m pytest -q -n $(JOBS) -m "not slow"

test-all: fmus
	$(VPY) -m pytest -q -n $(JOBS)

bench: fmus
	$(VPY) -m orchestration.bench

check: fmus
	@for f in $$(find scenarios -name '*.toml' | sort); do $(VPY) -m orchestration check $$f || exit 2; done

auv: fmus
	$(VPY) -m orchestration.reports.auv

helideck: fmus
	$(VPY) -m orchestration.reports.helideck

mpc: fmus
	$(VPY) -m orchestration.reports.mpc

catalogue: fmus
	$(VPY) -m orchestration.exchange.catalogue --write fmus/README.md

clean:
	rm -rf build results fmus/*.fmu fmus/.built .pytest_cache
