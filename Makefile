# trifinger_hrl: every target installs what it needs into .venv first.
PYTHON ?= python3.11
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: venv demo docs test test-fast eval bench calibrate regrasp-table train train-mujoco ablation sweep robustness standin lint clean

venv: $(STAMP)

# Re-created only when setup.cfg or pyproject.toml changes.
$(STAMP): setup.cfg pyproject.toml
	@command -v $(PYTHON) >/dev/null || { echo "error: $(PYTHON) not found; set PYTHON=/path/to/python3.11" >&2; exit 2; }
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[all,test]'
	@touch $(STAMP)

demo: venv
	$(BIN)/trifinger-hrl demo --out demo

# pytest-xdist: one worker per core (TEST_WORKERS=1 for one process); the tests that
# start Ray share one worker (``xdist_group("ray")``), one at a time.
TEST_WORKERS ?= auto
PYTEST := $(BIN)/python -m pytest -q -n $(TEST_WORKERS) --dist loadgroup

test: venv
	$(PYTEST)

# The edit loop: the tests not marked slow (no full episodes, no fresh installs).
test-fast: venv
	$(PYTEST) -m "not slow"

eval: venv
	$(BIN)/trifinger-hrl evaluate --n 10 --seed 0 --out eval

bench: venv
	$(BIN)/trifinger-hrl bench tick
	$(BIN)/trifinger-hrl bench api
	$(BIN)/trifinger-hrl bench backends

# MuJoCo against PyBullet on the same commands (table and plot in calibration/).
calibrate: venv
	$(BIN)/trifinger-hrl calibrate --out calibration

# The re-grasp table shipped in the package (docs/robustness.md; about 13 min on 2 cores).
regrasp-table: venv
	$(BIN)/trifinger-hrl regrasp-table build --workers 2 --out src/trifinger_hrl/models/regrasp_table.npz

# The two shipped planners (run side by side, one core each; see README "Results").
train: venv
	$(BIN)/trifinger-hrl train --out runs/tp_cp_dr --dr --seed 1 & \
	$(BIN)/trifinger-hrl train --out runs/tp_cp --no-dr --seed 1; \
	wait

# TP+CP+DR on the MuJoCo backend, 1 000 episodes in batched rounds of 100 (docs/batch.md;
# the shipped sac-mujoco came from 32 one-at-a-time episodes, docs/mujoco.md).
train-mujoco: venv
	$(BIN)/trifinger-hrl train --out runs/tp_cp_dr_mujoco --backend mujoco --dr --seed 1 \
		--episodes-per-round 100 --episodes 1000 --gradient-steps 2 \
		--eval-seeds 1000,1001,1002,1003,1004,1005,1006,1007

ablation: venv
	$(BIN)/trifinger-hrl ablation --n 10 --seed 0 --out ablation

# The variants × 3 training seeds on MuJoCo, with bootstrap intervals (docs/parallel.md):
# about 8 core-hours; each finished trial is committed as a record under results/, and
# re-running resumes from them. A Ray cluster (RAY_ADDRESS) cuts it.
sweep: venv
	$(BIN)/trifinger-hrl sweep --out results/sweep/paper-ablation --commit

# Score over cube mass × cube friction × tracking noise on MuJoCo (36 cells × 3 episodes);
# re-running resumes from the episodes already in robustness/cells/.
robustness: venv
	$(BIN)/trifinger-hrl robustness --n 3 --out robustness

# ./run against the stand-in robot (tests/standin): clean, each real-robot flaw alone, all four.
standin: venv
	$(BIN)/python tests/standin/run_flaws.py --out standin_flaws

# docs/commands.md's reference, from the parser (a test fails when it is stale).
docs: venv
	$(BIN)/python -m trifinger_hrl.cli_reference docs/commands.md

lint: venv
	$(BIN)/ruff check src tests evaluate_policy.py setup.py
	$(BIN)/ruff format --check src tests evaluate_policy.py setup.py

clean:
	rm -rf $(VENV) demo eval bench calibration ablation robustness standin_flaws .pytest_cache .ruff_cache
