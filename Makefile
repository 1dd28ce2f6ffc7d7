# marine-fmu: build FMUs, co-simulate, test. Quick start: `make run`, then `make test`.
PY       ?= python3
VENV     ?= .venv
VPY      := $(VENV)/bin/python
# Versions tested together (constraints.txt); `make venv CONSTRAINTS=` takes the newest releases.
CONSTRAINTS ?= constraints.txt
STAMP    := $(VENV)/.installed-$(if $(CONSTRAINTS),pinned,newest)
SCENARIO ?= scenarios/auv/case1_ic1.toml
# Two pytest workers on a 2-core machine (pytest-xdist); override with JOBS=1.
JOBS     ?= 2
COMPONENT_SOURCES := $(shell find components -type f -not -path '*/__pycache__/*' 2>/dev/null)

# Supported Pythons, each found as pythonX.Y on PATH (if it runs) or as pyenv's newest X.Y.*.
PYTHONS  ?= 3.10 3.11 3.12 3.13
find_python = { python$(1) -c '' 2>/dev/null && command -v python$(1); } || \
	ls -d $$(pyenv root 2>/dev/null)/versions/$(1).*/bin/python 2>/dev/null | sort -V | tail -1

.PHONY: help venv fmus run lint test test-all test-oldest test-matrix bench check auv helideck mpc marine catalogue clean

help:
	@echo "make run       build what is needed and run the default scenario ($(SCENARIO))"
	@echo "make venv      create .venv and install the package with every extra (make venv CONSTRAINTS= for the newest releases)"
	@echo "make lint      ruff check and mypy, as pyproject.toml configures them (CI runs it first)"
	@echo "make test      run the test suite (what CI runs)"
	@echo "make test-all  the test suite including the long runs marked slow"
	@echo "make test-oldest   on Python $(OLDEST) if installed: every test module collected, tests/core and the String tests run (CI)"
	@echo "make test-matrix   the suite on every supported Python found ($(PYTHONS)), one .venv-X.Y each"
	@echo "make fmus      build every block as an FMU into fmus/ (only what changed)"
	@echo "make bench     benchmarks: FMU vs no-FMI, real-time factors"
	@echo "make check     validate every shipped scenario"
	@echo "make auv | helideck | mpc   run a seed system's full cases, metrics and figures"
	@echo "make marine    the marine scenarios (scenarios/marine/): acceptance checks against the reference runs, plots"
	@echo "make catalogue regenerate fmus/README.md, the interface catalogue of every FMU"
	@echo "make clean     remove the built FMUs, build/ and results/"

$(STAMP): pyproject.toml setup.py orchestration/fmi/_fmicall.c orchestration/fmi/_fmiplan.c orchestration/fmi/_fmiplan_other.h orchestration/fmi/_fmiiso.c orchestration/fmi/_fmilog.c $(CONSTRAINTS)
	@test -x $(VPY) || $(PY) -m venv $(VENV)
	@rm -f $(VENV)/.installed-*
	$(VPY) -m pip install -q --upgrade pip
	# --no-compile: pip would byte-compile every module of every package (pandas alone has thousands),
	# about 25 of the quick start's seconds; Python compiles the modules it imports when it imports them.
	$(VPY) -m pip install -q --no-compile $(if $(CONSTRAINTS),-c $(CONSTRAINTS),--upgrade --upgrade-strategy eager) \
	    -e '.[test,sweep,exchange,hdf5,pandas]'
	@touch $(STAMP)

venv: $(STAMP)

fmus/.built: $(STAMP) $(COMPONENT_SOURCES) orchestration/build.py orchestration/faces.py
	$(VPY) -m orchestration.build
	@touch fmus/.built

fmus: fmus/.built

run: fmus
	$(VPY) -m orchestration run $(SCENARIO)

# docs/development.md: the rules and the type-checking level. `ruff format --check` is not part of
# it yet: reformatting the tree would push 10 functions and 6 modules past tests/core/test_house.py's
# limits (docs/development.md#format-ruff-format).
lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/mypy

test: fmus
	$(VPY) -m pytest -q -n $(JOBS) -m "not slow"

test-all: fmus
	$(VPY) -m pytest -q -n $(JOBS)

# CI's check of the oldest promised Python, in its own venv (.venv-3.10), skipped where it is not
# installed: collecting the whole suite imports every test module (a module-level import that
# 3.10 lacks fails here), then the tests of reading files and running FMUs run. A few minutes,
# where the whole suite would double CI's time (docs/development.md).
OLDEST       ?= $(firstword $(PYTHONS))
OLDEST_TESTS ?= tests/core tests/exchange/test_strings.py
test-oldest:
	@py=$$($(call find_python,$(OLDEST))); \
	if [ -z "$$py" ]; then echo "test-oldest: Python $(OLDEST) not found, skipped"; exit 0; fi; \
	echo "test-oldest: Python $(OLDEST) ($$py) in $(VENV)-$(OLDEST)"; \
	$(MAKE) --no-print-directory fmus PY=$$py VENV=$(VENV)-$(OLDEST) CONSTRAINTS=$(CONSTRAINTS) && \
	{ $(VENV)-$(OLDEST)/bin/python -m pytest -q --collect-only > $(VENV)-$(OLDEST).collect 2>&1 \
	  || { cat $(VENV)-$(OLDEST).collect; exit 1; }; tail -n 1 $(VENV)-$(OLDEST).collect; } && \
	$(VENV)-$(OLDEST)/bin/python -m pytest -q -n $(JOBS) -m "not slow" $(OLDEST_TESTS)

# Not part of CI. Each Python gets its own venv (.venv-X.Y) and log (.venv-X.Y.log); the summary
# gives pytest's closing line per Python. The FMUs in fmus/ are shared: they hold no compiled
# Python, and the embedded interpreter is the host's.
test-matrix:
	@fail=0; summary=; for v in $(PYTHONS); do \
	  py=$$($(call find_python,$$v)); \
	  if [ -z "$$py" ]; then summary="$$summary\n  $$v: not found, skipped"; continue; fi; \
	  echo "test-matrix: Python $$v ($$py) in $(VENV)-$$v, log $(VENV)-$$v.log"; \
	  if $(MAKE) --no-print-directory test PY=$$py VENV=$(VENV)-$$v CONSTRAINTS=$(CONSTRAINTS) \
	      > $(VENV)-$$v.log 2>&1; then r=ok; else r=FAILED; fail=1; fi; \
	  summary="$$summary\n  $$v: $$r: $$(tail -n 1 $(VENV)-$$v.log)"; \
	done; printf "%b\n" "test-matrix:$$summary"; exit $$fail

bench: fmus
	$(VPY) -m orchestration.bench

# Every file is checked, so one bad scenario does not hide the next; the bad ones are listed at the end.
SCENARIOS ?= scenarios
check: fmus
	@bad=""; n=0; for f in $$(find $(SCENARIOS) -name '*.toml' | sort); do n=$$((n + 1)); \
		$(VPY) -m orchestration check $$f || bad="$$bad $$f"; done; \
	if [ -n "$$bad" ]; then echo "make check: $$(echo $$bad | wc -w) of $$n files failed:$$bad" >&2; exit 2; fi

auv: fmus
	$(VPY) -m orchestration.reports.auv

helideck: fmus
	$(VPY) -m orchestration.reports.helideck

mpc: fmus
	$(VPY) -m orchestration.reports.mpc

marine: fmus
	$(VPY) -m orchestration.reports.marine

catalogue: fmus
	$(VPY) -m orchestration.exchange.catalogue --write fmus/README.md

clean:
	rm -rf build results fmus/*.fmu fmus/.built .pytest_cache
