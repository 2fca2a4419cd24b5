# micropush: `make help` lists the targets.
PY      ?= python3
VENV    ?= .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed
PYTEST  := $(BIN)/python -m pytest
comma   := ,
# one thread per process: the reference machine has 2 cores and jobs run side by side
export OMP_NUM_THREADS ?= 1
export MKL_NUM_THREADS ?= 1

.DEFAULT_GOAL := help
.PHONY: help setup run test lint test-slow mutants bench baselines train train-bg ship-policy ship-stress-policy $(STUDIES) test-slurm tables figures video clean

help: ## list the targets (what each costs, as measured: docs/costs.md)
	@grep -E '^[a-zA-Z_-]+:.*## ' $(MAKEFILE_LIST) | awk 'BEGIN {FS = ":.*## "} {printf "  %-22s %s\n", $$1, $$2}'
	@echo "what each target costs, as measured: docs/costs.md"

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[dev,tracking]'
	touch $(STAMP)

setup: $(STAMP) ## create .venv and install micropush with its pinned dependencies
	@echo "micropush installed in $(VENV)"

run: $(STAMP) ## run the main job on its defaults (python -m micropush.run)
	$(BIN)/python -m micropush.run

# the suite on every core: each free worker takes the next test (the longest first: tests/conftest.py)
XDIST   := -n auto --dist load
test: $(STAMP) ## run the default test suite (no slow tests) on every core; fails if no test ran
	@$(PYTEST) -m "not slow" -q $(XDIST); rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "error: pytest collected no tests"; exit 1; fi; exit $$rc

lint: $(STAMP) ## ruff: syntax errors, pyflakes and import order (pyproject's [tool.ruff])
	$(BIN)/ruff check .

test-slow: $(STAMP) ## run only the slow tests (on every core)
	@$(PYTEST) -m slow -q $(XDIST); rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "error: pytest collected no slow tests"; exit 1; fi; exit $$rc

mutants: $(STAMP) ## mutation check: apply each one-line bug of tests/mutants.py, run the tests aimed at it, restore; prints the kill rate
	$(BIN)/python tests/mutants.py

test-slurm: $(STAMP) ## a real single-node SLURM (installs slurm-wlm + munge with apt, as root), a two-job multirun through submitit; not in make test
	bash tests/slurm/run.sh

bench: $(STAMP) ## benchmarks: simulator steps/s and the delay predictor, the drift observer, MPC step vs plain cvxpy, the camera per frame vs state sensing, the calibration replay vs the simulator, SAC training vs SB3, train=sac vs fast vs lean, the served controller's round trip vs a no-op server
	$(BIN)/python bench/sim_step.py
	$(BIN)/python bench/drift_observer.py
	$(BIN)/python bench/mpc_step.py
	$(BIN)/python bench/camera_frame.py
	$(BIN)/python bench/calibration_replay.py
	$(BIN)/python bench/train_throughput.py
	$(BIN)/python bench/serve_timing.py

baselines: $(STAMP) ## the baseline tables: PID and MPC x 3 curves x 20 seeds, still and paper's flow, plus the flow-aware MPC
	$(BIN)/python -m micropush.run -m controller=pid,mpc curve=circle,clover,square flow=none eval.progress=false hydra.sweep.dir=runs/baselines_none
	$(BIN)/python -m micropush.run -m controller=pid,mpc curve=circle,clover,square flow=poiseuille eval.progress=false hydra.sweep.dir=runs/baselines_poiseuille
	$(BIN)/python -m micropush.run -m controller=mpc_measured curve=circle,clover,square flow=poiseuille eval.progress=false hydra.sweep.dir=runs/baselines_measured
	$(BIN)/python -m analysis.baseline_table runs/baselines_none runs/baselines_poiseuille runs/baselines_measured

train: $(STAMP) ## train ResRL-MPC (alpha = 0.15, clover) with the paper's protocol; rerun to resume
	$(BIN)/python -m micropush.run mode=train controller=resrl curve=clover controller.alpha=0.15 train.resume=true

