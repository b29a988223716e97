# Set-up and entry points; every target creates the virtual environment if missing.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
FMU    := build/FurutaPendulum.fmu
FMUS   := $(FMU) build/SmcAnnController.fmu
FMU_SOURCES := $(wildcard fmu_src/*.py fmu_src/furuta_model/*.py controllers/*.py)

.PHONY: all venv fmu demo test bench clean

all: fmu

venv: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	touch $@

fmu: $(FMUS)

# One build makes both FMUs (grouped target).
$(FMUS) &: $(STAMP) $(FMU_SOURCES)
	$(PY) fmu_src/build_fmu.py --dest build

demo: $(FMU)
	$(PY) -m cosim compare --preset demo --out-dir results

test: $(FMUS)
	$(PY) -m pytest

bench: $(FMU)
	$(PY) benchmarks/bench_closed_loop.py

clean:
	rm -rf build results .pytest_cache
