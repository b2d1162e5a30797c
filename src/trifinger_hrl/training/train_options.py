"""Options of ``trifinger-hrl train``: a dataclass whose fields become the CLI flags
(``steps`` is ``--decisions``; ``envs`` is ``--processes`` on PyBullet and
``--episodes-per-round`` on MuJoCo, see ``commands.train``).

Kept apart from ``train`` so that the CLI can build its parser without importing
the simulator or stable-baselines3 (the real-robot path loads neither).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from pathlib import Path

from trifinger_hrl.errors import TrifingerHrlError
from trifinger_hrl.platform.factory import SIMULATORS
from trifinger_hrl.platform.randomized import resolve_ranges


class TrainingError(TrifingerHrlError, RuntimeError):
    """Training cannot start or resume with the given folder and options."""


#: the flags whose names differ from their fields'
_FLAGS = {"steps": "--decisions", "envs": "--processes / --episodes-per-round"}
#: the field ``envs`` as each backend reads it
ENVS_FLAGS = {"pybullet": "--processes", "mujoco": "--episodes-per-round"}


def flag_of(field_name: str) -> str:
    """The command-line flag of a ``TrainOptions`` field."""
    return _FLAGS.get(field_name, "--" + field_name.replace("_", "-"))


@dataclass(frozen=True)
class TrainOptions:
    """Options of ``trifinger-hrl train`` (each field is a command-line flag)."""

    out: Path = field(default=Path("runs/sac"), metadata={"help": "output folder"})
    dr: bool = field(default=True, metadata={"help": "domain randomization (TP+CP+DR)"})
    dr_ranges: str = field(
        default="training",
        metadata={
            "help": "with --dr: training (the shipped planners' ranges), map (the "
            "robustness map's cubes: mass ×0.6–1.8, friction ×0.5–1.0, noise σ 2 mm), "
            "holdable (tip–cube μ 0.3–0.6, mass ×0.75–1.4, noise σ 2 mm) or a ranges "
            "file FILE.json (identify's dr.json; the run keeps a copy)"
        },
    )
    backend: str = field(
        default="pybullet",
        metadata={"help": "simulator of the training episodes: pybullet or mujoco"},
    )
    steps: int = field(default=500, metadata={"help": "contact decisions to train"})
    episodes: int = field(
        default=0,
        metadata={
            "help": "training episodes, in place of --decisions (MuJoCo only; 0: use --decisions)"
        },
    )
    envs: int = field(
        default=1,
        metadata={
            "help": "PyBullet: parallel environment processes; MuJoCo: episodes run in "
            "lockstep per round, split over --workers"
        },
    )
    workers: int = field(
        default=0, metadata={"help": "MuJoCo: Ray workers (0: one per core, at most 2)"}
    )
    address: str = field(
        default="",
        metadata={
            "help": "MuJoCo: run the workers on this Ray cluster, HOST:PORT (default: "
            "$RAY_ADDRESS, else Ray on this machine)"
        },
    )
    resume: bool = field(
        default=False,
        metadata={
            "help": "continue from OUT/checkpoint with the run's options; only --decisions, "
            "--episodes, --address (from this command), --processes / --episodes-per-round "
            "and --workers (where given) change"
        },
    )
    seed: int = field(default=0, metadata={"help": "seed of SAC and the training episodes"})
    episode_s: float = field(default=120.0, metadata={"help": "episode length [s]"})
    eval_every: int = field(default=125, metadata={"help": "decisions between evaluations"})
    eval_seeds: str = field(default="1000", metadata={"help": "comma-separated eval seeds"})
    learning_starts: int = field(default=30, metadata={"help": "random decisions before learning"})
    gradient_steps: int = field(default=16, metadata={"help": "SAC updates per decision"})
    batch_size: int = field(default=128, metadata={"help": "SAC minibatch"})
    gamma: float = field(default=0.9, metadata={"help": "discount per decision"})
    learning_rate: float = field(default=3e-4, metadata={"help": "Adam step size"})
    hidden: int = field(default=64, metadata={"help": "units in each of 2 hidden layers"})
    initial_entropy: float = field(
        default=0.1, metadata={"help": "initial SAC entropy coefficient (then tuned)"}
    )
    tp_start: bool = field(
        default=False,
        metadata={
            "help": "the untrained actor proposes TP's contacts (its mean head starts at 0) "
            "and explores around them with --tp-start-std; off: SB3's random start"
        },
    )
    tp_start_std: float = field(
        default=0.3,
        metadata={"help": "with --tp-start: the untrained actor's std before the tanh"},
    )

    def __post_init__(self) -> None:
        positive = ("steps", "envs", "eval_every", "gradient_steps", "batch_size", "hidden")
        for name in positive:
            if getattr(self, name) < 1:
                raise TrainingError(f"{flag_of(name)} must be ≥ 1")
        if self.episodes < 0 or self.workers < 0:
            raise TrainingError("--episodes and --workers must be ≥ 0")
        if self.backend != "mujoco" and not self.resume:  # resume: the run's backend decides
            for name in ("episodes", "address"):
                if getattr(self, name):
                    raise TrainingError(f"--{name} needs --backend mujoco (batched training)")
        if not self.initial_entropy > 0.0:
            raise TrainingError("--initial-entropy must be > 0")
        if not 0.0 < self.tp_start_std <= 1.0:
            raise TrainingError("--tp-start-std must be in (0, 1]")
        if not 0.0 < self.gamma < 1.0:
            raise TrainingError("--gamma must be in (0, 1)")
        if not 1.0 <= self.episode_s <= 120.0:
            raise TrainingError("--episode-s must be in [1, 120]")
        resolve_ranges(self.dr_ranges)  # a name, or a readable ranges file
        if self.backend not in SIMULATORS:
            raise TrainingError(f"--backend must be one of {', '.join(SIMULATORS)}")
        self.eval_seed_list()  # validate

    def eval_seed_list(self) -> list[int]:
        try:
            return [int(s) for s in self.eval_seeds.split(",") if s.strip()]
        except ValueError:
            raise TrainingError(f"--eval-seeds must be integers, got {self.eval_seeds!r}") from None

    def command(self) -> str:
        """The ``trifinger-hrl train`` command line of these options (every field that is
        not its default, ``--resume`` and ``--address`` left out)."""
        words = ["trifinger-hrl", "train"]
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in ("resume", "address") or value == f.default:
                continue
            if isinstance(value, bool):
                words.append(("--" if value else "--no-") + f.name.replace("_", "-"))
            elif f.name == "envs":
                words += [ENVS_FLAGS[self.backend], str(value)]
            else:
                words += [flag_of(f.name), str(value)]
        return " ".join(words)

    def env_config(self):
        """The ``PlannerEnvConfig`` of the training episodes."""
        from trifinger_hrl.training.env import PlannerEnvConfig

        dynamics = resolve_ranges(self.dr_ranges) if self.dr else None
        return PlannerEnvConfig(
            dynamics=dynamics, n_steps=round(self.episode_s * 1000), backend=self.backend
        )
