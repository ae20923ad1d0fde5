# pamgen — every target bootstraps its own virtual environment (.venv) on first use.
PYTHON  ?= python3
VENV    := .venv
PY      := $(VENV)/bin/python
PAMGEN  := $(VENV)/bin/pamgen
STAMP   := $(VENV)/.installed
PARAMS  ?= params/reference_rig.toml
OUT     ?= generated
BUILD   := build
# extras to install (pyproject.toml [project.optional-dependencies]), comma-separated
EXTRAS  ?= dev
# exact versions of every package (ranges live in pyproject.toml): the set the tests and
# generated/MANIFEST.json are made with
CONSTRAINTS := constraints.txt

.PHONY: setup generate test lint bench bench-sim bench-accuracy clean constraints figures misra \
	docs docs-check docs-slow docs-check-slow

setup: $(STAMP)

# quiet set-up: pip's and setuptools' chatter goes to a log, shown only when the install fails
$(STAMP): pyproject.toml $(CONSTRAINTS)
	@echo "setting up $(VENV) (log: $(VENV)/install.log)"
	@$(PYTHON) -m venv $(VENV)
	@$(PY) -m pip install --quiet -c $(CONSTRAINTS) --upgrade pip > $(VENV)/install.log 2>&1 \
		|| { cat $(VENV)/install.log; exit 1; }
	@$(PY) -m pip install --quiet -c $(CONSTRAINTS) -e '.[$(EXTRAS)]' >> $(VENV)/install.log 2>&1 \
		|| { cat $(VENV)/install.log; exit 1; }
	@touch $(STAMP)

## re-pin constraints.txt from the current environment (after changing a range in pyproject.toml
## or upgrading a package in .venv); then `make generate`: MANIFEST.json records the versions
constraints:
	@{ echo "# Exact versions pamgen is tested with; ranges are in pyproject.toml."; \
	   echo "# Used as: pip install -c constraints.txt -e '.[dev]' (make setup, .ci/run)."; \
	   echo "# Regenerate with: make constraints"; \
	   $(PY) -m pip freeze --all --exclude-editable | grep -iv '^pamgen=='; } > $(CONSTRAINTS)

## main job: regenerate the C controller for the bundled default parameters
## (--force: generated/ is under git, so an edited or merged generated file is recoverable there)
generate: $(STAMP)
	$(PAMGEN) generate --params $(PARAMS) --out $(OUT) --force

## the whole test suite (Python, SIL through ctypes, pure-C golden-vector runner). Its Python
## processes (the workers and the pamgen subprocesses the tests start) write their modules'
## bytecode (__pycache__, ignored by git) also where the environment sets
## PYTHONDONTWRITEBYTECODE: pamgen's modules and the tests' rewritten asserts are compiled
## once per checkout instead of once per process. One BLAS thread per process: the workers
## already use every core, and OpenBLAS's own threads on top of them oversubscribe it (the
## tuning and identification tests took several times their single-process time)
test: $(STAMP)
	env -u PYTHONDONTWRITEBYTECODE OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 \
	  $(PY) -m pytest -q -n auto --dist loadgroup

## re-make every measured number and figure of README and docs (docs/numbers.json, docs/img)
## from the commands (tools/docs_sources.py says which); `make docs-check` compares instead
## (the target's figures come from make target-report's build: the cross toolchain is needed)
docs: $(STAMP) firmware-m4 experiments-m4
	$(PY) -m tools.docs_check --write

## the docs' numbers and figures' data against a new measurement (CI runs it after make test)
docs-check: $(STAMP) firmware-m4 experiments-m4
	$(PY) -m tools.docs_check

## the same with the slow sources too (minutes: the command times, the step's time, the
## experiments' times on the rig and the identification chain over its seeds)
docs-slow: $(STAMP) firmware-m4 experiments-m4
	$(PY) -m tools.docs_check --write --slow

docs-check-slow: $(STAMP) firmware-m4 experiments-m4
	$(PY) -m tools.docs_check --slow

figures: docs

lint: $(STAMP)
	$(VENV)/bin/ruff check pamgen core model codegen sim verify identify cli firmware_c tests benchmarks tools params scenarios data
	$(VENV)/bin/ruff format --check pamgen core model codegen sim verify identify cli firmware_c tests benchmarks tools params scenarios data

bench: $(STAMP)
	$(PY) -m benchmarks.bench_step
	$(PY) -m benchmarks.bench_commands
	$(PY) -m benchmarks.bench_robustness
	$(PY) -m benchmarks.bench_startup
	$(PY) -m benchmarks.bench_effects
	$(PY) -m benchmarks.bench_reidentify
	$(PY) -m benchmarks.ident_effects_table

## MISRA C:2012 (cppcheck 2.22's addon) on every generated .c and firmware_c, against
## docs/misra-deviations.md (minutes: pam_traj.c; `make test` checks the small files)
misra: $(STAMP)
	$(PAMGEN) verify --generated $(OUT) --params $(PARAMS) --no-sil --static

## closed-loop C simulation: speed (DP5(4) and RK4 truth) and truth accuracy vs DOP853 (minutes)
bench-sim: $(STAMP)
	$(PY) -m benchmarks.bench_sim

## C plant integrator vs scipy over the whole fig5 loop (minutes)
bench-accuracy: $(STAMP)
	$(PY) -m benchmarks.bench_rig_accuracy

clean:
	rm -rf $(BUILD) .pytest_cache

## embedded targets (Cortex-M4F, QEMU): see firmware_c/embedded.mk
-include firmware_c/embedded.mk

## re-identification from measurement files (make reidentify DATA=DIR)
-include identify.mk
