"""``trifinger-hrl train`` with a tiny budget: saves, survives a kill, resumes, loads."""

import json
import os
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

from trifinger_hrl.planner.learned import InvalidModelError
from trifinger_hrl.planner.model_card import load_card
from trifinger_hrl.planner.observation import OBS_DIM
from trifinger_hrl.planner.policies import load_policy
from trifinger_hrl.platform.factory import make_platform
from trifinger_hrl.platform.safety import SIMULATION_SAFETY
from trifinger_hrl.runtime.episode import run_episode
from trifinger_hrl.training.training_log import EPISODE_COLUMNS, EVALUATION_COLUMNS

BIN = Path(sys.executable).parent
TINY = [
    "--episode-s", "2", "--eval-every", "3", "--eval-seeds", "5", "--learning-starts", "1",
    "--gradient-steps", "1", "--batch-size", "2", "--no-dr",
]  # fmt: skip


def train(out, *args, wait=True):
    command = [str(BIN / "trifinger-hrl"), "train", "--out", str(out), *TINY, *map(str, args)]
    if not wait:
        # as from a terminal: a shell that started pytest in the background (nohup … &)
        # passes SIGINT on as ignored, and Python then installs no Ctrl-C handler
        return subprocess.Popen(
            command,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
        )
    return subprocess.run(command, capture_output=True, text=True, timeout=600)


def checkpoint_steps(out: Path) -> int:
    state = out / "checkpoint" / "state.json"
    return json.loads(state.read_text())["steps"] if state.is_file() else 0


def wait_for_steps(out: Path, steps: int, proc) -> None:
    deadline = time.monotonic() + 300
    while checkpoint_steps(out) < steps:
        assert proc.poll() is None, proc.communicate()[1]
        assert time.monotonic() < deadline, "training made no progress"
        time.sleep(0.2)


def buffer_size(out: Path) -> int:
    import pickle

    with (out / "checkpoint" / "replay_buffer.pkl").open("rb") as handle:
        buffer = pickle.load(handle)
    return buffer.size()


@pytest.mark.slow
def test_train_kill_resume_and_load(tmp_path, trajectory):
    out = tmp_path / "run"
    proc = train(out, "--decisions", "50", wait=False)
    wait_for_steps(out, 2, proc)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    killed_at = checkpoint_steps(out)
    assert killed_at >= 2 and buffer_size(out) == killed_at  # nothing of it lost

    # the run's own options apply on resume; a different --gamma here is ignored
    command = [str(BIN / "trifinger-hrl"), "train", "--out", str(out), "--resume"]
    resumed = subprocess.run(
        [*command, "--decisions", "5", "--gamma", "0.5"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert resumed.returncode == 0, resumed.stderr
    state = json.loads((out / "checkpoint" / "state.json").read_text())
    assert state["steps"] == 5 and state["session"] == 2
    assert buffer_size(out) == 5  # the buffer carried over and grew
    saved = json.loads((out / "options.json").read_text())
    assert saved["gamma"] == 0.9 and saved["episode_s"] == 2.0 and saved["steps"] == 5
    with zipfile.ZipFile(out / "checkpoint" / "model.zip") as archive:
        assert "policy.pth" in archive.namelist()
    assert (out / "best_model.zip").is_file() and (out / "evaluations.csv").is_file()
    assert (out / "logs" / "session_1").is_dir() and (out / "logs" / "session_2").is_dir()
    rows = (out / "episodes.csv").read_text().splitlines()
    assert rows[0] == ",".join(EPISODE_COLUMNS) and len(rows) >= 3  # the batched path's too
    assert rows[1].endswith(",94.0,0.5")  # the nominal cube
    evaluations = (out / "evaluations.csv").read_text().splitlines()
    assert evaluations[0] == ",".join(EVALUATION_COLUMNS)
    card = load_card(out / "best_model.npz")
    assert card.variant == "TP+CP" and card.command.startswith("trifinger-hrl train --out")
    assert card.decisions > 0 and card.training["backend"] == "pybullet"

    policy = load_policy(f"sac:{out / 'best_model.zip'}")
    result = run_episode(
        policy, trajectory, make_platform("pybullet"), 800, safety_config=SIMULATION_SAFETY
    )
    assert result.steps == 800 and policy.name == "sac"


@pytest.mark.slow
def test_ctrl_c_saves_a_checkpoint_and_exits_130(tmp_path):
    out = tmp_path / "run"
    proc = train(out, "--decisions", "50", wait=False)
    wait_for_steps(out, 1, proc)
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    assert "train: interrupted" in stderr
    assert checkpoint_steps(out) >= 1 and "Traceback" not in stderr


@pytest.mark.slow
def test_train_on_mujoco_saves_a_loadable_model(tmp_path, trajectory):
    from trifinger_hrl.platform.randomized import HOLDABLE_RANDOMIZATION, load_ranges

    out = tmp_path / "run"
    ranges_file = tmp_path / "dr.json"  # randomized on a ranges file, as identify writes
    ranges_file.write_text(HOLDABLE_RANDOMIZATION.to_json())
    proc = train(out, "--decisions", "3", "--backend", "mujoco", "--dr", "--dr-ranges", ranges_file)
    assert proc.returncode == 0, proc.stderr
    options = json.loads((out / "options.json").read_text())
    assert options["backend"] == "mujoco"
    # the run keeps its own copy of the ranges, which a resume reads
    assert options["dr_ranges"] == str(out / "dr_ranges.json")
    ranges_file.unlink()
    assert load_ranges(out / "dr_ranges.json") == HOLDABLE_RANDOMIZATION
    policy = load_policy(f"sac:{out / 'best_model.zip'}")
    result = run_episode(
        policy, trajectory, make_platform("mujoco"), 500, safety_config=SIMULATION_SAFETY
    )
    assert result.steps == 500
    # beside it, its actor exported for numpy, choosing the same contacts
    actor = load_policy(f"sac:{out / 'best_model.npz'}").planner
    observation = np.zeros(OBS_DIM, np.float32)
    assert np.max(np.abs(actor(observation) - policy.planner(observation))) < 1e-5


def test_train_rejects_bad_input(tmp_path):
    proc = train(tmp_path / "none", "--resume")
    assert proc.returncode == 2 and "no complete checkpoint" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    proc = train(tmp_path / "x", "--gamma", "1.5")
    assert proc.returncode == 2 and "--gamma" in proc.stderr
    assert not (tmp_path / "x").exists()
    proc = train(tmp_path / "y", "--backend", "gazebo")
    assert proc.returncode == 2 and "--backend must be one of pybullet, mujoco" in proc.stderr


def test_corrupt_model_is_a_clear_error(tmp_path):
    bad = tmp_path / "model.zip"
    bad.write_bytes(b"not a zip")
    with pytest.raises(InvalidModelError, match="cannot load"):
        load_policy(f"sac:{bad}")
    with pytest.raises(InvalidModelError, match="does not exist"):
        load_policy(f"sac:{tmp_path / 'missing.zip'}")
    assert not os.path.exists(tmp_path / "missing.zip")
