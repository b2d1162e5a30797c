"""SB3 callbacks of the PyBullet training path (``train --backend pybullet``).

Imported only once stable-baselines3 is (it needs the ``train`` extra).
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback
from tqdm import tqdm

from trifinger_hrl.training.training_log import EpisodeSummary, TrainingLog


class TrainingProgress(BaseCallback):
    """A progress bar and the episode rows every step; after each collected step (its
    transition is in the buffer, its updates not yet done) an evaluation every
    ``eval_every`` decisions and a checkpoint.

    Args:
        total_steps: the run's decisions in all, for the bar.
        eval_every: decisions between evaluations.
        state: the run's state (saved with each checkpoint), updated here.
        checkpoint: has ``save(model, state)``.
        log: the run's ``TrainingLog``.
        evaluate: the official scores of ``model``'s deterministic planner on the
            evaluation seeds.
        save_model: writes ``model``'s ``best_model.zip`` and ``.npz`` into a folder.
    """

    def __init__(
        self,
        total_steps: int,
        eval_every: int,
        state: dict,
        checkpoint,
        log: TrainingLog,
        evaluate: Callable[[object], list[float]],
        save_model: Callable[[object, object], None],
    ) -> None:
        super().__init__()
        self.total_steps, self.eval_every = total_steps, eval_every
        self.state, self.checkpoint, self.log = state, checkpoint, log
        self.evaluate, self.save_model = evaluate, save_model

    def _on_training_start(self) -> None:
        self.bar = tqdm(total=self.total_steps, initial=self.num_timesteps, unit="decision")
        self.started = time.perf_counter()
        self.wall0 = self.state["wall_s"]
        self.next_eval = (self.num_timesteps // self.eval_every + 1) * self.eval_every
        self.tracking = np.zeros(self.training_env.num_envs)  # paper reward, running episodes

    def _on_step(self) -> bool:
        state = self.state
        state["wall_s"] = self.wall0 + time.perf_counter() - self.started
        for i, info in enumerate(self.locals["infos"]):
            for name, value in info["reward_terms"].items():
                self.logger.record_mean(f"reward/{name}", value)
            self.tracking[i] += info["reward_terms"]["tracking"]
            if "episode_score" in info:
                state["episodes"] += 1
                state["steps"] = self.num_timesteps
                summary = EpisodeSummary(
                    info["episode_score"], info["episode_drops"], float(self.tracking[i]),
                    float(info["episode"]["r"]), info["cube_mass_kg"], info["tip_cube_mu"],
                )  # fmt: skip
                self.log.episode(state, summary)
                self.tracking[i] = 0.0
                self.bar.set_postfix(last_score=f"{info['episode_score']:.0f}")
        self.bar.update(self.num_timesteps - self.bar.n)
        return True

    def _on_rollout_end(self) -> None:
        state = self.state
        if self.num_timesteps >= self.next_eval:
            self.next_eval += self.eval_every
            score = self.log.evaluation(
                state, self.evaluate(self.model), state["episodes"], self.num_timesteps,
                lambda out: self.save_model(self.model, out),
            )  # fmt: skip
            if score is not None:
                self.logger.record("eval/official_score", score)
        state["steps"] = self.num_timesteps
        self.checkpoint.save(self.model, state)

    def _on_training_end(self) -> None:
        self.bar.close()
