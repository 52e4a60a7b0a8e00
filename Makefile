# The README's two commands: `make test` and `make eval`. Everything a fresh machine needs is installed here.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-stamp
# torch 2.13.0 (CPU build) is the one this machine kind keeps on disk; any other resolves to a multi-GB CUDA build.
TORCH  ?= torch==2.13.0

export MUJOCO_GL ?= egl

.PHONY: test lint eval figures bench docs clean train train-scratch results benchmark

# The shipped residual policy: a fixed-seed SAC run (reward scale σ_p = 1 mm), then a fine-tuning run from its best
# model with a sharper reward (σ_p = 0.2 mm); the fine-tuned best model is copied to scara_policies/residual-id, exported to
# the safe format scara-eval loads (policy.json + policy.safetensors), then measured.
TRAIN_STEPS ?= 120000
FINE_STEPS  ?= 40000
train: $(STAMP)
	rm -rf runs/residual-id runs/residual-id-fine
	$(VENV)/bin/scara-train --out runs/residual-id --steps $(TRAIN_STEPS) --seed 0 --no-progress
	$(VENV)/bin/scara-train --out runs/residual-id-fine --init runs/residual-id --position-scale 0.0002 \
	   --steps $(FINE_STEPS) --seed 0 --no-progress
	mkdir -p scara_policies/residual-id
	cp runs/residual-id-fine/config.json runs/residual-id-fine/model.zip runs/residual-id-fine/eval.json \
	   runs/residual-id-fine/summary.json scara_policies/residual-id/
	cp runs/residual-id/eval.json scara_policies/residual-id/eval_base.json
	cp runs/residual-id/summary.json scara_policies/residual-id/summary_base.json
	$(PY) -m scara_training.export scara_policies/residual-id
	$(PY) -m scara_training.verify scara_policies/residual-id

# Plain RL from scratch, the number that shows what the model-based prior is worth: the same algorithm, budget and
# schedule as `train`, acting on torques directly (Scara-Track-v0 at the residual's 10 ms, --base none).
train-scratch: $(STAMP)
	rm -rf runs/scratch-sac runs/scratch-sac-fine
	$(VENV)/bin/scara-train --out runs/scratch-sac --base none --steps $(TRAIN_STEPS) --seed 0 --no-progress
	$(VENV)/bin/scara-train --out runs/scratch-sac-fine --init runs/scratch-sac --base none --position-scale 0.0002 \
	   --steps $(FINE_STEPS) --seed 0 --no-progress
	mkdir -p scara_policies/scratch-sac
	cp runs/scratch-sac-fine/config.json runs/scratch-sac-fine/model.zip runs/scratch-sac-fine/eval.json \
	   runs/scratch-sac-fine/summary.json scara_policies/scratch-sac/
	$(PY) -m scara_training.export scara_policies/scratch-sac

$(STAMP): pyproject.toml Makefile
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check "$(TORCH)"
	$(PY) -m pip install --quiet --disable-pip-version-check -e ".[train,dev]"
	touch $(STAMP)

lint: $(STAMP)
	$(VENV)/bin/ruff check .

test: lint
	$(PY) -m pytest -q

eval: $(STAMP)
	$(VENV)/bin/scara-eval --out results/latest --force

# Every figure of the report scenario into results/figures/ (docs/evals.md lists them); those docs/ shows are copied
# to docs/img/ (docs/baselines.md#figures).
DOC_FIGURES := compare_error manipulability ik_clik_second_order ik_pinv_path ik_manipulability \
               robust_phase_robust_eps0.001 pi_hat_adaptive
figures: $(STAMP)
	$(VENV)/bin/scara-eval --out results/figures --force --quiet
	for f in $(DOC_FIGURES); do cp results/figures/$$f.png docs/img/eval_$$f.png || exit 1; done
	cp results/figures/controller_robust_eps0.001.png docs/img/eval_controller_robust.png

bench: $(STAMP)
	for b in benchmarks/*.py; do echo "== $$b"; $(PY) $$b || exit 1; done

docs: $(STAMP)
	$(PY) tools/doc_tables.py

# The numbers README and docs show: a fresh evaluation of the report scenario, its metrics kept in docs/.
results: $(STAMP)
	$(VENV)/bin/scara-eval --out results/docs --force --no-figures --quiet
	cp results/docs/metrics.json docs/report_metrics.json
	$(PY) tools/doc_tables.py

# Every controller and policy on every benchmark scenario, BENCH_SEEDS paths or seeds where a scenario draws them
# (the committed table: 5, ~13 min on a loaded machine; 20 takes about four times as long): the table of
# docs/evals.md#the-benchmark (its metrics kept in docs/benchmark_metrics.json).
BENCH_SEEDS ?= 20
BENCH_SCENARIOS ?= report,nominal,heavy,random,sweep,pick_place,pick_place_random,latency,torque_noise,randomized,force_pulse
benchmark: $(STAMP)
	$(VENV)/bin/scara-eval --scenarios $(BENCH_SCENARIOS) --seeds $(BENCH_SEEDS) --ik none --no-figures --quiet \
	   --out results/benchmark --force
	cp results/benchmark/metrics.json docs/benchmark_metrics.json
	$(PY) tools/doc_tables.py

clean:
	rm -rf $(VENV) .pytest_cache build
