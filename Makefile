# buv: the two commands a fresh machine needs are `make train` and `make test`.
PYTHON ?= python3.11
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: setup constraints train test lint bench bench-gpu clean results-fig7 results-table2 results-table3 results-gompertz

# The extras the tests exercise (the [ray] one needs its own environment: see pyproject.toml).
EXTRAS := dev,export,video,optuna,bench

# Creates .venv only if it is missing, then installs buv (editable, with the console scripts) and
# its stack at the exact versions of constraints.txt.
setup: $(STAMP)

$(STAMP): pyproject.toml constraints.txt
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -c constraints.txt -e ".[$(EXTRAS)]"
	@touch $(STAMP)

# Re-pins constraints.txt to what a `make setup` .venv holds (after a dependency changed:
# rm -rf .venv, relax the pin, make setup, make constraints).
constraints: setup
	@{ head -2 constraints.txt; $(PY) -m pip freeze --exclude-editable | grep -v '^pip=='; } > constraints.txt.new
	@mv constraints.txt.new constraints.txt

train: setup
	$(PY) -m buv.train $(ARGS)

# Every test, on TEST_WORKERS pytest-xdist workers (the shared tiny runs are trained once for all
# of them, tests/conftest.py), then the 20 slowest: TEST_WORKERS=0 runs in one process. Worksteal:
# a worker that runs out takes half of the other's queue, so one 30 s test near the end does not
# leave a core idle while the other worker still holds a long queue.
TEST_WORKERS ?= 2

test: setup
	$(PY) -m pytest -q -n $(TEST_WORKERS) --dist worksteal --durations=20 $(ARGS)

lint: setup
	$(PY) -m ruff check .

bench: setup
	$(PY) -m buv.bench env $(ARGS)
	$(PY) -m buv.bench train

# On a machine with a CUDA GPU: the CUDA tests, then the env and train benches at a GPU's sizes
# (N = 4096-65536 vehicles, batch 128-4096; docs/performance.md).
bench-gpu: setup
	$(PY) -m pytest -q tests/test_cuda.py
	$(PY) -m buv.bench scale $(ARGS)

# The paper's experiments, each regenerated from nothing by one command (docs/results.md): the
# training sweeps (runs/<sweep>/, 2 jobs at once), then buv.experiments.results (each run's small
# outputs and the held-out test of its best.pt into docs/results/<experiment>/), then buv.report.
# A sweep that finished is not re-run (runs/<sweep>/.done); `rm -r runs/<sweep>` to redo it.
SEEDS ?= 0,1,2,3,4
FIG7_ALGOS ?= ddpg td3 sac
TABLE2_METHODS ?= method5,method4,method1,method3,method2   # the paper's best first: a sweep cut short keeps it

runs/fig7_%/.done: | setup
	$(PY) -m buv.train -m experiment=fig7 +fig7_algo=$* seed=$(SEEDS) hydra.sweep.dir=runs/fig7_$*
	@touch $@

runs/table2/.done: | setup
	$(PY) -m buv.train -m experiment=table2 +table2_method=$(TABLE2_METHODS) seed=$(SEEDS) hydra.sweep.dir=runs/table2
	@touch $@

# Fig. 7: DDPG, TD3, SAC x {PID, none}.
results-fig7: $(FIG7_ALGOS:%=runs/fig7_%/.done)
	rm -rf docs/results/fig7
	$(PY) -m buv.experiments.results $(FIG7_ALGOS:%=runs/fig7_%) --out docs/results/fig7
	$(PY) -m buv.report docs/results/fig7
	$(PY) -m buv.report.claims docs/results

# Table II: methods 1-5, methods 3-5 with the asynchronous periods of buv/conf/target_update/
# asynchronous.yaml. Every run is checked to compose to the preset it is filed under, so a sweep
# run before methods 4 and 5 took those periods is refused, not filed as them. The committed
# docs/results/table2 holds methods 4 and 5 as first defined (periodic targets at FA = 2),
# relabelled `+table2_method=method{4,5} target_update=periodic`: docs/results.md says how, and
# the rerun of the two methods.
results-table2: runs/table2/.done
	rm -rf docs/results/table2
	$(PY) -m buv.experiments.results runs/table2 --out docs/results/table2
	$(PY) -m buv.report docs/results/table2

# Table III's sensitivity and the Gompertz claim: evaluation-only studies of Fig. 7's DDPG + PID
# policies (jobs 0-4 of runs/fig7_ddpg: supervision=pid, seeds 0-4; the studies refuse two
# checkpoints of one seed).
FIG7_PID_RUNS ?= $(foreach j,0 1 2 3 4,runs/fig7_ddpg/$(j))

results-table3: runs/fig7_ddpg/.done
	rm -rf docs/results/table3
	$(PY) -m buv.experiments.table3 --checkpoints $(FIG7_PID_RUNS) --out docs/results/table3

results-gompertz: runs/fig7_ddpg/.done
	rm -rf docs/results/gompertz
	$(PY) -m buv.experiments.gompertz --checkpoints $(FIG7_PID_RUNS) --out docs/results/gompertz

clean:
	rm -rf .pytest_cache .ruff_cache .hypothesis
