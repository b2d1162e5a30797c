"""The plan of ``trifinger-hrl sweep``: its variants, and a dataclass whose fields are
the command's flags.

Kept apart from ``sweep`` so that the CLI can build its parser without importing the
simulators (as ``training.train_options`` is for ``train``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from trifinger_hrl import robot
from trifinger_hrl.errors import TrifingerHrlError


@dataclass(frozen=True)
class SweepVariant:
    label: str
    dr: bool | None  # None: nothing to train (TP); else train with or without DR
    dr_ranges: str = "training"  # ``train --dr-ranges``


VARIANTS = {
    v.label: v
    for v in (
        SweepVariant("TP", None),
        SweepVariant("TP+CP", False),
        SweepVariant("TP+CP+DR", True, "training"),
        SweepVariant("TP+CP+DR-map", True, "map"),
    )
}


class SweepError(TrifingerHrlError, ValueError):
    """A sweep plan that cannot run, or an output folder that holds another sweep."""


@dataclass(frozen=True)
class SweepPlan:
    """What the sweep trains and evaluates (``plan.json`` in its folder); each field is a
    flag of ``trifinger-hrl sweep``."""

    variants: tuple[str, ...] = field(
        default=tuple(VARIANTS), metadata={"help": "comma-separated, TP included"}
    )
    seeds: tuple[int, ...] = field(default=(1, 2, 3), metadata={"help": "training seeds"})
    episodes: int = field(default=300, metadata={"help": "training episodes per trial"})
    envs: int = field(default=100, metadata={"help": "training episodes per batched round"})
    episode_s: float = field(default=120.0, metadata={"help": "training episode [s]"})
    gradient_steps: int = field(default=2, metadata={"help": "SAC updates per decision"})
    learning_starts: int = field(default=30, metadata={"help": "decisions before updates"})
    batch_size: int = field(default=128, metadata={"help": "SAC minibatch"})
    eval_n: int = field(
        default=64, metadata={"help": "held-back trajectories, each nominal and perturbed"}
    )
    eval_seed: int = field(
        default=5000,
        metadata={"help": "their first seed (training draws its own trajectories)"},
    )
    eval_steps: int = field(
        default=robot.EPISODE_STEPS, metadata={"help": "evaluation episode length"}
    )

    def __post_init__(self) -> None:
        unknown = [v for v in self.variants if v not in VARIANTS]
        if unknown or "TP" not in self.variants:
            raise SweepError(
                f"--variants must include TP (the baseline) and come from "
                f"{', '.join(VARIANTS)}; got {', '.join(self.variants)}"
            )
        if not self.seeds or min(self.episodes, self.envs, self.eval_n, self.eval_steps) < 1:
            raise SweepError(
                "--seeds, --episodes, --episodes-per-round, --eval-n and --eval-steps must be ≥ 1"
            )

    def trials(self) -> list[tuple[str, int | None]]:
        """``(variant, training seed)``; TP once, with no seed."""
        trained = [v for v in self.variants if VARIANTS[v].dr is not None]
        return [("TP", None)] + [(v, s) for v in trained for s in self.seeds]
