# Two commands do all of the set-up on a fresh machine: `make quickstart` and `make test`.
PY ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
# The CPU build of torch; a GPU user installs their own build into the venv first (make TORCH=...).
TORCH ?= torch==2.13.0
STAMP := $(VENV)/.installed

.PHONY: quickstart test collect bench clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -c "import torch" 2>/dev/null || $(BIN)/python -m pip install -q "$(TORCH)"
	$(BIN)/python -m pip install -q -e ".[test]"
	# robomimic only to prove it reads our files; its declared torchvision does not import beside CPU torch
	$(BIN)/python -m pip install -q --no-deps robomimic==0.3.0
	$(BIN)/python -m pip install -q termcolor psutil
	touch $@

quickstart: $(STAMP)
	$(BIN)/workbench collect --demos-per-task 4 --out out/quickstart.hdf5
	$(BIN)/workbench info out/quickstart.hdf5
	$(BIN)/workbench show out/quickstart.hdf5 --out out/quickstart_sheet.png --gif out/quickstart_demo.gif

test: $(STAMP)
	$(BIN)/python -m pytest -q

collect: $(STAMP)
	$(BIN)/workbench collect --out data/cm.hdf5

bench: $(STAMP)
	$(BIN)/python benchmarks/collect_throughput.py

clean:
	rm -rf out .pytest_cache
