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
.PHONY: help setup run test lint test-slow mutants bench baselines train train-bg ship-policy ship-stress-policy alpha-sweep alpha-sweep-shipped main-table robustness generalisation stress-training stress-eval gating learning-curve mpc-tuning test-slurm tables figures video clean

help: ## list the targets
	@grep -E '^[a-zA-Z_-]+:.*## ' $(MAKEFILE_LIST) | awk 'BEGIN {FS = ":.*## "} {printf "  %-12s %s\n", $$1, $$2}'

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[dev]'
	touch $(STAMP)

setup: $(STAMP) ## create .venv and install micropush with its pinned dependencies
	@echo "micropush installed in $(VENV)"

run: $(STAMP) ## run the main job on its defaults (python -m micropush.run)
	$(BIN)/python -m micropush.run

test: $(STAMP) ## run the default test suite (no slow tests); fails if no test ran
	@$(PYTEST) -m "not slow" -q; rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "error: pytest collected no tests"; exit 1; fi; exit $$rc

lint: $(STAMP) ## ruff: syntax errors, pyflakes and import order (pyproject's [tool.ruff])
	$(BIN)/ruff check .

test-slow: $(STAMP) ## run only the slow tests
	@$(PYTEST) -m slow -q; rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "error: pytest collected no slow tests"; exit 1; fi; exit $$rc

mutants: $(STAMP) ## mutation check: apply each one-line bug of tests/mutants.py, run the tests aimed at it, restore; prints the kill rate
	$(BIN)/python tests/mutants.py

test-slurm: $(STAMP) ## a real single-node SLURM (installs slurm-wlm + munge with apt, as root), a two-job multirun through submitit; not in make test
	bash tests/slurm/run.sh

bench: $(STAMP) ## benchmarks: simulator steps/s, MPC step vs plain cvxpy, SAC training vs SB3 (about 4 min)
	$(BIN)/python bench/sim_step.py
	$(BIN)/python bench/mpc_step.py
	$(BIN)/python bench/train_throughput.py

baselines: $(STAMP) ## the baseline tables: PID and MPC x 3 curves x 20 seeds, still and paper's flow, plus the flow-aware MPC
	$(BIN)/python -m micropush.run -m controller=pid,mpc curve=circle,clover,square flow=none eval.progress=false hydra.sweep.dir=runs/baselines_none
	$(BIN)/python -m micropush.run -m controller=pid,mpc curve=circle,clover,square flow=poiseuille eval.progress=false hydra.sweep.dir=runs/baselines_poiseuille
	$(BIN)/python -m micropush.run -m controller=mpc_measured curve=circle,clover,square flow=poiseuille eval.progress=false hydra.sweep.dir=runs/baselines_measured
	$(BIN)/python -m analysis.baseline_table runs/baselines_none runs/baselines_poiseuille runs/baselines_measured

train: $(STAMP) ## train ResRL-MPC (alpha = 0.15, clover) with the paper's protocol; rerun to resume
	$(BIN)/python -m micropush.run mode=train controller=resrl curve=clover controller.alpha=0.15 \
		$$(test -d runs/train/clover_alpha0.15_seed0/checkpoint && echo train.resume=true)

ALPHA ?= 0.15
ARGS  ?=
train-bg: $(STAMP) ## start or resume a training in the background: make train-bg ALPHA=0.3 [ARGS=overrides] (log in runs/train/)
	@mkdir -p runs/train
	OMP_NUM_THREADS=1 nohup $(BIN)/python -m micropush.run mode=train controller=resrl curve=clover \
		controller.alpha=$(ALPHA) train.resume=true train.progress=false $(ARGS) >> runs/train/clover_alpha$(ALPHA).log 2>&1 &
	@echo "training alpha=$(ALPHA) in the background; log: runs/train/clover_alpha$(ALPHA).log"

ship-policy: $(STAMP) ## copy the finished alpha = 0.15 clover policy (make train) into the package, where controller=resrl finds it
	$(BIN)/python -m micropush.learn.ship runs/train/clover_alpha0.15_seed0 resrl_clover_a015

ship-stress-policy: $(STAMP) ## copy each finished stress training into the package under the name its contender runs (conf/contender/stress_*.yaml); CONTENDERS=stress_a030_s2 ships only those
	$(BIN)/python -m micropush.learn.ship --contender $(subst $(comma), ,$(CONTENDERS))

