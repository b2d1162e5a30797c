"""``trifinger-hrl train --backend mujoco``: SAC over lockstep batches of MuJoCo episodes.

Training runs in *rounds*. A round is ``--episodes-per-round`` (the option ``envs``)
official episodes run together,
split over ``--workers`` Ray actors (``batch_collect``: each a ``BatchLoop`` over a
``BatchedMujocoPlatform``), plus one row per ``--eval-seeds`` seed that follows the
round's frozen deterministic actor. Every 10 s of simulated time the workers hand over
the decisions closed so far; this process adds them to SAC's replay buffer, makes
``--gradient-steps`` updates per new transition (``SAC.train``) and sends the updated
actor back, so every worker samples from an actor at most one goal period old.

After each round: one ``episodes.csv`` row per training episode, one
``evaluations.csv`` row with the mean score of the evaluation rows; if that mean is the
best so far, the actor they followed becomes ``best_model.zip`` / ``best_model.npz``;
then the checkpoint (``checkpoint/``: model, replay buffer, ``state.json``) is
replaced atomically. A kill or Ctrl-C loses at most the round in progress, and
``--resume`` starts the next round from the checkpoint.

Once the budget is spent, the final model gets an evaluation of its own (the same
seeds, no training rows), so the model the last round trained can become
``best_model``. ``state["evaluated_at"]`` keeps the episode count of the model last
evaluated: a run resumed with a larger budget does not evaluate that model again, and
its ``evaluations.csv`` has the rows of a run that was never stopped.

Training episode ``e`` of a run with ``--seed s`` draws its trajectory and dynamics from
``default_rng([s, e])`` (``draw_episode``), evaluation seed ``v`` from
``default_rng(v)`` as ``HighLevelEnv.reset(seed=v)`` does, so a resumed run sees the
episodes an uninterrupted one would.
"""

from __future__ import annotations

import io
import os
import time
from contextlib import closing
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from trifinger_hrl.atomic import atomic_path
from trifinger_hrl.parallel import ActorGroup, actor_group
from trifinger_hrl.planner.numpy_actor import NumpyActor
from trifinger_hrl.training.actor_export import export_actor
from trifinger_hrl.training.batch_collect import (
    EpisodeDraw,
    GaussianActor,
    RoundPlan,
    RoundWorker,
    Segment,
)
from trifinger_hrl.training.train_options import TrainOptions

#: simulated ticks between two hand-overs (one goal period of the official task)
SYNC_TICKS = 10_000


def export_gaussian_actor(model) -> GaussianActor:
    """The stochastic actor of an SB3 ``SAC`` model, for numpy."""
    log_std = model.policy.actor.log_std
    return GaussianActor(
        export_actor(model),
        log_std.weight.detach().cpu().numpy().copy(),
        log_std.bias.detach().cpu().numpy().copy(),
    )


def worker_count(options: TrainOptions) -> int:
    """``--workers``, or one per core (at most 2 here), never more than ``envs``
    (``--episodes-per-round``)."""
    wanted = options.workers or min(os.cpu_count() or 1, 2)
    return max(1, min(wanted, options.envs))


def _split(items: tuple, parts: int) -> list[tuple]:
    bounds = np.linspace(0, len(items), parts + 1).round().astype(int)
    return [items[bounds[w] : bounds[w + 1]] for w in range(parts)]


def train_batched(options: TrainOptions, model, state: dict, checkpoint, out: Path, log) -> None:
    """Run rounds until the budget (``--episodes``, else ``--decisions``) is spent,
    then evaluate the final model unless that was done already.

    ``state`` holds ``episodes``, ``steps`` (decisions), ``rounds``, ``best_score`` and
    ``wall_s``; ``checkpoint.save(model, state)`` and the ``log`` callbacks (``episode``,
    ``evaluation``, ``best``) are ``train``'s.
    """
    target = options.episodes or None

    def progress() -> int:
        return state["episodes"] if target else state["steps"]

    bar = tqdm(
        total=target or options.steps,
        initial=progress(),
        unit="episode" if target else "decision",
    )
    started, wall0 = time.perf_counter(), state["wall_s"]
    workers = actor_group(
        RoundWorker,
        (options.env_config(), SYNC_TICKS),
        worker_count(options),
        options.address or None,
    )
    with workers as group, closing(bar):
        while progress() < bar.total:
            segments, snapshot = _run_round(options, model, state, group)
            state["wall_s"] = wall0 + time.perf_counter() - started
            train_scores = [e.score for s in segments for e in s.train_episodes]
            for summary in (e for s in segments for e in s.train_episodes):
                state["episodes"] += 1
                log.episode(state, summary)
            eval_scores = [e.score for s in segments for e in s.eval_episodes]
            log.evaluation(state, eval_scores, snapshot.episodes, snapshot.steps, snapshot.save)
            state["rounds"] += 1
            model.logger.record("rollout/official_score", float(np.mean(train_scores)))
            model.logger.dump(state["steps"])
            checkpoint.save(model, state)
            bar.update(progress() - bar.n)
            bar.set_postfix(round=state["rounds"], mean_score=f"{np.mean(train_scores):.0f}")
        if _needs_evaluation(state, options):
            bar.set_postfix_str("evaluating the final model")
            snapshot = _snapshot(model, state)
            eval_scores = _evaluate(options, snapshot, group)
            state["wall_s"] = wall0 + time.perf_counter() - started
            log.evaluation(state, eval_scores, snapshot.episodes, snapshot.steps, snapshot.save)
            checkpoint.save(model, state)


