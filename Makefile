# Fresh machine: `make demo` (set-up + a short train -> test -> plot) or `make test` (set-up + tests).
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
PIP    := $(VENV)/bin/pip
STAMP  := $(VENV)/.installed

.PHONY: install test check demo tables real-tables robustness paper paper-save paper-restore bench clean

install: $(STAMP)

# torch is pinned first so pip takes the CPU build on this machine's disk, never a CUDA one.
$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PIP) install --quiet --upgrade pip
	$(PIP) install --quiet "torch==2.13.0"
	$(PIP) install --quiet -e ".[test,ray]"
	touch $(STAMP)

# The full suite (what CI runs), on two worker processes (pytest-xdist; TEST_WORKERS=0 runs it in
# one); a skip that tests/conftest.py's ALLOWED_SKIPS does not list fails it, and every skip's
# reason is printed (-rs).
TEST_WORKERS ?= 2
test: install
	$(PY) -m pytest --strict-skips -rs -n $(TEST_WORKERS) --dist worksteal

# The quick tier for the edit loop: all but the tests marked slow (tests/conftest.py: SLOW).
check: install
	$(PY) -m pytest -m "not slow"

# A few-minute end-to-end run on path 1: train (reduced budget) -> test -> plot. Each call
# writes a new run folder runs/demo_<time>/ (run folders are never overwritten).
DEMO := runs/demo_$(shell date +%Y%m%d_%H%M%S)
demo: install
	$(VENV)/bin/lsacpid train path=path1 run.name=$(notdir $(DEMO)) run.episodes=12 \
		run.eval_every=6 run.eval_episodes=2
	$(VENV)/bin/lsacpid test $(DEMO) --path path1 --episodes 5
	$(VENV)/bin/lsacpid plot $(DEMO)
	@echo "demo results in $(DEMO)/: config.yaml, metrics.csv, eval.csv, test_path1__trials=5.csv, checkpoints/, plots/"

# Seeds 0 .. N-1 of a knob N: $(call seeds,N).

# *_OVERRIDES: config overrides given to every training (and to the fixed-gain baseline) of a
# study target, e.g. the plant of the results before the delay budget (issue 24; its gains were
# searched on it):
#   make paper PAPER_OVERRIDES=robot=p3at_delay02 PAPER_GAINS=docs/baseline_plant/search_gains.yaml
seeds = $(shell seq 0 $$(( $(1) - 1 )))

# Where the study's jobs run (every training and test job of make paper, tables, real-tables):
# PAPER_BACKEND local (each job its own process, *_WORKERS at a time) or ray (each job a Ray task
# of one CPU; PAPER_ADDRESS auto, HOST:PORT or ray://HOST:10001 joins a cluster, empty starts a
# local Ray instance of *_WORKERS CPUs). Results do not depend on it (docs/sweeps_and_plots.md).
PAPER_BACKEND ?= local
PAPER_ADDRESS ?=
BACKEND_ARGS  := --backend $(PAPER_BACKEND)$(if $(PAPER_ADDRESS), --address $(PAPER_ADDRESS))

# The paper's Tables 2 and 3 in one command: Models 1-3 (the default algo, seeds 0 .. TABLES_SEEDS-1;
# seed 0 is the shipped model) trained on paths 1-3 by one sweep (two at a time; a rerun skips
# finished models and resumes an interrupted one), then every model tested on every path
# (TABLES_TRIALS seeded trials each, two tests at a time): TABLES_OUT.csv / TABLES_OUT.md. About
# 40 min on two cores for one seed (README, "The paper's Tables 2 and 3").
TABLES_EPISODES ?= 400
TABLES_SEEDS    ?= 1
TABLES_TRIALS   ?= 20
TABLES_WORKERS  ?= 2
TABLES_DIR      ?= runs/sweeps/paper_tables
TABLES_OUT      ?= $(TABLES_DIR)/tables
TABLES_OVERRIDES ?=
tables: install
	$(VENV)/bin/lsacpid sweep-lambda path=path1,path2,path3 $(TABLES_OVERRIDES) run.episodes=$(TABLES_EPISODES) --seeds $(TABLES_SEEDS) \
		--workers $(TABLES_WORKERS) --root $(patsubst %/,%,$(dir $(TABLES_DIR))) --name $(notdir $(TABLES_DIR)) $(BACKEND_ARGS)
	$(VENV)/bin/lsacpid cross-validate $(foreach i,1 2 3,$(foreach s,$(call seeds,$(TABLES_SEEDS)),$(TABLES_DIR)/path=path$(i)__seed=$(s))) \
		--paths path1,path2,path3 --episodes $(TABLES_TRIALS) --workers $(TABLES_WORKERS) --out $(TABLES_OUT) $(BACKEND_ARGS)

