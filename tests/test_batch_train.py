"""Batched SAC training on MuJoCo: the stochastic actor, the transitions a round closes,
and ``train --backend mujoco`` end to end (kill, resume, load)."""

import json
import pickle
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from cli_helpers import alive, descendants, ray_workers
from trifinger_hrl.control.finger_chain import ClosedFormKinematics
from trifinger_hrl.planner.model_card import load_card
from trifinger_hrl.planner.numpy_actor import NumpyActor
from trifinger_hrl.planner.observation import OBS_DIM, OBS_HIGH, OBS_LOW
from trifinger_hrl.planner.policies import load_policy
from trifinger_hrl.skills.grasp_and_carry import SkillConfig
from trifinger_hrl.task import paper_reward
from trifinger_hrl.training.actor_export import export_actor
from trifinger_hrl.training.batch_collect import (
    EpisodeDraw,
    GaussianActor,
    RoundPlan,
    RoundRunner,
    RoundWorker,
)
from trifinger_hrl.training.env import HighLevelEnv, PlannerEnvConfig
from trifinger_hrl.training.training_log import EPISODE_COLUMNS

#: the training runs below use two Ray actors: one at a time, on one pytest-xdist worker
pytestmark = pytest.mark.xdist_group("ray")

BIN = Path(sys.executable).parent
TINY = [
    "--backend", "mujoco", "--episode-s", "2", "--eval-seeds", "5", "--learning-starts", "1",
    "--gradient-steps", "1", "--batch-size", "2", "--no-dr", "--workers", "2",
]  # fmt: skip


def _zero_actor() -> NumpyActor:
    """An actor whose every action is 0 (the fixed TP contacts)."""
    hidden = ((np.zeros((4, OBS_DIM), np.float32), np.zeros(4, np.float32)),)
    return NumpyActor(
        hidden_layers=hidden,
        activation="relu",
        mu_weight=np.zeros((6, 4), np.float32),
        mu_bias=np.zeros(6, np.float32),
        action_low=-np.ones(6, np.float32),
        action_high=np.ones(6, np.float32),
        observation_low=OBS_LOW,
        observation_high=OBS_HIGH,
    )


def test_the_gaussian_actor_is_sb3s_distribution():
    pytest.importorskip("stable_baselines3")
    import torch
    from stable_baselines3 import SAC

    model = SAC("MlpPolicy", HighLevelEnv(), policy_kwargs={"net_arch": [16, 16]}, seed=3)
    with torch.no_grad():  # a log std that varies with the observation
        model.policy.actor.log_std.weight.normal_(0.0, 0.5)
    from trifinger_hrl.training.batch_train import export_gaussian_actor

    actor = export_gaussian_actor(model)
    rng = np.random.default_rng(0)
    observations = rng.uniform(OBS_LOW, OBS_HIGH, (5, OBS_DIM)).astype(np.float32)
    with torch.no_grad():
        mean, log_std, _ = model.policy.actor.get_action_dist_params(torch.as_tensor(observations))
    mean_sb3, log_std_sb3 = mean.numpy(), log_std.numpy()
    h = actor.mean.features(observations)
    assert np.allclose(h @ actor.mean.mu_weight.T + actor.mean.mu_bias, mean_sb3, atol=1e-5)
    log_std = np.clip(h @ actor.log_std_weight.T + actor.log_std_bias, -20, 2)
    assert np.allclose(log_std, log_std_sb3, atol=1e-5)
    # the samples: tanh of that Gaussian, from the generator given
    a = actor.sample(observations, np.random.default_rng(1))
    eps = np.random.default_rng(1).standard_normal(a.shape)
    assert np.allclose(a, np.tanh(mean_sb3 + np.exp(log_std) * eps), atol=1e-5)
    assert np.all(np.abs(a) < 1.0)
    # with the spread at its floor it is the deterministic actor
    floor = GaussianActor(actor.mean, np.zeros_like(actor.log_std_weight), np.full(6, -30.0))
    assert np.allclose(floor.sample(observations, rng), actor.mean(observations), atol=1e-6)
    assert np.allclose(actor.mean(observations), export_actor(model)(observations))


