# Set-up and entry points; every target creates the virtual environment if missing.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
FMU    := build/FurutaPendulum.fmu
FMUS   := $(FMU) build/SmcAnnController.fmu
SYSTEMS := build/FurutaClosedLoop.ssp build/FurutaClosedLoop/OspSystemStructure.xml
FMU_SOURCES := $(wildcard fmu_src/embedded/*.py fmu_src/embedded/furuta_model/*.py fmu_src/packaging/*.py fmu_src/packaging/native_loader/* controllers/*.py)

.PHONY: all venv fmu demo animate test bench report crosscheck clean

all: fmu

venv: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	$(PY) tools/ecos_run_bits.py
	touch $@

fmu: $(FMUS) $(SYSTEMS)

# One build makes both FMUs (grouped target), then the two system files of them.
$(FMUS) &: $(STAMP) $(FMU_SOURCES)
	$(PY) -m fmu_src.packaging.build --dest build

$(SYSTEMS) &: $(FMUS) cosim/system.py cosim/config.py
	$(PY) -m cosim.system --dest build

demo: $(FMU)
	$(PY) -m cosim compare --preset demo --out-dir results

DEMO_CSVS := results/smc-sgn.csv results/smc-sat.csv results/smc-ann.csv

# The demo CSVs come from `make demo`; the animation is not part of it (it takes
# longer than the runs).
$(DEMO_CSVS) &: $(FMU)
	$(PY) -m cosim compare --preset demo --out-dir results

animate: results/compare.gif

results/compare.gif: $(DEMO_CSVS)
	$(PY) -m cosim animate $(DEMO_CSVS) --out $@

test: $(FMUS) $(SYSTEMS)
	$(PY) -m pytest

bench: $(FMU)
	$(PY) benchmarks/bench_closed_loop.py
	$(PY) benchmarks/bench_sweep.py

# Runs the report's sweeps on a LocalCluster (a few minutes on 2 cores) and
# writes results/report.md, its figures and results/sweeps/*.csv.
report: $(FMU)
	$(PY) -m cosim report --out-dir results

# FMI cross-check bundle under build/cross-check/; fails unless it passes its own check.
crosscheck: $(FMU)
	$(PY) -m fmu_src.packaging.crosscheck --fmu $(FMU) --out build/cross-check

clean:
	rm -rf build results .pytest_cache