ALPHA ?= 0.15
ARGS  ?=
train-bg: $(STAMP) ## start or resume a training in the background: make train-bg ALPHA=0.3 [ARGS=overrides] (log in runs/train/)
	@mkdir -p runs/train
	OMP_NUM_THREADS=1 nohup $(BIN)/python -m micropush.run mode=train controller=resrl curve=clover \
		controller.alpha=$(ALPHA) train.resume=true train.progress=false $(ARGS) >> runs/train/train-bg_alpha$(ALPHA).log 2>&1 &
	@echo "training alpha=$(ALPHA) in the background; log: runs/train/train-bg_alpha$(ALPHA).log"

ship-policy: $(STAMP) ## copy the finished alpha = 0.15 clover policy (make train: runs/train/resrl_clover_a015_s0) into the package, where controller=resrl finds it
	$(BIN)/python -m micropush.ship_policy runs/train/resrl_clover_a015_s0

ship-stress-policy: $(STAMP) ## copy each finished stress training into the package under the name its contender runs (conf/contender/stress_*.yaml); CONTENDERS=stress_a030_s2 ships only those
	$(BIN)/python -m micropush.ship_policy --contender $(subst $(comma), ,$(CONTENDERS))

RESULTS := analysis/results
# The studies (each declared in its analysis/ module, listed in analysis/studies.py): `make <study>` runs its experiment and
# publishes its rows (python -m analysis <study> run); these are its overrides from make variables
STUDIES := main-table alpha-sweep alpha-sweep-shipped robustness generalisation stress-training stress-eval gating learning-curve \
	mpc-tuning pid-tuning pid-observed-tuning mpc-reference perception perception-optics calibration-fit calibration-recovery calibration-mpc-tuning calibration-pid-tuning \
	calibration-training calibration actuation-sweep
TRAIN ?= sac
SEEDS ?= 0
CONTENDERS ?=
TRAININGS ?= stress_a030_fast_s0,stress_a030_fast_s1,stress_a030_fast_s2
SNAPSHOT_STEPS ?= 50000,100000,200000,300000,500000
SNAPSHOTS = $(shell for t in $(subst $(comma), ,$(TRAININGS)); do for s in $(subst $(comma), ,$(SNAPSHOT_STEPS)); do \
	printf 'runs/train/%s/snapshots/step_%07d.pt\n' $$t $$s; done; done | paste -sd, -)
ARGS_alpha-sweep = train=$(TRAIN) train.seed=$(SEEDS)
ARGS_stress-eval = $(if $(CONTENDERS),+contender=$(CONTENDERS))
VARIANTS ?=
ARGS_stress-training = train.progress=false $(if $(VARIANTS),+variant=$(VARIANTS))
NOMINAL ?=
ARGS_learning-curve = controller.policy=$(SNAPSHOTS) $(if $(NOMINAL),controller/nominal=$(NOMINAL))
$(STUDIES): %: $(STAMP)
	$(BIN)/python -m analysis $(subst -,_,$@) run $(ARGS_$@)

