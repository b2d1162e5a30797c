"""``trifinger-hrl train``: SAC over ``HighLevelEnv``, resumable, keeping the best model.

Output folder::

    OUT/checkpoint/model.zip, replay_buffer.pkl, rng.pkl, state.json  (after every step)
    OUT/best_model.zip, OUT/best_model.card.json                         (best periodic evaluation)
    OUT/best_model.npz    its actor for numpy (``numpy_actor``), as ``sac:PATH`` takes it
    OUT/episodes.csv      one row per training episode (paper reward, official score, drops)
    OUT/evaluations.csv   one row per periodic evaluation
    OUT/logs/session_N/   SB3's CSV and tensorboard logs of the N-th (resumed) session

Every file is replaced atomically, so a kill at any moment leaves the last
complete checkpoint; ``--resume`` continues from it with the replay buffer, the
step count, the best score and the trainer's random generators. Ctrl-C saves a
checkpoint before exiting.
"""

from __future__ import annotations

import dataclasses
import json
import pickle
from pathlib import Path

import numpy as np

from trifinger_hrl.atomic import atomic_path, write_text_atomic
from trifinger_hrl.platform.randomized import resolve_ranges
from trifinger_hrl.training.actor_export import export_actor
from trifinger_hrl.training.env import EpisodeDraw, HighLevelEnv, PlannerEnvConfig
from trifinger_hrl.training.planner_evaluation import evaluate_planner
from trifinger_hrl.training.train_options import TrainingError, TrainOptions
from trifinger_hrl.training.training_log import TrainingLog


def _write_json_atomic(path: Path, data: dict) -> None:
    write_text_atomic(path, json.dumps(data, indent=2))


def _make_env(config: PlannerEnvConfig, seed: int):
    def make():
        from stable_baselines3.common.monitor import Monitor

        env = Monitor(HighLevelEnv(config))
        env.reset(seed=seed)
        return env

    return make


def _evaluate(model, config: PlannerEnvConfig, seeds: list[int]) -> list[float]:
    """Official scores of ``model``'s deterministic actor (as exported, the planner the
    robot runs) on the episodes of ``seeds``."""
    draws = [EpisodeDraw((seed,)) for seed in seeds]
    return [summary.score for summary in evaluate_planner(export_actor(model), config, draws)]


def _save_best(model, out: Path) -> None:
    """``best_model.zip`` and its exported actor ``best_model.npz``, each replaced atomically."""
    with atomic_path(out / "best_model.zip", suffix=".zip") as tmp:
        model.save(tmp)
    export_actor(model).save(out / "best_model.npz")


class _Checkpoint:
    """``checkpoint/``: the model, its replay buffer, ``state.json`` and the trainer's
    random generators (``rng.pkl``: torch's and numpy's global ones, which SAC's updates
    and SB3's replay-buffer sampling draw from)."""

    def __init__(self, out: Path) -> None:
        self.dir = out / "checkpoint"
        self.model = self.dir / "model.zip"
        self.buffer = self.dir / "replay_buffer.pkl"
        self.state = self.dir / "state.json"
        self.rng = self.dir / "rng.pkl"

    def exists(self) -> bool:
        return self.model.is_file() and self.buffer.is_file() and self.state.is_file()

    def save(self, model, state: dict) -> None:
        import torch

        self.dir.mkdir(parents=True, exist_ok=True)
        with atomic_path(self.model, suffix=".zip") as tmp:
            model.save(tmp)
        with atomic_path(self.buffer, suffix=".pkl") as tmp:
            model.save_replay_buffer(tmp)
        with atomic_path(self.rng, suffix=".pkl") as tmp:
            rng = {"torch": torch.get_rng_state(), "numpy": np.random.get_state()}
            Path(tmp).write_bytes(pickle.dumps(rng))
        _write_json_atomic(self.state, state)

    def restore_rng(self) -> None:
        """Continue the generators where the checkpoint left them (``SAC.load`` seeds
        them afresh); a checkpoint written before they were kept has none."""
        import torch

        if not self.rng.is_file():
            return
        rng = pickle.loads(self.rng.read_bytes())
        torch.set_rng_state(rng["torch"])
        np.random.set_state(rng["numpy"])


def _resumed_options(
    options_file: Path, given: TrainOptions, given_flags: frozenset[str]
) -> TrainOptions:
    """The run's saved options. The budget (``--decisions``, ``--episodes``) comes from the
    new command, and so does ``--address``; ``envs`` (``--processes`` /
    ``--episodes-per-round``) and ``--workers`` too where it gives them (``given_flags``)."""
    try:
        saved = json.loads(options_file.read_text())
        saved["out"] = Path(saved["out"])
        run = TrainOptions(**saved)
    except (OSError, ValueError, TypeError, KeyError) as err:
        raise TrainingError(f"--resume: cannot read {options_file}: {err}") from None
    changed = {"steps": given.steps, "episodes": given.episodes, "address": given.address}
    changed |= {name: getattr(given, name) for name in ("envs", "workers") if name in given_flags}
    return dataclasses.replace(run, out=given.out, resume=True, **changed)


def _buffer_size(options: TrainOptions) -> int:
    """Room for every decision of the run (about 13 per episode, 30 allowed)."""
    return max(10_000, 2 * options.steps, 30 * options.episodes)


