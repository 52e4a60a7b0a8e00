# The README's two commands: `make test` and `make eval`. Everything a fresh machine needs is installed here.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
INSTALLED := $(VENV)/.installed-stamp
STAMP  := $(VENV)/.kernels-stamp
FULL   := $(VENV)/.full-stamp
# torch 2.13.0 (CPU build) is the one this machine kind keeps on disk; any other resolves to a multi-GB CUDA build.
TORCH  ?= torch==2.13.0

export MUJOCO_GL ?= egl

.PHONY: test test-all lint eval figures bench docs clean benchmark-ideal benchmark-drives benchmark-learned benchmark-plain \
        identification ilc drive-figures train train-check train-adaptive drive-curves train-profile train-seeds train-drive train-drive-ablation train-ablation train-scratch train-plain \
        train-residual-id results \
        benchmark ablation

# `train`: the method on the real drives (DRIVE_CONFIG, docs/training.md#on-the-real-drives), its seed 0 (a 10 min
# session here) into scara_policies/residual-drive-seeds/seed-0; `train-check` evaluates that run on the benchmark's
# held-out industrial paths against the five shipped seeds' range (tools/train_check.py).
SHIPPED_FILES := config.json eval.json summary.json policy.json policy.safetensors
train: $(STAMP)
	rm -rf runs/residual-drive
	$(VENV)/bin/scara-train --config $(DRIVE_CONFIG) --out runs/residual-drive --seed 0 --no-progress
	rm -rf scara_policies/residual-drive-seeds/seed-0 && mkdir -p scara_policies/residual-drive-seeds/seed-0
	cd runs/residual-drive && cp $(SHIPPED_FILES) ../../scara_policies/residual-drive-seeds/seed-0/

train-check: $(STAMP)
	$(PY) tools/train_check.py runs/residual-drive

# The ideal robot's method (docs/training.md#the-shipped-method): a SAC residual on the adaptive controller, the
# settings of TRAIN_CONFIG; `train-adaptive` trains seed 0 (a 5 min session here) into scara_policies/residual-adaptive,
# `train-seeds` seeds 1-4 into scara_policies/residual-adaptive-seeds/seed-K (the five runs of the ideal benchmark).
TRAIN_CONFIG ?= scara_training/configs/residual_adaptive.toml
train-adaptive: $(STAMP)
	rm -rf runs/residual-adaptive
	$(VENV)/bin/scara-train --config $(TRAIN_CONFIG) --out runs/residual-adaptive --seed 0 --no-progress
	rm -rf scara_policies/residual-adaptive && mkdir -p scara_policies/residual-adaptive
	cd runs/residual-adaptive && cp $(SHIPPED_FILES) model.zip ../../scara_policies/residual-adaptive/

# `make train` and `make train-check` timed on a fresh clone of HEAD (run it alone on the machine):
# docs/train_profile.json, the profile table of docs/training.md#speed.
train-profile: $(STAMP)
	$(PY) tools/train_profile.py
	$(PY) tools/doc_tables.py

# The five shipped seeds' learning curves (docs/training.md#learning-curve): IQM and 95 % interval over seeds ×
# evaluation runs from their eval.json, docs/img/learning_curve.png (and .json); `make docs` and `make train-seeds`.
SEED_CURVE = $(PY) tools/seed_curves.py scara_policies/residual-adaptive scara_policies/residual-adaptive-seeds/seed-* \
	   --out docs/img/learning_curve.png --title "residual-adaptive on the ideal robot: the training's evaluation"

