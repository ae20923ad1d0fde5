# pamgen — every target bootstraps its own virtual environment (.venv) on first use.
PYTHON  ?= python3
VENV    := .venv
PY      := $(VENV)/bin/python
PAMGEN  := $(VENV)/bin/pamgen
STAMP   := $(VENV)/.installed
PARAMS  ?= params/reference_rig.toml
OUT     ?= generated
BUILD   := build

.PHONY: setup generate test lint bench clean

setup: $(STAMP)

# quiet set-up: pip's and setuptools' chatter goes to a log, shown only when the install fails
$(STAMP): pyproject.toml
	@echo "setting up $(VENV) (log: $(VENV)/install.log)"
	@$(PYTHON) -m venv $(VENV)
	@$(PY) -m pip install --quiet --upgrade pip > $(VENV)/install.log 2>&1 \
		|| { cat $(VENV)/install.log; exit 1; }
	@$(PY) -m pip install --quiet -e '.[dev]' >> $(VENV)/install.log 2>&1 \
		|| { cat $(VENV)/install.log; exit 1; }
	@touch $(STAMP)

## main job: regenerate the C controller for the bundled default parameters
## (--force: generated/ is under git, so an edited or merged generated file is recoverable there)
generate: $(STAMP)
	$(PAMGEN) generate --params $(PARAMS) --out $(OUT) --force

## the whole test suite (Python, SIL through ctypes, pure-C golden-vector runner)
test: $(STAMP)
	$(PY) -m pytest -q -n auto

lint: $(STAMP)
	$(VENV)/bin/ruff check model codegen tests benchmarks tools firmware_c docs params scenarios data
	$(VENV)/bin/ruff format --check model codegen tests benchmarks tools firmware_c docs params scenarios data

bench: $(STAMP)
	$(PY) -m benchmarks.bench_step

clean:
	rm -rf $(BUILD) .pytest_cache

## embedded targets (Cortex-M4F, QEMU): see firmware_c/embedded.mk
-include firmware_c/embedded.mk

## re-identification from measurement files (make reidentify DATA=DIR)
-include identify.mk