main-table: ## the main comparison: PID, MPC, flow-aware MPC, ResRL-MPC x 3 curves x 20 seeds; refreshes analysis/results
alpha-sweep-shipped: ## the alpha sweep's alpha = 0.15 paper-protocol row from the shipped policy alone (20 seeds, no training); refreshes analysis/results
stress-training: ## the stress-trained ResRL-MPC runs of conf/variant (paper protocol, train=fast and lean; rerun to resume), their test-seed evaluations, then each finished one shipped; VARIANTS=a030_s2,a015_s0 runs some
calibration-fit: ## record the excitation protocol (5 x 1 min) and 4 held-out episodes on the hidden rig, calibrate: conf/simulator/rig_calibrated.yaml, analysis/results/calibration/fit.json
calibration-recovery: ## does the calibration recover plants it was not told? 20 drawn plants, 5 min of excitation each, calibrated: analysis/results/calibration/recovery.csv (tables/calibration_recovery.md)
pid-observed-tuning: ## the PID with the drift observer's estimate fed forward, tuned as pid-tuning (100 Optuna trials): tables/pid_observed_tuning.md, conf/controller/pid_observed.yaml ships rank 1
calibration-mpc-tuning: ## the MPC's parameters tuned on the calibrated plant (Optuna, 40 trials of 50 validation episodes); best in runs/calibration_mpc_tuning/optimization_results.yaml
calibration-pid-tuning: ## the PID's parameters tuned on the calibrated plant as calibration-mpc-tuning tunes the MPC's; best in runs/calibration_pid_tuning/optimization_results.yaml
actuation-sweep: ## the lab's real frequency sweep (tests/data/magscope) calibrated robot-only, and each half of its steps predicting the other: conf/simulator/lab_sweep.yaml, analysis/results/actuation_sweep
calibration-training: ## three train=lean residuals on the calibrated plant (rerun to resume), shipped as micropush/policies/rig_residual_s0-s2
alpha-sweep: ## the paper's alpha sweep: train alpha in {0.05, 0.15, 0.30} on clover, then 20 seeds each; TRAIN=fast SEEDS=0,1,2 for the cheaper protocol and more seeds; keeps the rows of trainings it did not rerun
robustness: ## the robustness study: 4 controllers x clover, square x 21 stress levels x 20 seeds; refreshes analysis/results
generalisation: ## the held-out curves: 4 controllers x 6 unseen curves x 20 seeds; refreshes analysis/results
stress-eval: ## every contender of conf/contender on the flow axis x clover, square, circle x 20 seeds; CONTENDERS=stress_a030_s2 reruns only those; keeps the rows of contenders it could not rerun
gating: ## where the residual acts: the MPC, the gated stress-trained residual (2 seeds) and its no-gate ablation x 4 flows x 3 curves x 20 seeds, traced
mpc-tuning: ## the MPC's own parameters tuned under the stress training's randomisation (Optuna, 100 trials of 50 validation episodes); best in runs/mpc_tuning/optimization_results.yaml, shipped as conf/controller/mpc_stress.yaml
pid-tuning: ## the PID's own parameters tuned as mpc-tuning tunes the MPC's (Optuna, 100 trials of 50 validation episodes); best in runs/pid_tuning/optimization_results.yaml, shipped as conf/controller/pid_stress.yaml
mpc-reference: ## the MPC's paper-flow and stress-tuned parameters on mpc-tuning's 50 validation episodes (2 jobs): the reference rows of tables/mpc_tuning.md
perception: ## what a camera costs: PID, MPC, stress-tuned MPC, shipped and stress-trained residuals x state / camera at 60, 24 fps, 0-3 frames late x 2 flows x 20 seeds (about an hour)
perception-optics: ## the tracker's error and misses: the PID with a camera under 9 optics (blur, noise, contrast, motion blur) x 5 seeds
calibration: ## the sim-to-real recipe: conf/recipe (controllers built for the nominal or the calibrated plant) on the hidden rig x clover, square x 20 seeds; needs calibration-fit, -mpc-tuning, -pid-tuning, -training
learning-curve: ## the validation snapshots of TRAININGS (runs/train/<name>/snapshots) at SNAPSHOT_STEPS on the stress test cells (flow 1.5, 2 x 3 curves x 20 seeds); NOMINAL=mpc_stress for residuals on the tuned MPC

tables: $(STAMP) ## every study's tables (Markdown + LaTeX) from analysis/results into tables/ (python -m analysis all tables)
	$(BIN)/python -m analysis all tables

figures: $(STAMP) ## every study's figures (PNG + PDF) from analysis/results into figures/ (python -m analysis all figures)
	$(BIN)/python -m analysis all figures

RUN  ?= $(shell ls -t runs/*/trace.parquet 2>/dev/null | head -1 | xargs -r dirname)
SEED ?= 0
EVERY ?= 4
video: $(STAMP) ## GIF of one episode (the viewer's, frame by frame): make video RUN=<run dir> SEED=0 [EVERY=4]
	MPLBACKEND=Agg $(BIN)/python -m micropush.view $(RUN) --seed $(SEED) --every $(EVERY) --save $(RUN)/episode_$(SEED).gif

clean: ## remove caches (keeps runs/ and .venv)
	rm -rf .pytest_cache build *.egg-info
	find . -name __pycache__ -type d -prune -exec rm -rf {} +