# The paper's real-robot Tables 4 and 5 and its tracking-error figure in one command: LSAC-PID
# (lambda = 1) and SAC-PID (lambda = 0) Model 2 trained on path 2 with the P3-AT by one sweep
# (seed 0, REAL_EPISODES each, two at a time; a rerun skips finished models and resumes an
# interrupted one; lambda = 1 is make tables' Model 2 config), then both tested on the mecanum
# robot on the grey real paths (REAL_TRIALS seeded trials; tests cached in the run folders) beside
# the fixed-gain baseline of REAL_GAINS (tuned on the P3-AT): REAL_OUT.{csv,md}, REAL_OUT_traces.csv,
# REAL_OUT_tracking_error.{png,pdf}.
REAL_EPISODES ?= $(TABLES_EPISODES)
REAL_TRIALS   ?= 10
REAL_WORKERS  ?= 2
REAL_DIR      ?= runs/sweeps/real_tables
REAL_OUT      ?= $(REAL_DIR)/real_tables
REAL_GAINS    ?= docs/baseline_plant/box_search_gains.yaml
REAL_OVERRIDES ?=
real-tables: install
	$(VENV)/bin/lsacpid sweep-lambda path=path2 algo.lam=1,0 $(REAL_OVERRIDES) run.episodes=$(REAL_EPISODES) --seeds 1 \
		--workers $(REAL_WORKERS) --root $(patsubst %/,%,$(dir $(REAL_DIR))) --name $(notdir $(REAL_DIR)) $(BACKEND_ARGS)
	$(VENV)/bin/lsacpid real-tables $(REAL_DIR)/algo.lam=1__seed=0 $(REAL_DIR)/algo.lam=0__seed=0 \
		--baseline-gains $(REAL_GAINS) --trials $(REAL_TRIALS) --workers $(REAL_WORKERS) --out $(REAL_OUT) $(BACKEND_ARGS)

# Robustness (issue 25): every ROBUST_CONTROLLERS (run folders and/or gains files of `lsacpid
# baseline --save`) on every condition of ROBUST_GRID (configs/conditions/NAME.yaml or a file) and
# every path of ROBUST_PATHS, ROBUST_TRIALS seeded trials each, ROBUST_WORKERS tests at a time (each
# its own process, or a Ray task on PAPER_BACKEND=ray): ROBUST_OUT/robustness.{csv,md,png}. Tests are cached (run folders' in the run
# folders, gains files' in ROBUST_OUT/gains_tests/): a rerun tests only what is missing. The
# default is the fixed-gain PID alone; the study's contenders are listed in docs/conditions.md.
ROBUST_CONTROLLERS ?= $(REAL_GAINS)
ROBUST_GRID        ?= robustness
ROBUST_PATHS       ?= path1,path2,path3
ROBUST_TRIALS      ?= 10
ROBUST_WORKERS     ?= 2
ROBUST_OUT         ?= runs/robustness
robustness: install
	$(VENV)/bin/lsacpid robustness $(ROBUST_CONTROLLERS) --grid $(ROBUST_GRID) --paths $(ROBUST_PATHS) \
		--episodes $(ROBUST_TRIALS) --workers $(ROBUST_WORKERS) --out $(ROBUST_OUT) $(BACKEND_ARGS)

