"""A training run's log and its best model, one implementation for both training paths
(PyBullet through SB3's own loop, MuJoCo in batched rounds).

::

    <out>/episodes.csv      one row per training episode (``EPISODE_COLUMNS``)
    <out>/evaluations.csv   one row per evaluation of the deterministic planner
    <out>/best_model.zip    the model of the best evaluation (SB3), and beside it
    <out>/best_model.npz    its numpy actor, and
    <out>/best_model.card.json  its model card (``planner.model_card``): the command and
                            options of the run, the code's commit, and which evaluation
                            made it the best

The best-model rule: an evaluation's score is the mean official score over the
evaluation seeds; the model becomes ``best_model`` when that mean is higher than every
earlier one of the run (``state["best_score"]``, kept in the checkpoint).
"""

from __future__ import annotations

import csv
import datetime
import json
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from trifinger_hrl.planner.config import PolicyConfig
from trifinger_hrl.planner.model_card import ModelCard, Score, file_sha256
from trifinger_hrl.platform.safety import SIMULATION_SAFETY
from trifinger_hrl.provenance import code_commit
from trifinger_hrl.training.train_options import TrainOptions

EPISODE_COLUMNS = (
    "step",  # decisions trained on when the episode ended
    "episode",  # training episodes so far
    "paper_reward",  # Σ the seed paper's tracking reward
    "reward",  # Σ the planner's reward (tracking and drop penalty)
    "official_score",
    "wall_s",  # the run's training wall time so far [s]
    "drops",
    "cube_mass_g",  # the episode's drawn cube [g]
    "tip_cube_mu",  # its drawn tip–cube friction coefficient (cube × tip)
)
EVALUATION_COLUMNS = ("step", "official_score", "wall_s", "episodes")


@dataclass(frozen=True)
class EpisodeSummary:
    """One finished episode, as the log records it."""

    score: float  # official score
    drops: int
    paper_reward: float  # Σ tracking reward (training rows; 0 for evaluation rows)
    episode_return: float  # Σ r_j (training rows; 0 for evaluation rows)
    cube_mass_kg: float  # the episode's drawn cube
    tip_cube_mu: float  # its drawn tip–cube friction coefficient (cube × tip)


def append_csv(path: Path, row: dict) -> None:
    """Append ``row``; a file that exists keeps its header (a run resumed from an older
    version of this code keeps its columns, and the new ones are left out)."""
    new = not path.exists()
    fieldnames = list(row)
    if not new:
        with path.open(newline="") as handle:
            fieldnames = next(csv.reader(handle), fieldnames)
    with path.open("a", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=fieldnames, extrasaction="ignore")
        if new:
            writer.writeheader()
        writer.writerow(row)


def read_training_log(path: Path) -> dict[str, np.ndarray]:
    """A training log (``episodes.csv``, ``evaluations.csv``): one array per column."""
    with path.open() as handle:
        rows = list(csv.DictReader(handle))
    return {key: np.array([float(row[key]) for row in rows]) for key in rows[0]}


def moving_mean(values: np.ndarray, window: int) -> np.ndarray:
    """Mean of each run of ``window`` consecutive values (len(values) − window + 1 of them)."""
    return np.convolve(values, np.ones(window) / window, mode="valid")


class TrainingLog:
    """The CSV logs and the best model of the run of ``options`` (in ``options.out``)."""

    def __init__(self, options: TrainOptions) -> None:
        self.options = options
        self.out = Path(options.out)

    def episode(self, state: dict, summary: EpisodeSummary) -> None:
        """A training episode's row, after ``state``'s decisions and episodes."""
        values = (
            state["steps"],
            state["episodes"],
            round(summary.paper_reward, 3),
            round(summary.episode_return, 3),
            round(summary.score, 1),
            round(state["wall_s"], 1),
            summary.drops,
            round(summary.cube_mass_kg * 1000.0, 1),
            round(summary.tip_cube_mu, 3),
        )
        append_csv(self.out / "episodes.csv", dict(zip(EPISODE_COLUMNS, values, strict=True)))

    def evaluation(
        self,
        state: dict,
        scores: list[float],
        trained_on: int,
        trained_steps: int,
        save_model: Callable[[Path], None],
    ) -> float | None:
        """Record an evaluation of the model trained on ``trained_on`` episodes
        (``trained_steps`` decisions) and apply the best-model rule: ``save_model(out)``
        writes ``best_model.zip`` and ``.npz`` when it is the best so far. Returns the
        mean score (None, and nothing written, without scores)."""
        if not scores:
            return None
        score = float(np.mean(scores))
        values = (trained_steps, round(score, 1), round(state["wall_s"], 1), trained_on)
        append_csv(self.out / "evaluations.csv", dict(zip(EVALUATION_COLUMNS, values, strict=True)))
        state["evaluated_at"] = trained_on
        if state["best_score"] is None or score > state["best_score"]:
            state["best_score"] = score
            save_model(self.out)
            self._card(score, len(scores), trained_on, trained_steps).write(
                self.out / "best_model.npz"
            )
        return score

    def _card(self, score: float, n: int, episodes: int, decisions: int) -> ModelCard:
        options = self.options
        evaluation = Score(
            f"{score:.1f} (mean official score of {n} evaluation episodes)",
            f"the run's evaluation on --eval-seeds {options.eval_seeds} ({options.backend})",
            datetime.date.today().isoformat(),
        )
        skills = options.env_config().skill
        return ModelCard(
            variant="TP+CP+DR" if options.dr else "TP+CP",
            command=options.command(),
            training=json.loads(json.dumps(asdict(options), default=str)),
            policy_config=PolicyConfig(skills, SIMULATION_SAFETY).as_dict(),
            code_commit=code_commit(),
            episodes=episodes,
            decisions=decisions,
            scores=(evaluation,),
            npz_sha256=file_sha256(self.out / "best_model.npz"),
        )
