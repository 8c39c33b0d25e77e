# Fresh machine: `make demo` (set-up + a short train -> test -> plot) or `make test` (set-up + tests).
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
PIP    := $(VENV)/bin/pip
STAMP  := $(VENV)/.installed

.PHONY: install test demo bench clean

install: $(STAMP)

# torch is pinned first so pip takes the CPU build on this machine's disk, never a CUDA one.
$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PIP) install --quiet --upgrade pip
	$(PIP) install --quiet "torch==2.13.0"
	$(PIP) install --quiet -e ".[test,ray]"
	touch $(STAMP)

test: install
	$(PY) -m pytest

# A few-minute end-to-end run on path 1: train (reduced budget) -> test -> plot. Each call
# writes a new run folder runs/demo_<time>/ (run folders are never overwritten).
DEMO := runs/demo_$(shell date +%Y%m%d_%H%M%S)
demo: install
	$(VENV)/bin/lsacpid train path=path1 run.name=$(notdir $(DEMO)) run.episodes=12 \
		run.eval_every=6 run.eval_episodes=2
	$(VENV)/bin/lsacpid test $(DEMO) --path path1 --episodes 5
	$(VENV)/bin/lsacpid plot $(DEMO)
	@echo "demo results in $(DEMO)/: config.yaml, metrics.csv, eval.csv, test_path1.csv, checkpoints/, plots/"

bench: install
	for b in bench/bench_*.py; do echo "== $$b"; $(PY) $$b || exit 1; done

clean:
	rm -rf $(VENV) build *.egg-info