def _needs_evaluation(state: dict, options: TrainOptions) -> bool:
    """Whether the model as it is now has not been evaluated yet."""
    return bool(options.eval_seed_list()) and state.get("evaluated_at") != state["episodes"]


@dataclass(frozen=True)
class _Snapshot:
    """The model as it was when a round started (or training ended): what its
    evaluation rows followed."""

    model_zip: bytes  # ``SAC.save``'s bytes
    actor: NumpyActor  # its deterministic actor
    episodes: int  # training episodes behind it
    steps: int  # decisions behind it

    def save(self, out: Path) -> None:
        """``best_model.zip`` and ``best_model.npz`` in ``out``, each replaced atomically."""
        with atomic_path(out / "best_model.zip", suffix=".zip") as tmp:
            Path(tmp).write_bytes(self.model_zip)
        self.actor.save(out / "best_model.npz")


def _snapshot(model, state: dict) -> _Snapshot:
    saved = io.BytesIO()
    model.save(saved)
    return _Snapshot(saved.getvalue(), export_actor(model), state["episodes"], state["steps"])


def _eval_draws(options: TrainOptions) -> tuple[EpisodeDraw, ...]:
    return tuple(EpisodeDraw((seed,)) for seed in options.eval_seed_list())


def _evaluate(options: TrainOptions, snapshot: _Snapshot, workers: ActorGroup) -> list[float]:
    """The scores of the evaluation rows alone, following ``snapshot``'s actor (each
    episode scores what it scores beside the training rows of a round)."""
    shares = _split(_eval_draws(options), len(workers))
    results = workers.call("evaluate", [(share, snapshot.actor) for share in shares])
    return [e.score for summaries in results for e in summaries]


def _run_round(
    options: TrainOptions, model, state: dict, workers: ActorGroup
) -> tuple[list[Segment], _Snapshot]:
    """One round: plans out, then segment by segment transitions in, updates, actor out.

    Returns each worker's final segment and the snapshot the evaluation rows followed.
    """
    first, n_workers = state["episodes"], len(workers)
    draws = tuple(EpisodeDraw((options.seed, e)) for e in range(first, first + options.envs))
    eval_draws = _eval_draws(options) if _needs_evaluation(state, options) else ()
    snapshot = _snapshot(model, state)
    shares = zip(_split(draws, n_workers), _split(eval_draws, n_workers), strict=True)
    actor = _acting(model, state, options)
    plans = [
        (RoundPlan(train, evaluate, actor, snapshot.actor, (options.seed, state["rounds"], w)),)
        for w, (train, evaluate) in enumerate(shares)
    ]
    segments: list[Segment] = workers.call("start", plans)
    while True:
        new = sum(_add(model, segment) for segment in segments)
        state["steps"] += new
        model.num_timesteps = state["steps"]
        if state["steps"] >= options.learning_starts and new:
            model.train(options.gradient_steps * new, batch_size=options.batch_size)
        if segments[0].final:
            return segments, snapshot
        actor = _acting(model, state, options)
        segments = workers.call("advance", [(actor,)] * n_workers)


def _acting(model, state: dict, options: TrainOptions) -> GaussianActor | None:
    """The actor the training rows sample from. Before learning starts: none (uniform
    actions), or with ``--tp-start`` the untrained actor, which explores around TP."""
    if state["steps"] < options.learning_starts and not options.tp_start:
        return None
    return export_gaussian_actor(model)


def _add(model, segment: Segment) -> int:
    """Put a segment's transitions into the replay buffer; their number."""
    t = segment.transitions
    for j in range(len(t)):
        model.replay_buffer.add(
            t.observations[j][None],
            t.next_observations[j][None],
            t.actions[j][None],
            np.array([t.rewards[j]]),
            np.array([t.dones[j]]),
            [{}],
        )
        model.logger.record_mean("reward/tracking", t.tracking[j])
    return len(t)