# The whole study in one command (issue 15), into PAPER_DIR, resumable (each step skips what is
# finished and resumes what was interrupted: sweeps by their markers, tests by their caches):
#  1. the lambda study: sweep-lambda algo.lam=0,0.35,1,1.5 path=path2, PAPER_SEEDS seeds,
#     PAPER_EPISODES episodes each (200: the issue's budget, about 2 h on 2 cores);
#  2. the fixed PID (issue 30, lsacpid search-gains into PAPER_DIR/fixed_pid/): at the learners' budget
#     (the median env steps of step 1's lambda = 1 trainings), the samplers random, tpe and cmaes x
#     PAPER_SEEDS search seeds on path 2 (nominal/), each search's gains tested (PAPER_TRIALS trials);
#     the best sampler by the rule of docs/paper_study.md (nominal/best.yaml) searched on paths 1 and 3
#     (seed 0, paths13/), giving fixed_pid/gains.yaml (paths 1-3: PAPER_GAINS' default), and with sim=randomized
#     on path 2 over PAPER_SEEDS seeds (randomized/: the robust fixed PID of docs/conditions.md);
#  3. the ablation: lambda = 1 with r_{t-1} in the observation (env.obs_prev_reward=true);
#  4. SB3's SAC (sweep-lambda --trainer sb3: the runs train-sb3 writes) on the same env, config
#     (lambda = 1, as LSAC), budget and seeds, sb3/seed=S;
#  5. smooth gains and residual learning (issue 26), lambda = 1 on path 2 with the same budget and
#     seeds, one sweep each: CAPS (algo=lsac_caps), residual gains around PAPER_GAINS
#     (control.centre; its path-2 gains, the fixed PID's), both, and the learned temperature
#     (algo.auto_alpha=true);
#  6. robustness (issue 25, docs/conditions.md): LSAC (lambda = 1) and SAC (lambda = 0) trained
#     domain-randomised (sim=randomized), the same budget and seeds (randomized/); then make
#     robustness on PAPER_ROBUST_GRID x paths 1-3, PAPER_ROBUST_TRIALS trials each, of the seven
#     contenders of every seed: the lambda study's and the randomised sweep's lambda = 1 and 0 runs,
#     the fixed PIDs tuned nominal and randomised, fixed_pid/{nominal,randomized}/seed=K.yaml, and the
#     best of step 5's sweeps by a rule fixed beforehand (lsacpid.experiments.smooth_contender: the
#     highest IQM final success, then the lowest |e_m|; smooth_contender.txt names its runs)
#     (robustness/robustness.{csv,md,png});
#  7. Models 1-3 over PAPER_MODEL_SEEDS seeds of PAPER_MODEL_EPISODES episodes (400, the shipped
#     models' budget: seed 0 is the shipped model) tested on every path (make tables: Tables 2-3);
#  8. Tables 4-5 (make real-tables: LSAC-PID and SAC-PID Model 2 of PAPER_MODEL_EPISODES, seed 0);
#  9. the fixed-gain PID (lsacpid baseline --load PAPER_GAINS) on paths 1-3, one test job per path;
# 10. the six gains along one test lap of Model 2 (lsacpid plot-gains: the lambda study's seed-0
#     LSAC and SAC, SB3's seed 0 and the fixed PID on path 2);
# 11. lsacpid report: PAPER_OUT (default PAPER_DIR/RESULTS.md) and its figures beside it.
# It first prints its plan (jobs, CPU-hours, wall hours on PAPER_WORKERS; lsacpid.experiments.study_plan).
# Every training, search and test job runs on PAPER_BACKEND (above). Cost (measured) and details: docs/paper_study.md.
PAPER_SEEDS          ?= 5
PAPER_MODEL_SEEDS    ?= 3
PAPER_EPISODES       ?= 200
PAPER_MODEL_EPISODES ?= $(TABLES_EPISODES)
PAPER_TRIALS         ?= 20
PAPER_REAL_TRIALS    ?= 10
PAPER_WORKERS        ?= 2
PAPER_DIR            ?= runs/paper
PAPER_GAINS          ?= $(PAPER_DIR)/fixed_pid/gains.yaml
PAPER_OUT            ?= $(PAPER_DIR)/RESULTS.md
PAPER_OVERRIDES      ?=
# The robustness study's grid and trials per condition and path, pre-registered (docs/conditions.md,
# "The contenders"); a smaller grid (e.g. smoke) is for a reduced check only.
PAPER_ROBUST_GRID    ?= robustness
PAPER_ROBUST_TRIALS  ?= 10
# Its contenders, per seed K: LSAC and SAC trained nominal (the lambda study's runs) and randomised,
# and the fixed PIDs tuned nominal and randomised (the files of the fixed-PID search step); the
# smooth-gains contender's runs are added when step 5 has chosen it (PAPER_SMOOTH_CONTENDER).
PAPER_ROBUST_CONTROLLERS = $(strip $(foreach s,$(call seeds,$(PAPER_SEEDS)),$(foreach d,lambda randomized,\
	$(foreach l,1 0,$(PAPER_DIR)/$(d)/algo.lam=$(l)__seed=$(s))) \
	$(foreach t,nominal randomized,$(PAPER_DIR)/fixed_pid/$(t)/seed=$(s).yaml)))