# RAY=1: the seeds as Ray tasks on a local Ray (RAY=ADDRESS: a cluster's), docs/scale.md.
SEEDS ?= 1-4
train-seeds: $(STAMP) $(if $(RAY),$(FULL))
	rm -rf runs/residual-adaptive-seeds
	$(VENV)/bin/scara-train --config $(TRAIN_CONFIG) --out runs/residual-adaptive-seeds --seeds $(SEEDS) --no-progress \
	   $(if $(RAY),--ray $(filter-out 1,$(RAY)))
	for run in runs/residual-adaptive-seeds/seed-*; do k=$${run##*/}; \
	  rm -rf scara_policies/residual-adaptive-seeds/$$k && mkdir -p scara_policies/residual-adaptive-seeds/$$k && \
	  (cd $$run && cp $(SHIPPED_FILES) ../../../scara_policies/residual-adaptive-seeds/$$k/) || exit 1; done
	$(SEED_CURVE)

# The method on the real drives (docs/training.md#on-the-real-drives): DRIVE_CONFIG's residual on the identified
# computed torque + integral, seeds 0-4 into scara_policies/residual-drive-seeds/seed-K (two at a time, one per
# core), the five runs the drive benchmark's statistics are over.
DRIVE_CONFIG ?= scara_training/configs/residual_drive.toml
DRIVE_SEEDS_A ?= 0,2,4
DRIVE_SEEDS_B ?= 1,3
train-drive: $(STAMP)
	rm -rf runs/residual-drive-seeds scara_policies/residual-drive-seeds && mkdir -p runs
	$(VENV)/bin/scara-train --config $(DRIVE_CONFIG) --out runs/residual-drive-seeds --seeds $(DRIVE_SEEDS_A) \
	   --no-progress > runs/residual-drive-a.log & \
	$(VENV)/bin/scara-train --config $(DRIVE_CONFIG) --out runs/residual-drive-seeds --seeds $(DRIVE_SEEDS_B) \
	   --no-progress > runs/residual-drive-b.log; b=$$?; wait $$!; a=$$?; [ $$a = 0 ] && [ $$b = 0 ]
	for run in runs/residual-drive-seeds/seed-*; do k=$${run##*/}; \
	  mkdir -p scara_policies/residual-drive-seeds/$$k && \
	  (cd $$run && cp $(SHIPPED_FILES) ../../../scara_policies/residual-drive-seeds/$$k/) || exit 1; done
	$(PY) tools/seed_curves.py scara_policies/residual-drive-seeds/seed-*

# The drive method's base ablation (docs/training.md#on-the-real-drives): its settings on computed torque + integral
# with the datasheet's gains and the nominal model (no identification), seed 0, into
# scara_policies/ablation/residual-drive-tuned.
# The five seeds' learning curves on each drive preset (every model their runs evaluated, kept by keep_evaluated):
# docs/img/drive_curves.png, docs/drive_curves.json. After `make train-drive`, whose runs/ it reads.
drive-curves: $(STAMP)
	$(PY) tools/drive_curves.py runs/residual-drive-seeds/seed-*

train-drive-ablation: $(STAMP)
	rm -rf runs/ablation-residual-drive-tuned
	$(VENV)/bin/scara-train --config $(DRIVE_CONFIG) --base computed_torque_integral_tuned \
	   --out runs/ablation-residual-drive-tuned --seed 0 --no-progress
	rm -rf scara_policies/ablation/residual-drive-tuned && mkdir -p scara_policies/ablation/residual-drive-tuned
	cd runs/ablation-residual-drive-tuned && cp $(SHIPPED_FILES) ../../scara_policies/ablation/residual-drive-tuned/

# The ablation (docs/training.md#ablation): the shipped settings with one thing changed each, seed 0, into
# scara_policies/ablation/NAME: no history; the residual on inverse dynamics; on computed torque + integral.
ABLATION := residual-adaptive-h0:--history=0 residual-id-h4:--base=inverse_dynamics \
            residual-cti-h4:--base=computed_torque_integral
train-ablation: $(STAMP)
	for spec in $(ABLATION); do name=$${spec%%:*}; opt=$${spec#*:}; \
	  rm -rf runs/ablation-$$name && \
	  $(VENV)/bin/scara-train --config $(TRAIN_CONFIG) $$opt --out runs/ablation-$$name --seed 0 --no-progress && \
	  rm -rf scara_policies/ablation/$$name && mkdir -p scara_policies/ablation/$$name && \
	  (cd runs/ablation-$$name && cp $(SHIPPED_FILES) ../../scara_policies/ablation/$$name/) || exit 1; done

# Plain RL from scratch, the number that shows what the model-based prior is worth: the same algorithm, budget and
# settings as `train`, acting on torques directly (Scara-Track-v0 at the residual's 10 ms, --base none).
train-scratch: $(STAMP)
	rm -rf runs/scratch-sac
	$(VENV)/bin/scara-train --config $(TRAIN_CONFIG) --base none --history 0 --out runs/scratch-sac --seed 0 \
	   --no-progress
	rm -rf scara_policies/scratch-sac && mkdir -p scara_policies/scratch-sac
	cd runs/scratch-sac && cp $(SHIPPED_FILES) ../../scara_policies/scratch-sac/

# Plain RL at scale on the native vector env (docs/training.md#the-native-vector-env): PPO on torques directly (--base
# none), 16 arms of one vector env in this process, each episode's drive drawn from the industrial_train range and a
# payload in every episode, uniform in 1-5 kg; evaluated on the industrial preset; PLAIN_STEPS env steps into
# runs/plain-ppo.
PLAIN_STEPS ?= 1000000
train-plain: $(STAMP)
	rm -rf runs/plain-ppo
	$(VENV)/bin/scara-train --algo ppo --base none --n-envs 16 --vector-env --drive-range industrial_train \
	   --drive industrial --payload-range 1,5 --zero-payload-fraction 0 --steps $(PLAIN_STEPS) --eval-every 50000 \
	   --checkpoint-every 50000 --torch-threads 1 --train-torque-delay 0 --eval-torque-delay 0 --out runs/plain-ppo \
	   --seed 0 --no-progress
	rm -rf scara_policies/plain-ppo && mkdir -p scara_policies/plain-ppo
	cd runs/plain-ppo && cp $(SHIPPED_FILES) ../../scara_policies/plain-ppo/
	$(PY) tools/seed_curves.py scara_policies/plain-ppo --out docs/img/plain_learning_curve.png \
	   --title "plain PPO on torques, industrial_train draws: the training's evaluation"

# The first version's policy (residual-id: SAC on inverse dynamics, 120 000 + 40 000 steps fine-tuned), as shipped.
train-residual-id: $(STAMP)
	rm -rf runs/residual-id runs/residual-id-fine
	$(VENV)/bin/scara-train --out runs/residual-id --steps 120000 --seed 0 --no-progress
	$(VENV)/bin/scara-train --out runs/residual-id-fine --init runs/residual-id --position-scale 0.0002 \
	   --steps 40000 --seed 0 --no-progress
	mkdir -p scara_policies/residual-id
	cp runs/residual-id-fine/config.json runs/residual-id-fine/model.zip runs/residual-id-fine/eval.json \
	   runs/residual-id-fine/summary.json scara_policies/residual-id/
	cp runs/residual-id/eval.json scara_policies/residual-id/eval_base.json
	cp runs/residual-id/summary.json scara_policies/residual-id/summary_base.json
	$(PY) -m scara_training.export scara_policies/residual-id --trust-pickle
	$(PY) -m scara_training.verify scara_policies/residual-id

# One resolve: `make test`'s set, the train and test extras; FULL adds what only the slow tests and Ray runs need
# (the ray and zoo extras). tools/install.py installs with uv on pip's settings (≈ 6 s against pip's 40 s here; pip
# where uv fails). No byte-compiling at install: Python compiles what it imports, once, into __pycache__ (ignored by
# git) — which is why make's commands may write bytecode even where PYTHONDONTWRITEBYTECODE is set (as on this
# machine: every process would compile torch again).
unexport PYTHONDONTWRITEBYTECODE
$(INSTALLED): pyproject.toml Makefile tools/install.py
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) tools/install.py "$(TORCH)" -e ".[train,test]"
	touch $(INSTALLED)

# STAMP: installed, and the kernels compiled (numba's cache; scara_gym.compiled) — what every run target needs
$(STAMP): $(INSTALLED)
	$(PY) -m scara_evals.warm
	touch $(STAMP)

$(FULL): $(STAMP)
	$(PY) tools/install.py "$(TORCH)" -e ".[train,dev]"
	touch $(FULL)

lint: $(INSTALLED)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/mypy

# two workers (this machine's cores), a test file per worker (its module fixtures built once), torch on one thread
# each. `test`: every test but those marked slow (a wheel install, RL Zoo, Ray, real signals, real training:
# pyproject.toml's markers). `test-all` (CI: .ci/run): every test; the files that send real signals and time them
# run alone after the two-worker run (they failed beside a loaded second worker).
PYTEST := OMP_NUM_THREADS=1 $(PY) -m pytest -q
SERIAL_TESTS := tests/test_cli_safety.py tests/test_training.py
# lint beside the kernels' compile (one core each), then the tests
test: $(INSTALLED)
	$(MAKE) --no-print-directory -j2 lint $(STAMP)
	$(PYTEST) -n 2 --dist loadfile -m "not slow"

test-all: $(INSTALLED)
	$(MAKE) --no-print-directory -j2 lint $(FULL)
	$(PYTEST) -n 2 --dist loadfile $(foreach t,$(SERIAL_TESTS),--ignore=$(t))
	$(PYTEST) $(SERIAL_TESTS)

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

# The generated tables of docs/ and README, the performance profiles of the random scenarios
# (docs/evals.md#performance-profiles: docs/img/profile_<scenario>.png) from the metrics kept in docs/, and the
# shipped seeds' learning curves (SEED_CURVE).
docs: $(STAMP)
	$(PY) tools/profile_figures.py
	$(SEED_CURVE)
	$(PY) tools/doc_tables.py

# The numbers README and docs show: a fresh evaluation of the report scenario, its metrics kept in docs/.
results: $(STAMP)
	$(VENV)/bin/scara-eval --out results/docs --force --no-figures --quiet
	cp results/docs/metrics.json docs/report_metrics.json
	$(PY) tools/doc_tables.py

# Every controller and policy on every benchmark scenario, BENCH_SEEDS paths or seeds where a scenario draws them
# (20: ~28 min here), the shipped method's five seeds as one method (its statistics over seeds x paths): the tables
# of docs/evals.md#the-benchmark and docs/training.md (its metrics kept in docs/benchmark_metrics.json).
BENCH_SEEDS ?= 20
BENCH_SCENARIOS ?= report,nominal,heavy,random,random_empty,sweep,pick_place,pick_place_random,latency,torque_noise,randomized,force_pulse
BENCH_CONTROLLERS ?= pd_gravity,pid_gravity,inverse_dynamics,computed_torque_integral,robust,robust_eps0.001,os_inverse_dynamics,adaptive,residual-id,scratch-sac
SEED_FOLDERS := scara_policies/residual-adaptive,scara_policies/residual-adaptive-seeds/seed-1,scara_policies/residual-adaptive-seeds/seed-2,scara_policies/residual-adaptive-seeds/seed-3,scara_policies/residual-adaptive-seeds/seed-4
benchmark: benchmark-ideal benchmark-drives benchmark-learned benchmark-plain identification ilc
benchmark-ideal: $(STAMP)
	$(VENV)/bin/scara-eval --scenarios $(BENCH_SCENARIOS) --seeds $(BENCH_SEEDS) --ik none --no-figures --quiet \
	   --controllers $(BENCH_CONTROLLERS) --method residual-adaptive=$(SEED_FOLDERS) --out results/benchmark --force
	cp results/benchmark/metrics.json docs/benchmark_metrics.json
	$(PY) tools/doc_tables.py

# The same controllers and policies on the real drives (docs/model.md#drives, docs/evals.md#on-real-drives): the
# report path, the random paths with payloads and pick-and-place on the industrial and worn presets (~12 min
# here); metrics kept in docs/drive_metrics.json.
DRIVE_SCENARIOS ?= industrial,worn,random_industrial,random_worn,random_industrial_wide,pick_place_industrial
benchmark-drives: $(STAMP)
	$(VENV)/bin/scara-eval --scenarios $(DRIVE_SCENARIOS) --seeds $(BENCH_SEEDS) --ik none --no-figures --quiet \
	   --controllers $(BENCH_CONTROLLERS) --method residual-adaptive=$(SEED_FOLDERS) --out results/benchmark-drives \
	   --force
	cp results/benchmark-drives/metrics.json docs/drive_metrics.json
	$(PY) tools/doc_tables.py

# The classical learners on the real drives (docs/evals.md#learning-from-the-robot): computed torque + integral as
# shipped, tuned from the datasheet, on the identified model; adaptive on the identified model. The report path and
# 20 random paths with unknown payloads per drive; metrics kept in docs/learned_metrics.json.
# With them the method on the real drives (make train-drive: its five seeds as one method, on held-out random paths,
# the wider draws, and the ideal robot's random paths and 3 ms latency against its base).
comma := ,
space := $(subst ,, )
LEARNED_CONTROLLERS := computed_torque_integral,computed_torque_integral_tuned,computed_torque_integral_identified,adaptive_identified
DRIVE_SEED_FOLDERS = $(subst $(space),$(comma),$(wildcard scara_policies/residual-drive-seeds/seed-*))
LEARNED_SCENARIOS := industrial,worn,random_industrial,random_worn,random_industrial_wide,random,latency
benchmark-learned: $(STAMP)
	$(VENV)/bin/scara-eval --scenarios $(LEARNED_SCENARIOS) --seeds 20 --ik none --no-figures \
	   --quiet --controllers $(LEARNED_CONTROLLERS) --commission \
	   $(if $(wildcard scara_policies/residual-drive-seeds/seed-0/policy.json),--method residual-drive=$(DRIVE_SEED_FOLDERS)) \
	   $(if $(wildcard scara_policies/ablation/residual-drive-tuned/policy.json),--method \
	     residual-drive-tuned=scara_policies/ablation/residual-drive-tuned) \
	   --out results/benchmark-learned --force --workers 2
	cp results/benchmark-learned/metrics.json docs/learned_metrics.json
	$(PY) tools/robot_time_figure.py
	$(PY) tools/doc_tables.py

# Plain PPO's reference run (make train-plain) on benchmark-learned's scenarios: docs/plain_metrics.json, its rows in
# the same tables.
benchmark-plain: $(STAMP)
	$(VENV)/bin/scara-eval --scenarios $(LEARNED_SCENARIOS) --seeds 20 --ik none --no-figures --quiet \
	   --method plain-ppo=scara_policies/plain-ppo --out results/benchmark-plain --force --workers 2
	cp results/benchmark-plain/metrics.json docs/plain_metrics.json
	$(PY) tools/robot_time_figure.py
	$(PY) tools/doc_tables.py

# Identification on each drive preset (scara-identify): results/identify-<drive>/, the reports in docs/.
identification: $(STAMP)
	for d in ideal industrial worn; do $(VENV)/bin/scara-identify --drive $$d --out results/identify-$$d --force && \
	  cp results/identify-$$d/report.json docs/identification_$$d.json || exit 1; done
	cp results/identify-industrial/identification.png docs/img/identification_industrial.png
	$(PY) tools/doc_tables.py

# Iterative learning control on the report path, 11 trials of each measurement per drive (scara-ilc, docs/ilc.md):
# docs/ilc_<drive>.json and docs/img/ilc_trials.png.
ilc: $(STAMP)
	for d in industrial worn; do $(VENV)/bin/scara-ilc --drive $$d --measure docs/ilc_$$d.json || exit 1; done
	$(PY) tools/ilc_figures.py
	$(PY) tools/robot_time_figure.py
	$(PY) tools/doc_tables.py

# The figures of docs/evals.md#on-real-drives (one controller on the three presets, ~30 s): docs/img/drive_*.png.
drive-figures: $(STAMP)
	$(PY) tools/drive_figures.py

# The ablation's policies on the held-out paths (the benchmark has the others): docs/training.md#ablation.
ablation: $(STAMP)
	$(VENV)/bin/scara-eval --scenarios random,random_empty --seeds $(BENCH_SEEDS) --ik none --no-figures --quiet \
	   --controllers none $(foreach p,$(wildcard scara_policies/ablation/*),--policy $(p)) --out results/ablation --force
	cp results/ablation/metrics.json docs/ablation_metrics.json
	$(PY) tools/doc_tables.py

clean:
	rm -rf $(VENV) .pytest_cache build
