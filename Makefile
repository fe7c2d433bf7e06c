# Two commands do all of the set-up on a fresh machine: `make quickstart` and `make test`.
PY ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
# The CPU build of torch; a GPU user installs their own build into the venv first (make TORCH=...).
TORCH ?= torch==2.13.0
STAMP := $(VENV)/.installed

.PHONY: quickstart test collect reproduce-cpu bench clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -c "import torch" 2>/dev/null || $(BIN)/python -m pip install -q "$(TORCH)"
	$(BIN)/python -m pip install -q -e ".[test]"
	# robomimic only to prove it reads our files; its declared torchvision does not import beside CPU torch
	$(BIN)/python -m pip install -q --no-deps robomimic==0.3.0
	$(BIN)/python -m pip install -q termcolor psutil
	touch $@

# the whole loop on its small default: collect, train the Tables I-III grid, evaluate, tables, heatmap
quickstart: $(STAMP)
	$(BIN)/workbench reproduce --profile smoke --runs out/quickstart
	$(BIN)/workbench info out/quickstart/cm.hdf5
	$(BIN)/workbench show out/quickstart/cm.hdf5 --out out/quickstart/contact_sheet.png --gif out/quickstart/demo.gif
	@echo "quickstart wrote everything under out/quickstart/: cm.hdf5, tables.md, table_[123].png, heatmap_msrnet.png, contact_sheet.png"

test: $(STAMP)
	$(BIN)/python -m pytest -q

collect: $(STAMP)
	$(BIN)/workbench collect --out data/cm.hdf5

# the paper's grid at the cpu profile on the CM dataset (about half an hour on 2 cores)
reproduce-cpu: $(STAMP)
	$(BIN)/workbench collect --out data/cm.hdf5
	$(BIN)/workbench reproduce --profile cpu --dataset data/cm.hdf5 --runs runs/reproduce-cpu

bench: $(STAMP)
	$(BIN)/python benchmarks/collect_throughput.py
	test -f data/cm.hdf5 || $(BIN)/workbench collect --out data/cm.hdf5
	$(BIN)/python benchmarks/train_throughput.py --dataset data/cm.hdf5
	$(BIN)/python benchmarks/fk_throughput.py

clean:
	rm -rf out .pytest_cache