RESULTS := analysis/results
alpha-sweep: $(STAMP) ## the paper's alpha sweep: train alpha in {0.05, 0.15, 0.30} on clover, then 20 seeds each (hours); refreshes analysis/results
	$(BIN)/python -m micropush.run experiment=alpha_sweep
	$(BIN)/python -m analysis.publish alpha_sweep runs/alpha_sweep --trace-seeds ''
	$(BIN)/python -m analysis.publish training runs/alpha_sweep runs/train

alpha-sweep-shipped: $(STAMP) ## the alpha sweep's alpha = 0.15 row from the shipped policy alone (20 seeds, no training); refreshes analysis/results
	$(BIN)/python -m micropush.run -m controller=resrl curve=clover eval.progress=false hydra.sweep.dir=runs/alpha_sweep_shipped
	$(BIN)/python -m analysis.publish alpha_sweep runs/alpha_sweep_shipped --trace-seeds ''

main-table: $(STAMP) ## the main comparison: PID, MPC, flow-aware MPC, ResRL-MPC x 3 curves x 20 seeds; refreshes analysis/results
	$(BIN)/python -m micropush.run experiment=main_table eval.progress=false
	$(BIN)/python -m analysis.publish main_table runs/main_table

robustness: $(STAMP) ## the robustness study: 4 controllers x clover, square x 21 stress levels x 20 seeds (about 35 min); refreshes analysis/results
	$(BIN)/python -m micropush.run experiment=robustness
	$(BIN)/python -m analysis.publish robustness runs/robustness --trace-seeds '' --format parquet

VARIANTS ?=
stress-training: $(STAMP) ## the stress-trained ResRL-MPC runs of conf/variant (6 trainings, paper protocol, hours; rerun to resume), then their test-seed evaluations; VARIANTS=a030_s2,a015_s0 runs some
	$(BIN)/python -m micropush.run experiment=stress_training train.progress=false $(if $(VARIANTS),+variant=$(VARIANTS))
	@# the finished ones go into the package, where their contenders (make stress-eval) run them;
	@# one still unfinished is named in one line and keeps its shipped copy if it has one
	-$(BIN)/python -m micropush.learn.ship --contender

CONTENDERS ?=
# the published stress rows were computed with OpenBLAS's Haswell kernels: pinned here (x86 only,
# unless OPENBLAS_CORETYPE is set), rows rerun on a newer CPU are bit-identical to them, and the
# rows --keep keeps are of the same arithmetic as the rerun ones
BLAS_PIN := $(if $(filter x86_64,$(shell uname -m)),OPENBLAS_CORETYPE=$${OPENBLAS_CORETYPE:-Haswell})
stress-eval: $(STAMP) ## every contender of conf/contender (baselines, shipped and stress-trained policies) on the flow axis x clover, square, circle x 20 seeds (about 15 min); CONTENDERS=stress_a030_s2 reruns only those; refreshes analysis/results, keeping the rows of contenders it could not rerun
	@# jobs of contenders whose policy is not shipped here (make ship-stress-policy) fail (named by
	@# the sweep, one line each in their error.txt); the others' rows are published regardless, and
	@# a contender with no row under runs/stress_eval keeps its published rows (--keep contender)
	-$(BLAS_PIN) $(BIN)/python -m micropush.run experiment=stress_eval $(if $(CONTENDERS),+contender=$(CONTENDERS))
	$(BIN)/python -m analysis.publish stress_eval runs/stress_eval --trace-seeds '' --format parquet --keep contender
	@if ls runs/train/stress_*/eval.csv >/dev/null 2>&1; then $(BIN)/python -m analysis.publish stress_training runs/train; \
	else echo "no stress training logs under runs/train yet (make stress-training): analysis/results/stress_training left as it is"; fi

gating: $(STAMP) ## where the residual acts: the MPC, the gated stress-trained residual (2 seeds) and its no-gate ablation x 4 flows x 3 curves x 20 seeds, traced (about 6 min); refreshes analysis/results
	$(BLAS_PIN) $(BIN)/python -m micropush.run experiment=gating
	$(BIN)/python -m analysis.publish gating runs/gating --trace-seeds '' --format parquet --phases

generalisation: $(STAMP) ## the held-out curves: 4 controllers x 6 unseen curves x 20 seeds (about 8 min); refreshes analysis/results
	$(BIN)/python -m micropush.run experiment=generalisation
	$(BIN)/python -m analysis.publish generalisation runs/generalisation --trace-seeds ''