LSACPID              := $(VENV)/bin/lsacpid
PAPER_SWEEP          := $(PAPER_OVERRIDES) run.episodes=$(PAPER_EPISODES) --seeds $(PAPER_SEEDS) --workers $(PAPER_WORKERS) --root $(PAPER_DIR) $(BACKEND_ARGS)
PAPER_PLAN           := $(PY) -m lsacpid.experiments.study_plan --seeds $(PAPER_SEEDS) --model-seeds $(PAPER_MODEL_SEEDS) \
	--episodes $(PAPER_EPISODES) --model-episodes $(PAPER_MODEL_EPISODES) --trials $(PAPER_TRIALS) \
	--real-trials $(PAPER_REAL_TRIALS) --robust-grid $(PAPER_ROBUST_GRID) --robust-trials $(PAPER_ROBUST_TRIALS) \
	--workers $(PAPER_WORKERS) --study $(PAPER_DIR)
PAPER_SEARCH         := $(PAPER_OVERRIDES) --budget-from $(PAPER_DIR)/lambda --trials $(PAPER_TRIALS) --workers $(PAPER_WORKERS) $(BACKEND_ARGS)
PAPER_FIXED          := $(PAPER_DIR)/fixed_pid
PAPER_SMOOTH_CONTENDER := $(PAPER_DIR)/smooth_contender.txt
PAPER_T0             := $(shell date +%s)
paper: install
	@$(PAPER_PLAN)
	mkdir -p $(PAPER_DIR)
	$(LSACPID) sweep-lambda algo.lam=0,0.35,1,1.5 path=path2 $(PAPER_SWEEP) --name lambda
	@$(PAPER_PLAN) --after 1 --since $(PAPER_T0)
	mkdir -p $(PAPER_FIXED)
	$(LSACPID) search-gains path2 --samplers random,tpe,cmaes --seeds $(PAPER_SEEDS) $(PAPER_SEARCH) --out $(PAPER_FIXED)/nominal \
		--save $(PAPER_FIXED)/gains.yaml
	$(LSACPID) search-gains path1,path3 --sampler-from $(PAPER_FIXED)/nominal --seeds 1 $(PAPER_SEARCH) \
		--out $(PAPER_FIXED)/paths13 --save $(PAPER_FIXED)/gains.yaml
	$(LSACPID) search-gains path2 sim=randomized --sampler-from $(PAPER_FIXED)/nominal --seeds $(PAPER_SEEDS) $(PAPER_SEARCH) \
		--out $(PAPER_FIXED)/randomized
	@$(PAPER_PLAN) --after 2 --since $(PAPER_T0)
	$(LSACPID) sweep-lambda algo.lam=1 path=path2 env.obs_prev_reward=true $(PAPER_SWEEP) --name obs_prev_reward
	@$(PAPER_PLAN) --after 3 --since $(PAPER_T0)
	$(LSACPID) sweep-lambda algo.lam=1 path=path2 $(PAPER_SWEEP) --trainer sb3 --name sb3
	@$(PAPER_PLAN) --after 4 --since $(PAPER_T0)
	$(LSACPID) sweep-lambda algo=lsac_caps algo.lam=1 path=path2 $(PAPER_SWEEP) --name caps
	$(LSACPID) sweep-lambda algo.lam=1 path=path2 control.centre=$(PAPER_GAINS) $(PAPER_SWEEP) --name residual
	$(LSACPID) sweep-lambda algo=lsac_caps algo.lam=1 path=path2 control.centre=$(PAPER_GAINS) $(PAPER_SWEEP) \
		--name residual_caps
	$(LSACPID) sweep-lambda algo.lam=1 path=path2 algo.auto_alpha=true $(PAPER_SWEEP) --name auto_alpha
	@$(PAPER_PLAN) --after 5 --since $(PAPER_T0)
	$(LSACPID) sweep-lambda algo.lam=1,0 path=path2 sim=randomized $(PAPER_SWEEP) --name randomized
	@$(PAPER_PLAN) --after 6 --since $(PAPER_T0)
	$(PY) -m lsacpid.experiments.smooth_contender $(foreach n,caps residual residual_caps auto_alpha,$(PAPER_DIR)/$(n)) \
		--out $(PAPER_SMOOTH_CONTENDER)
	$(MAKE) --no-print-directory robustness ROBUST_CONTROLLERS="$(PAPER_ROBUST_CONTROLLERS) $$(tr '\n' ' ' < $(PAPER_SMOOTH_CONTENDER))" \
		ROBUST_GRID=$(PAPER_ROBUST_GRID) \
		ROBUST_PATHS=path1,path2,path3 ROBUST_TRIALS=$(PAPER_ROBUST_TRIALS) ROBUST_WORKERS=$(PAPER_WORKERS) \
		ROBUST_OUT=$(PAPER_DIR)/robustness
	@$(PAPER_PLAN) --after 7 --since $(PAPER_T0)
	$(MAKE) --no-print-directory tables TABLES_SEEDS=$(PAPER_MODEL_SEEDS) TABLES_EPISODES=$(PAPER_MODEL_EPISODES) \
		TABLES_TRIALS=$(PAPER_TRIALS) TABLES_WORKERS=$(PAPER_WORKERS) TABLES_DIR=$(PAPER_DIR)/tables \
		TABLES_OVERRIDES="$(PAPER_OVERRIDES)"
	@$(PAPER_PLAN) --after 9 --since $(PAPER_T0)
	$(MAKE) --no-print-directory real-tables REAL_EPISODES=$(PAPER_MODEL_EPISODES) REAL_TRIALS=$(PAPER_REAL_TRIALS) \
		REAL_WORKERS=$(PAPER_WORKERS) REAL_GAINS=$(PAPER_GAINS) REAL_DIR=$(PAPER_DIR)/real REAL_OUT=$(PAPER_DIR)/real_tables \
		REAL_OVERRIDES="$(PAPER_OVERRIDES)"
	@$(PAPER_PLAN) --after 11 --since $(PAPER_T0)
	test -f $(PAPER_DIR)/baseline.csv || $(LSACPID) baseline path1,path2,path3 $(PAPER_OVERRIDES) --load $(PAPER_GAINS) \
		--episodes $(PAPER_TRIALS) --workers $(PAPER_WORKERS) --csv $(PAPER_DIR)/baseline.csv $(BACKEND_ARGS)
	@$(PAPER_PLAN) --after 12 --since $(PAPER_T0)
	test -f $(PAPER_DIR)/gains.png || $(LSACPID) plot-gains $(PAPER_DIR)/lambda/algo.lam=1__seed=0 \
		$(PAPER_DIR)/lambda/algo.lam=0__seed=0 $(PAPER_DIR)/sb3/seed=0 --path path2 --baseline-gains $(PAPER_GAINS) \
		--out $(PAPER_DIR)/gains.png
	$(LSACPID) report $(PAPER_DIR)/lambda $(PAPER_DIR)/obs_prev_reward $(PAPER_DIR)/sb3 $(PAPER_DIR)/caps \
		$(PAPER_DIR)/residual $(PAPER_DIR)/residual_caps $(PAPER_DIR)/auto_alpha $(PAPER_DIR)/tables $(PAPER_DIR)/real \
		$(PAPER_DIR)/tables/tables.csv $(PAPER_DIR)/baseline.csv $(PAPER_FIXED)/nominal/searches.csv $(PAPER_DIR)/real_tables.csv \
		$(PAPER_DIR)/real_tables_tracking_error.png $(PAPER_DIR)/gains.png $(PAPER_DIR)/robustness --out $(PAPER_OUT) --force

# A study longer than a working session: `make paper-save` copies what PAPER_DIR has finished
# into PAPER_ARCHIVE, a folder to commit (finished trainings without their replay buffers, which
# serve only to resume; unfinished trials are left out and train again); `make paper-restore`
# copies it back into a fresh checkout's PAPER_DIR, where `make paper` goes on with the rest
# (lsacpid/storage/archive.py).
PAPER_ARCHIVE ?= archive/$(notdir $(PAPER_DIR))
paper-save: install
	$(PY) -m lsacpid.storage.archive save $(PAPER_DIR) $(PAPER_ARCHIVE)
paper-restore: install
	$(PY) -m lsacpid.storage.archive restore $(PAPER_ARCHIVE) $(PAPER_DIR)

bench: install
	for b in bench/bench_*.py; do echo "== $$b"; $(PY) $$b || exit 1; done

clean:
	rm -rf $(VENV) build *.egg-info
