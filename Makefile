# Set-up and entry points; every target creates the virtual environment if missing.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
# One stamp per set of extras (pyproject.toml): make fmu and make demo install the
# core with [build] and [studies]; make docs [docs]; make test [test] (all of them).
STAMP      := $(VENV)/.installed-demo
STAMP_DOCS := $(VENV)/.installed-docs
STAMP_TEST := $(VENV)/.installed-test
FMU    := build/FurutaPendulum.fmu
FMUS   := $(FMU) build/SmcAnnController.fmu
FMU3   := build/fmi3/FurutaPendulum.fmu
# The master's default plant (cosim.plant.DEFAULT_PLANT): the native FMI 2.0 edition.
PLANT  := build/native/FurutaPendulum.fmu
# The native edition (C generated from the model, every platform): FMI 2.0 and 3.0.
NATIVE := build/native/FurutaPendulum.fmu build/native/fmi3/FurutaPendulum.fmu \
          build/native/SmcAnnController.fmu build/native/fmi3/SmcAnnController.fmu
# The closed loop as SSP and OSP systems: of the pythonfmu FMUs, and of the native ones.
SYSTEMS := build/FurutaClosedLoop.ssp build/FurutaClosedLoop/OspSystemStructure.xml \
           build/native/FurutaClosedLoop.ssp build/native/FurutaClosedLoop/OspSystemStructure.xml