def test_a_tp_start_proposes_tps_contacts_and_still_learns():
    pytest.importorskip("stable_baselines3")
    from stable_baselines3 import SAC

    from trifinger_hrl.training.batch_train import export_gaussian_actor
    from trifinger_hrl.training.train import start_at_tp

    env = HighLevelEnv()
    model = SAC("MlpPolicy", env, policy_kwargs={"net_arch": [16, 16]}, seed=3, batch_size=4)
    observations = np.random.default_rng(0).uniform(OBS_LOW, OBS_HIGH, (64, OBS_DIM))
    observations = observations.astype(np.float32)
    assert np.abs(export_actor(model)(observations)).max() > 0.05  # SB3's random start
    start_at_tp(model, 0.3)
    assert np.array_equal(export_actor(model)(observations), np.zeros((64, 6), np.float32))
    gaussian = export_gaussian_actor(model)
    samples = gaussian.sample(np.repeat(observations, 100, axis=0), np.random.default_rng(1))
    assert np.std(np.arctanh(samples)) == pytest.approx(0.3, rel=0.02)
    # the zeroed heads get gradients: one update moves the deterministic actor off 0
    for o in observations[:8]:
        a = np.random.default_rng(2).uniform(-1, 1, (1, 6)).astype(np.float32)
        model.replay_buffer.add(o[None], o[None], a, np.array([1.0]), np.array([0.0]), [{}])
    from stable_baselines3.common.logger import Logger

    model.set_logger(Logger(folder=None, output_formats=[]))  # configure(None) makes /tmp/SB3-*
    model.train(gradient_steps=1, batch_size=4)
    assert np.abs(export_actor(model)(observations)).max() > 0.0


def _round(n_steps: int, train, evaluate=(), actor=None) -> tuple[RoundRunner, list]:
    config = PlannerEnvConfig(n_steps=n_steps, backend="mujoco")
    plan = RoundPlan(train, evaluate, actor, _zero_actor(), noise_seed=(0,))
    runner = RoundRunner(config, plan, ClosedFormKinematics())
    segments = runner.segments(10_000)
    segment = next(segments)
    exchanged = [(runner.process.loop.k, segment)]  # the tick of each hand-over
    while not segment.final:
        segment = segments.send(actor)
        exchanged.append((runner.process.loop.k, segment))
    return runner, exchanged


@pytest.mark.slow
def test_a_rounds_transitions_tile_each_episode():
    draws = (EpisodeDraw((0, 2)), EpisodeDraw((0, 3)))
    runner, segments = _round(31_000, draws, evaluate=(EpisodeDraw((5,)),))
    assert [k for k, _ in segments] == [10_000, 20_000, 30_000, 31_000]
    final = segments[-1][1]
    assert final.final and not any(s.final for _, s in segments[:-1])
    results = runner.process.loop.results()
    for i in range(2):
        rows = [
            (s.transitions, j)
            for _, s in segments
            for j in range(len(s.transitions))
            if s.transitions.episodes[j] == i
        ]
        # one transition per decision: the start, the goal change at 30 s, each drop
        assert len(rows) == 2 + results[i].drops
        dones = [t.dones[j] for t, j in rows]
        assert dones == [False] * (len(rows) - 1) + [True]
        for (t0, j0), (t1, j1) in zip(rows, rows[1:], strict=False):
            assert np.array_equal(t0.next_observations[j0], t1.observations[j1])
        trace = results[i].trace
        whole = paper_reward(trace.goal_world_m, trace.cube_pos_world_m)
        assert np.isclose(sum(t.tracking[j] for t, j in rows), whole, rtol=1e-12)
        returns = sum(t.rewards[j] for t, j in rows)
        assert np.isclose(returns, whole - results[i].drops, rtol=1e-12)
        summary = final.train_episodes[i]
        assert summary.score == results[i].score and np.isclose(summary.episode_return, returns)
    assert len(final.eval_episodes) == 1 and final.eval_episodes[0].score == results[2].score
    assert all(e < 2 for _, s in segments for e in s.transitions.episodes)  # none of row 2
    # the evaluation row alone (train's final evaluation) scores what it scored beside them
    worker = RoundWorker(PlannerEnvConfig(n_steps=31_000, backend="mujoco"), 10_000)
    assert worker.evaluate((EpisodeDraw((5,)),), _zero_actor()) == final.eval_episodes
    assert worker.evaluate((), _zero_actor()) == ()