def _sac_model(SAC, configure, options: TrainOptions, env, checkpoint: _Checkpoint, state: dict):
    """The checkpoint's model and replay buffer (``--resume``), else a new SAC; logging to
    ``OUT/logs/session_N``."""
    if options.resume:
        model = SAC.load(checkpoint.model, env=env, device="cpu")
        model.load_replay_buffer(checkpoint.buffer)
        checkpoint.restore_rng()
    else:
        model = SAC(
            "MlpPolicy",
            env,
            learning_rate=options.learning_rate,
            buffer_size=_buffer_size(options),
            learning_starts=options.learning_starts,
            batch_size=options.batch_size,
            gamma=options.gamma,
            train_freq=1,
            gradient_steps=options.gradient_steps,
            ent_coef=f"auto_{options.initial_entropy}",
            policy_kwargs={"net_arch": [options.hidden, options.hidden]},
            seed=options.seed,
            device="cpu",
        )
        if options.tp_start:
            start_at_tp(model, options.tp_start_std)
    log_dir = options.out / "logs" / f"session_{state['session']}"
    model.set_logger(configure(str(log_dir), ["csv", "tensorboard"]))
    return model


def start_at_tp(model, std: float) -> None:
    """Make a new SAC's actor TP plus exploration: ``μ(o) = 0`` (action 0 is TP's face
    centres) and ``σ(o) = std`` for every observation, by zeroing the mean head and the
    log-std head's weights and setting its bias to ``ln std``.

    The heads still learn: their gradients ``∂L/∂W = δ h_Kᵀ`` do not vanish at W = 0.
    Against SB3's random start it measured a tie (docs/batch.md, "Batched training").
    """
    import torch

    actor = model.policy.actor
    with torch.no_grad():
        actor.mu.weight.zero_()
        actor.mu.bias.zero_()
        actor.log_std.weight.zero_()
        actor.log_std.bias.fill_(float(np.log(std)))


def _train_batched(options: TrainOptions, state: dict, checkpoint: _Checkpoint, SAC, configure):
    """``--backend mujoco``: rounds of lockstep episodes (``batch_train``)."""
    from trifinger_hrl.training.batch_train import train_batched

    state.setdefault("steps", 0)
    state.setdefault("rounds", 0)
    env = HighLevelEnv(options.env_config())  # its spaces only: the workers run the episodes
    model = _sac_model(SAC, configure, options, env, checkpoint, state)
    # a kill or Ctrl-C keeps the checkpoint of the last complete round
    train_batched(options, model, state, checkpoint, options.out, TrainingLog(options))
    if not (options.out / "best_model.zip").exists():  # no evaluation seeds
        _save_best(model, options.out)
    return options.out / "best_model.zip"


def train(options: TrainOptions, given_flags: frozenset[str] = frozenset()) -> Path:
    """Train (or resume) and return the path of the best model. ``given_flags``: the
    options the command line set (a resumed run keeps its ``envs`` and ``--workers``
    unless given)."""
    import torch

    from trifinger_hrl.quiet import silenced_stderr

    with silenced_stderr():  # SB3 imports the old gym where installed, which prints
        from stable_baselines3 import SAC
        from stable_baselines3.common.logger import configure
        from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    from trifinger_hrl.training.train_callbacks import TrainingProgress

    torch.set_num_threads(1)  # tiny networks: threads only fight the simulator for cores
    out = options.out
    checkpoint = _Checkpoint(out)
    options_file = out / "options.json"
    if options.resume:
        if not checkpoint.exists():
            raise TrainingError(f"--resume: no complete checkpoint in {checkpoint.dir}")
        state = json.loads(checkpoint.state.read_text())
        options = _resumed_options(options_file, options, given_flags)
    else:
        if checkpoint.exists():
            raise TrainingError(
                f"{out} already holds a training run; pass --resume or choose another --out"
            )
        state = {"session": 0, "best_score": None, "episodes": 0, "wall_s": 0.0}
        state |= {"steps": 0, "rounds": 0}
    out.mkdir(parents=True, exist_ok=True)
    if not options.resume and options.dr_ranges.endswith(".json"):
        # the run keeps its own copy, so a resume trains on the ranges it began with
        ranges_copy = out / "dr_ranges.json"
        write_text_atomic(ranges_copy, resolve_ranges(options.dr_ranges).to_json())
        options = dataclasses.replace(options, dr_ranges=str(ranges_copy))
    saved = dataclasses.asdict(options)
    _write_json_atomic(options_file, {**saved, "out": str(options.out), "resume": False})
    state["session"] += 1

    if options.backend == "mujoco":
        return _train_batched(options, state, checkpoint, SAC, configure)
    config = options.env_config()
    makers = [
        _make_env(config, options.seed * 1000 + state["session"] * 100 + i)
        for i in range(options.envs)
    ]
    env = DummyVecEnv(makers) if options.envs == 1 else SubprocVecEnv(makers, "spawn")
    model = _sac_model(SAC, configure, options, env, checkpoint, state)
    eval_seeds = options.eval_seed_list()

    progress = TrainingProgress(
        options.steps, options.eval_every, state, checkpoint, TrainingLog(options),
        evaluate=lambda model: _evaluate(model, config, eval_seeds),
        save_model=_save_best,
    )  # fmt: skip

    remaining = options.steps - model.num_timesteps
    try:
        if remaining > 0:
            model.learn(remaining, callback=progress, reset_num_timesteps=False)
    except KeyboardInterrupt:
        checkpoint.save(model, state)
        env.close()
        raise
    env.close()
    if not (out / "best_model.zip").exists():  # no evaluation fell inside the budget
        _save_best(model, out)
    return out / "best_model.zip"