TRAININGS ?= stress_a030_fast_s0,stress_a030_fast_s1,stress_a030_fast_s2
SNAPSHOT_STEPS ?= 50000,100000,200000,300000,500000
SNAPSHOTS = $(shell for t in $(subst $(comma), ,$(TRAININGS)); do for s in $(subst $(comma), ,$(SNAPSHOT_STEPS)); do \
	printf 'runs/train/%s/snapshots/step_%07d.pt\n' $$t $$s; done; done | paste -sd, -)
learning-curve: $(STAMP) ## the validation snapshots of TRAININGS (runs/train/<name>/snapshots) at SNAPSHOT_STEPS on the stress test cells (flow 1.5, 2 x 3 curves x 20 seeds); refreshes analysis/results
	$(BLAS_PIN) $(BIN)/python -m micropush.run experiment=learning_curve controller.policy=$(SNAPSHOTS)
	$(BIN)/python -m analysis.publish learning_curve runs/learning_curve --trace-seeds '' --format parquet

mpc-tuning: $(STAMP) ## the MPC's own parameters tuned under the stress training's randomisation (Optuna, 100 trials of 50 validation episodes; about 25 min); best in runs/mpc_tuning/optimization_results.yaml
	$(BLAS_PIN) $(BIN)/python -m micropush.run experiment=mpc_tuning
	$(BIN)/python -m analysis.publish mpc_tuning runs/mpc_tuning --trace-seeds '' --format parquet

# the stress study's table and figures, once its results exist (a clean clone has them committed)
STRESS_ANALYSIS = @if [ -d $(RESULTS)/stress_eval ]; then $(BIN)/python -m analysis.stress $(RESULTS)/stress_eval --training $(RESULTS)/stress_training --tables tables --figures figures; \
	else echo "no $(RESULTS)/stress_eval yet (make stress-eval): the stress table and figures are not drawn"; fi
LEARNING_ANALYSIS = @if [ -d $(RESULTS)/learning_curve ]; then $(BIN)/python -m analysis.learning_curve $(RESULTS)/learning_curve --base $(RESULTS)/stress_eval --tables tables --figures figures >/dev/null; \
	else echo "no $(RESULTS)/learning_curve yet (make learning-curve): the learning-curve table and figure are not drawn"; fi
GATING_ANALYSIS = @if [ -d $(RESULTS)/gating ]; then $(BIN)/python -m analysis.gating $(RESULTS)/gating --tables tables >/dev/null; \
	else echo "no $(RESULTS)/gating yet (make gating): the gating table is not drawn"; fi

tables: $(STAMP) ## comparison, alpha-sweep and robustness tables (Markdown + LaTeX) with bootstrap CIs, from analysis/results into tables/
	$(BIN)/python -m analysis.tables $(RESULTS)/main_table --sweep $(RESULTS)/alpha_sweep --out tables
	$(BIN)/python -m analysis.robustness $(RESULTS)/robustness --tables tables --figures figures
	$(BIN)/python -m analysis.generalisation $(RESULTS)/generalisation --tables tables --figures figures
	$(STRESS_ANALYSIS)
	$(GATING_ANALYSIS)
	$(LEARNING_ANALYSIS)

figures: $(STAMP) ## every figure (PNG + PDF) from analysis/results, into figures/
	$(BIN)/python -m analysis.figures --runs $(RESULTS)/main_table --train $(RESULTS)/training --out figures
	$(BIN)/python -m analysis.robustness $(RESULTS)/robustness --tables tables --figures figures
	$(BIN)/python -m analysis.generalisation $(RESULTS)/generalisation --tables tables --figures figures
	$(STRESS_ANALYSIS)
	$(LEARNING_ANALYSIS)
	$(BIN)/python -m analysis.curves_figure --out figures

RUN  ?= $(shell ls -t runs/*/trace.parquet 2>/dev/null | head -1 | xargs -r dirname)
SEED ?= 0
video: $(STAMP) ## GIF of one episode: make video RUN=<run dir> SEED=0 (default: the latest single run)
	$(BIN)/python -m analysis.video $(RUN) --seed $(SEED) --out $(RUN)/episode_$(SEED).gif

clean: ## remove caches (keeps runs/ and .venv)
	rm -rf .pytest_cache build *.egg-info
	find . -name __pycache__ -type d -prune -exec rm -rf {} +