@pytest.mark.slow
def test_a_rounds_transition_is_the_planner_envs_step():
    """The same episode and action: the batch closes the transition ``HighLevelEnv.step``
    returns (the batch's closed-form kinematics against pinocchio: to rounding)."""
    n_steps = 3000
    deterministic = GaussianActor(_zero_actor(), np.zeros((6, 4)), np.full(6, -30.0))
    _, segments = _round(n_steps, (EpisodeDraw((7,)),), actor=deterministic)
    transitions = segments[-1][1].transitions
    assert len(transitions) == 1 and transitions.dones == [True]  # no drop in these 3 s
    env = HighLevelEnv(PlannerEnvConfig(n_steps=n_steps, backend="mujoco"))
    observation, _ = env.reset(seed=7)
    assert np.array_equal(observation, transitions.observations[0])
    next_observation, reward, done, _, _ = env.step(transitions.actions[0])
    assert done and np.isclose(reward, transitions.rewards[0], rtol=1e-6)
    assert np.allclose(next_observation, transitions.next_observations[0], atol=1e-5)


def _train(out, *args, wait=True):
    command = [str(BIN / "trifinger-hrl"), "train", "--out", str(out), *TINY, *args]
    if not wait:
        return subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    return subprocess.run(command, capture_output=True, text=True, timeout=600)


def _state(out: Path) -> dict:
    path = out / "checkpoint" / "state.json"
    return json.loads(path.read_text()) if path.is_file() else {"rounds": 0}


def _buffer_size(out: Path) -> int:
    with (out / "checkpoint" / "replay_buffer.pkl").open("rb") as handle:
        return pickle.load(handle).size()