FMU_SOURCES := $(wildcard fmu_src/embedded/*.py fmu_src/embedded/*/*.py fmu_src/embedded/*/*/* \
                 fmu_src/packaging/*.py fmu_src/packaging/native_loader/* controllers/*.py \
                 fmu_src/packaging/native/*.py)

.PHONY: all venv fmu demo dist animate swingup-study docs docs-pages test lint mutate bench report crosscheck clean

all: fmu

venv: $(STAMP_TEST)

$(VENV)/.created:
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	touch $@

$(STAMP): pyproject.toml | $(VENV)/.created
	$(PY) -m pip install --quiet -e '.[build,studies]'
	touch $@

$(STAMP_DOCS): pyproject.toml | $(VENV)/.created
	$(PY) -m pip install --quiet -e '.[docs]'
	touch $@

$(STAMP_TEST): pyproject.toml | $(VENV)/.created
	$(PY) -m pip install --quiet -e '.[test]'
	$(PY) tools/ecos_run_bits.py
	touch $@

fmu: $(FMUS) $(SYSTEMS) $(FMU3) $(NATIVE)

# One build makes every FMU (grouped target), then the system files of each edition.
$(FMUS) $(FMU3) $(NATIVE) &: $(STAMP) $(FMU_SOURCES)
	$(PY) -m fmu_src.packaging.build --dest build

$(SYSTEMS) &: $(FMUS) $(NATIVE) $(wildcard cosim/system/*.py) cosim/config.py
	$(PY) -m cosim.system --dest build

demo: $(PLANT)
	$(PY) -m cosim compare --preset demo --out-dir results

# The wheel and the sdist (carrying the built FMUs and systems) and the FMU release
# furuta-fmus-<version>.zip, in dist/ (fmu_src/packaging/dist.py).
dist: $(FMUS) $(SYSTEMS) $(FMU3) $(NATIVE)
	$(PY) -m fmu_src.packaging.dist --build build --dest dist

DEMO_CSVS := results/smc-sgn.csv results/smc-sat.csv results/smc-ann.csv

# The demo CSVs come from `make demo`; the animation is not part of it (it takes
# longer than the runs).
$(DEMO_CSVS) &: $(PLANT)
	$(PY) -m cosim compare --preset demo --out-dir results

animate: results/compare.gif results/swingup.gif

results/compare.gif: $(DEMO_CSVS)
	$(PY) -m cosim animate $(DEMO_CSVS) --out $@

# The swing-up from hanging (preset swingup: a rig's torque limit, friction and
# encoders); its run is not part of make demo.
results/swingup.csv: $(PLANT)
	$(PY) -m cosim run --preset swingup --out $@

results/swingup.gif: results/swingup.csv
	$(PY) -m cosim animate $< --out $@ --label "swing-up: 0.3 N m, 2048 counts"

# The swing-up's robustness: 20 model-error draws x 5 initial angles near hanging,
# through the FMU (~20 s); the success rate on stdout, the runs in the CSV.
swingup-study: $(PLANT)
	$(PY) -m cosim.studies.swingup_study --draws 20 --seed 2024 --out results/swingup_study.csv

# The documentation site (docs/, mkdocs.yml) into build/site/; strict: a broken link,
# a missing page or a failed reference is an error.  Needs no FMU.
docs: $(STAMP_DOCS)
	NO_MKDOCS_2_WARNING=1 $(PY) -m mkdocs build --strict --site-dir build/site

# The generated blocks of the committed pages (the CLI page, the FMUs' pages, the CSV
# columns) rewritten from the code (tools/docs_hooks.py); commit what it changes.
docs-pages: $(STAMP)
	$(PY) tools/docs_hooks.py --write

# The venv holds the Python prerequisites; the rest (gcc, unshare, other
# CPythons, ...) is checked first: with CI=true a missing one stops here.
test: $(STAMP_TEST) $(FMUS) $(SYSTEMS) $(FMU3) $(NATIVE) docs lint
	$(PY) tools/check_test_prerequisites.py
	$(PY) -m pytest

# The formatter and the linter with the project's settings (pyproject's [tool.ruff]):
# `ruff format .` and `ruff check --fix .` mend most of what this reports.
lint: $(STAMP_TEST)
	$(PY) -m ruff format --check .
	$(PY) -m ruff check .

# Mutation testing with mutmut 3 (tools/mutate.py): a table per module, the
# survivors in build/mutation/survivors.txt.  Not part of make test (hours on two
# cores); tests/packaging/test_mutate.py checks its stage in make test.
mutate: $(FMUS) $(FMU3) $(NATIVE) $(SYSTEMS)
	$(PY) -m pip install --quiet -e '.[test,mutate]'
	$(PY) tools/mutate.py

bench: $(STAMP_TEST) $(FMU) $(FMU3) $(NATIVE) $(SYSTEMS)
	$(PY) benchmarks/bench_startup.py
	$(PY) benchmarks/bench_closed_loop.py
	$(PY) benchmarks/bench_sweep.py
	$(PY) benchmarks/bench_native.py
	$(PY) benchmarks/bench_system.py
	$(PY) benchmarks/bench_identify.py

# Runs the report's sweeps on a LocalCluster (a few minutes on 2 cores) and
# writes results/report.md, its figures and results/sweeps/*.csv.
report: $(PLANT)
	$(PY) -m cosim report --out-dir results

# FMI cross-check bundles under build/cross-check/ (FMI 2.0 CS, FMI 3.0 CS and ME; the
# native editions: FMI 2.0 and 3.0, CS and ME); fails unless each passes its own check.
crosscheck: $(STAMP_TEST) $(FMU) $(FMU3) $(NATIVE)
	$(PY) -m fmu_src.packaging.crosscheck --fmu $(FMU) --out build/cross-check
	$(PY) -m fmu_src.packaging.crosscheck --fmu $(FMU3) --type cs --out build/cross-check
	$(PY) -m fmu_src.packaging.crosscheck --fmu $(FMU3) --type me --out build/cross-check
	$(PY) -m fmu_src.packaging.crosscheck --fmu build/native/FurutaPendulum.fmu --type cs --out build/cross-check
	$(PY) -m fmu_src.packaging.crosscheck --fmu build/native/FurutaPendulum.fmu --type me --out build/cross-check
	$(PY) -m fmu_src.packaging.crosscheck --fmu build/native/fmi3/FurutaPendulum.fmu --type cs --out build/cross-check
	$(PY) -m fmu_src.packaging.crosscheck --fmu build/native/fmi3/FurutaPendulum.fmu --type me --out build/cross-check

clean:
	rm -rf build results dist .pytest_cache
