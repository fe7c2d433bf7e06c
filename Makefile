# Two commands do all of the set-up on a fresh machine: `make quickstart` and `make test`.
PY ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
# The CPU build of torch; a GPU user installs their own build into the venv first (make TORCH=...).
TORCH ?= torch==2.13.0
STAMP := $(VENV)/.installed

.PHONY: quickstart smoke-grid test test-fast collect reproduce-cpu bench clean

$(STAMP): pyproject.toml setup.py
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -c "import torch" 2>/dev/null || $(BIN)/python -m pip install -q "$(TORCH)"
	# the distribution was called `workbench` before it had a name of its own: drop a stale editable install
	$(BIN)/python -m pip uninstall -q -y workbench 2>/dev/null || true
	$(BIN)/python -m pip install -q -e ".[test,ray]"
	# robomimic only to prove it reads our files; its declared torchvision does not import beside CPU torch
	$(BIN)/python -m pip install -q --no-deps robomimic==0.3.0
	$(BIN)/python -m pip install -q termcolor psutil
	touch $@

# the whole loop on its small default: one MSRnet that learns *where* (the cpu profile at 160x120, 20 epochs at a
# peak learning rate of 1e-3, its weights' moving average kept and scored: a short run at the profile's 2e-3 ends on
# the steep part of its curve, where the last weights swing; docs/training.md), scored on a held-out test set beside
# the per-task-mean floor, and its heatmap. No water in the pours (--water none): the quickstart scores the paper's
# criterion through FK, which needs no particles, and the collection takes half the time. No synthetic clutter
# (--clutter 0): it trains for unseen distractors, and the quickstart's scenes are simple. fp32 on two threads,
# pinned: the same arithmetic on any machine of this kind with two cores or more (the thread count changes the order
# of a convolution's sums); the recipe holds on one thread too (docs/results.md, "The quickstart's recipe")
QS := out/quickstart
QS_DATA := --scenes simple --resolution 160x120 --water none --quiet
QS_TRAIN := --scenes simple --profile cpu --epochs 20 --lr 1e-3 --ema 0.98 --clutter 0 --precision fp32
QS_THREADS := OMP_NUM_THREADS=2
quickstart: $(STAMP)
	$(BIN)/workbench collect $(QS_DATA) --demos-per-task 300 --out $(QS)/cm.hdf5
	$(BIN)/workbench collect $(QS_DATA) --demos-per-task 50 --seed 1000 --out $(QS)/test.hdf5
	$(QS_THREADS) $(BIN)/workbench train --dataset $(QS)/cm.hdf5 $(QS_TRAIN) --out $(QS)/msrnet --overwrite --quiet
	@# the evaluation computes mostly on one core: the contact sheet is drawn on the other meanwhile
	$(BIN)/workbench show $(QS)/cm.hdf5 --out $(QS)/contact_sheet.png --gif $(QS)/demo.gif & shown=$$!; \
	$(QS_THREADS) $(BIN)/workbench evaluate --checkpoint $(QS)/msrnet/best.pt --dataset $(QS)/test.hdf5 --split all --floor --out $(QS)/msrnet/eval_heldout; \
	scored=$$?; wait $$shown && test $$scored = 0
	$(BIN)/workbench heatmap --results $(QS)/msrnet/eval_heldout/results.json --out $(QS)/heatmap_msrnet.png
	@echo "quickstart wrote everything under $(QS)/: the MSRnet run (msrnet/, its held-out results in eval_heldout/),"
	@echo "its heatmap, contact_sheet.png and demo.gif"

# the Tables I-III grid at the smoke profile: seconds a model, the tables' structure, not their numbers
smoke-grid: $(STAMP)
	$(BIN)/workbench reproduce --profile smoke --runs $(QS)/smoke-grid --quiet

# the whole suite, on both cores (pytest-xdist: each test file's tests share a worker, Ray's and DDP's included;
# the files in tests/conftest.py's order, longest first)
test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/mypy
	$(BIN)/python -m pytest -q -n 2 --dist loadfile --no-loadscope-reorder --durations=40

# the edit-test loop: everything but the collections, trainings and whole studies marked slow
test-fast: $(STAMP)
	$(BIN)/python -m pytest -q -n 2 --dist loadfile -m "not slow"

collect: $(STAMP)
	$(BIN)/workbench collect --out data/cm.hdf5

# the paper's grid at the cpu profile, collection, held-out test set and data-scaling study included; two
# trainings side by side on one thread each (on 2 cores that finishes sooner than one after another on two)
reproduce-cpu: $(STAMP)
	$(BIN)/workbench reproduce --profile cpu --runs runs/reproduce-cpu --parallel 2

bench: $(STAMP)
	$(BIN)/python benchmarks/collect_throughput.py
	test -f data/cm.hdf5 || $(BIN)/workbench collect --out data/cm.hdf5
	$(BIN)/python benchmarks/train_throughput.py --dataset data/cm.hdf5
	$(BIN)/python benchmarks/train_roofline.py --dataset data/cm.hdf5 --profiles cpu
	$(BIN)/python benchmarks/fk_throughput.py
	$(BIN)/python benchmarks/views_cost.py
	$(BIN)/python benchmarks/rollout_workers.py
	$(BIN)/python benchmarks/export_lerobot.py
	$(BIN)/python benchmarks/env_step.py --renderers tiny,egl

clean:
	rm -rf out .pytest_cache
