# polyprims: one-command set-up, tests, lint, demo and extension build.
#
#   make test       create .venv (Python 3.11, bpy 5.0.1, NumPy 1.26) if missing or stale and run the tests;
#                   then the same tests on the Blender 5.2 LTS module (Python 3.13, NumPy 2.x) in .venv313
#                   where a Python 3.13 exists (skipped, and said so, where none does)
#   make corpus     load every scene of POV-Ray's sample distribution and compare with POV-Ray (both legs)
#   make lint       ruff check (rules in pyproject.toml), ruff format --check, mypy on the public API
#   make demo       import examples/*.pov with the add-on, mesh, save out/demo.blend, render out/demo.png
#   make gallery    render the README gallery (presets and a boolean, Cycles on the CPU) to docs/gallery/*.png
#   make extension  build the split-platform extension zips with bundled wheels into dist/
#
# Variables: PYTEST_ARGS (extra pytest arguments; PYTEST_ARGS313 for the 3.13 leg, default the same),
# PY311 / PY313 (interpreters to try first), SKIP313=1 (skip the Python 3.13 leg).

SHELL := /bin/bash

VENV := .venv
VENV313 := .venv313
REQ311 := requirements/py311.txt
REQ313 := requirements/py313.txt
PY311 ?= python3.11
PY313 ?= python3.13
PY311_CANDIDATES := $(PY311) python3.11 '~/.pyenv/versions/3.11*/bin/python3.11' /usr/local/bin/python3.11 /usr/bin/python3.11
PY313_CANDIDATES := $(PY313) python3.13 '~/.pyenv/versions/3.13*/bin/python3.13' /usr/local/bin/python3.13 /usr/bin/python3.13
PYTEST_ARGS ?=
PYTEST_ARGS313 ?= $(PYTEST_ARGS)

# pytest exits 5 when it collected no test: say so instead of failing the build on it.
define run_pytest
	$(1) -m pytest $($(2)); rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "pytest: no tests were collected ($(1))"; rc=0; fi; exit $$rc
endef

.PHONY: all venv venv313 test test311 test313 corpus lint format demo gallery extension clean

all: test

venv:
	@bash tools/venv.sh $(VENV) $(REQ311) 3.11 $(PY311_CANDIDATES) >/dev/null

test: test311 test313

test311: venv
	@echo "== tests: Python 3.11, Blender 5.0 module ($(VENV)) =="
	@$(call run_pytest,$(VENV)/bin/python,PYTEST_ARGS)

test313:
	@if [ -n "$(SKIP313)" ]; then echo "== tests: Python 3.13 leg SKIPPED (SKIP313 is set) =="; exit 0; fi; \
	bash tools/venv.sh $(VENV313) $(REQ313) 3.13 $(PY313_CANDIDATES) >/dev/null; rc=$$?; \
	if [ $$rc -eq 3 ]; then \
		echo "== tests: Python 3.13 leg SKIPPED: no python3.13 found (Blender 5.2 LTS module not tested) =="; \
		exit 0; \
	elif [ $$rc -ne 0 ]; then exit $$rc; fi; \
	echo "== tests: Python 3.13, Blender 5.2 LTS module ($(VENV313)) =="; \
	$(call run_pytest,$(VENV313)/bin/python,PYTEST_ARGS313)

# Every scene of POV-Ray's sample distribution (povray-examples), on both legs; skipped where it is not installed.
corpus:
	@$(MAKE) --no-print-directory test PYTEST_ARGS="-m corpus tests/test_pov_corpus.py" \
		PYTEST_ARGS313="-m corpus tests/test_pov_corpus.py"

lint: venv
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/mypy

format: venv
	$(VENV)/bin/ruff check --fix .
	$(VENV)/bin/ruff format .

demo: venv
	$(VENV)/bin/python tools/demo.py

gallery: venv
	$(VENV)/bin/python tools/gallery.py

extension: venv
	$(VENV)/bin/python tools/build_extension.py

clean:
	rm -rf out dist build .pytest_cache .ruff_cache .hypothesis