@pytest.mark.slow
def test_batched_training_survives_a_kill_resumes_and_loads(tmp_path, trajectory):
    out = tmp_path / "run"
    proc = _train(out, "--episodes-per-round", "3", "--episodes", "30", wait=False)
    deadline = time.monotonic() + 300
    while _state(out)["rounds"] < 1:
        assert proc.poll() is None, proc.communicate()[1]
        assert time.monotonic() < deadline, "training made no progress"
        time.sleep(0.2)
    workers = ray_workers(proc.pid, "RoundWorker")
    assert len(workers) == 2
    below = descendants(proc.pid)  # the two workers and Ray's own processes
    session_dirs = _session_dirs(below)
    assert len(session_dirs) == 1
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    killed_at = time.monotonic()
    killed = _state(out)
    while any(alive(pid) for pid in workers):  # they share the trainer's fate
        assert time.monotonic() < killed_at + 60, "the workers outlived the trainer"
        time.sleep(0.2)
    assert killed["episodes"] == 3 * killed["rounds"] and killed["steps"] >= killed["episodes"]
    assert _buffer_size(out) == killed["steps"]  # each round whole, nothing of it lost

    command = [str(BIN / "trifinger-hrl"), "train", "--out", str(out), "--resume"]
    # one more round of the run's 3 episodes (--episodes-per-round kept);
    # --workers changes, --gamma not
    stop = str(3 * killed["rounds"] + 3)
    resumed = subprocess.run(
        [*command, "--episodes", stop, "--gamma", "0.5", "--workers", "1"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert resumed.returncode == 0, resumed.stderr
    state = _state(out)
    assert state["rounds"] == killed["rounds"] + 1 and state["session"] == 2
    assert state["episodes"] == int(stop) and _buffer_size(out) == state["steps"]
    saved = json.loads((out / "options.json").read_text())
    assert (saved["gamma"], saved["envs"], saved["workers"]) == (0.9, 3, 1)
    episodes = (out / "episodes.csv").read_text().splitlines()
    assert episodes[0] == ",".join(EPISODE_COLUMNS)
    assert [int(row.split(",")[1]) for row in episodes[1:]] == list(range(1, int(stop) + 1))
    assert all(row.endswith(",94.0,0.5") for row in episodes[1:])  # --no-dr: the nominal cube
    evaluations = (out / "evaluations.csv").read_text().splitlines()
    assert len(evaluations) == 1 + state["rounds"] + 1  # the header, each round, the end
    card = load_card(out / "best_model.npz")  # refused if it were not the .npz's card
    scores = [float(row.split(",")[1]) for row in evaluations[1:]]
    assert np.isclose(float(card.scores[0].figure.split()[0]), max(scores), atol=0.1)
    assert (
        card.command.startswith("trifinger-hrl train --out ") and "--backend mujoco" in card.command
    )
    assert card.training["backend"] == "mujoco" and card.variant == "TP+CP"
    assert card.policy_config["skills"]["grasp_s"] == SkillConfig().grasp_s
    assert (out / "training_curve.png").is_file()

    policy = load_policy(f"sac:{out / 'best_model.zip'}")
    actor = load_policy(f"sac:{out / 'best_model.npz'}").planner
    observation = np.zeros(OBS_DIM, np.float32)
    assert np.max(np.abs(actor(observation) - policy.planner(observation))) < 1e-5
    # Ray's agents notice their raylet's end at their next check (about a minute here)
    while any(alive(pid) for pid in below):
        assert time.monotonic() < killed_at + 300, "Ray's processes outlived the trainer"
        time.sleep(1)
    shutil.rmtree(session_dirs.pop())  # a killed command cannot delete its session folder


@pytest.mark.slow
def test_the_final_model_is_evaluated_and_a_resumed_run_is_an_unbroken_one(tmp_path):
    """Stopped after 2 episodes and resumed to 4, a run logs what one that ran to 4 logs:
    the models after 0, 2 and 4 episodes evaluated once each, the same scores, the same
    best model (the checkpoint keeps the trainer's random generators)."""
    whole, parts = tmp_path / "whole", tmp_path / "parts"
    legs = {whole: ["4"], parts: ["2", "4"]}
    for out, stops in legs.items():
        for i, stop in enumerate(stops):
            resume = ["--resume"] if i else []
            proc = _train(
                out, "--episodes-per-round", "2", "--episodes", stop, "--workers", "1", *resume
            )
            assert proc.returncode == 0, proc.stderr
    logged = {}
    for out in legs:
        rows = (out / "evaluations.csv").read_text().splitlines()
        assert rows[0] == "step,official_score,wall_s,episodes"
        logged[out] = [(step, score, episodes) for step, score, _, episodes in
                       (row.split(",") for row in rows[1:])]  # fmt: skip
        assert [int(episodes) for _, _, episodes in logged[out]] == [0, 2, 4]
        assert _state(out)["evaluated_at"] == 4
    assert logged[parts] == logged[whole]
    best = [load_card(out / "best_model.npz") for out in legs]
    assert [(c.episodes, c.decisions, c.scores, c.npz_sha256) for c in best] == [
        (best[0].episodes, best[0].decisions, best[0].scores, best[0].npz_sha256)
    ] * 2
    final = [(out / "checkpoint" / "model.zip") for out in legs]
    observation = np.linspace(-1, 1, OBS_DIM).astype(np.float32)
    actions = [load_policy(f"sac:{path}").planner(observation) for path in final]
    assert np.array_equal(actions[0], actions[1])


def _session_dirs(pids) -> set[str]:
    """The embedded Ray sessions' temporary folders named on these processes' command
    lines (``parallel.ray_session`` makes them)."""
    found = set()
    for pid in pids:
        try:
            command = Path(f"/proc/{pid}/cmdline").read_bytes().decode(errors="replace")
        except OSError:
            continue
        found |= set(re.findall(r"(/[^\x00= ]*/trifinger_hrl_ray_[^/\x00 ]+)", command))
    return found


def test_a_resumed_log_keeps_the_columns_it_was_started_with(tmp_path):
    from trifinger_hrl.training.training_log import append_csv as _append_csv

    path = tmp_path / "episodes.csv"
    path.write_text("step,episode,drops\n1,1,0\n")  # written by an older version
    _append_csv(path, {"step": 2, "episode": 2, "drops": 3, "cube_mass_g": 94.0})
    assert path.read_text().splitlines() == ["step,episode,drops", "1,1,0", "2,2,3"]


def test_batched_training_rejects_bad_input(tmp_path):
    proc = _train(tmp_path / "x", "--episodes", "-1")
    assert proc.returncode == 2 and "--episodes and --workers must be ≥ 0" in proc.stderr
    command = [str(BIN / "trifinger-hrl"), "train", "--out", str(tmp_path / "y")]
    proc = subprocess.run([*command, "--episodes", "4"], capture_output=True, text=True)
    assert proc.returncode == 2 and "--episodes needs --backend mujoco" in proc.stderr
    assert not (tmp_path / "x").exists() and not (tmp_path / "y").exists()
