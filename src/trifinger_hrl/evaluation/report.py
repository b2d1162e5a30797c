"""Evaluation reports: ``report.json`` and ``report.md``, written and read."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from trifinger_hrl.atomic import write_text_atomic
from trifinger_hrl.errors import TrifingerHrlError
from trifinger_hrl.evaluation.analysis import CostBreakdown, SegmentRecord
from trifinger_hrl.evaluation.recovery import RecoveryStats


class ReportError(TrifingerHrlError, ValueError):
    """A report that has no per-segment records, or is no report at all."""


@dataclass(frozen=True)
class EpisodeReport:
    index: int
    seed: int | None  # trajectory seed, None for trajectories read from a file
    score: float  # computed during the run
    steps: int  # episode length [ticks]
    paper_reward: float  # the seed paper's Σ 0.001·exp(−300‖goal − cube‖²), at most 120
    replay_verified: bool | None  # None when the replay was skipped
    replay_score: float | None
    replay_message: str
    wall_s: float  # the episode loop
    replay_wall_s: float
    commands_over_limits: int
    drops: int
    cost: CostBreakdown
    action_log: str  # file name in the report's folder; "" when not stored
    plot: str
    segments: tuple[SegmentRecord, ...] = ()  # cost per goal segment (older reports: none)
    recovery: RecoveryStats | None = None  # drops, time to recover each, time not carrying
    #: fraction of ticks with a saturated applied torque, per finger (older reports: none)
    saturated_fraction_per_finger: tuple[float, ...] = ()
    #: fraction of ticks on which the safety layer clipped the commanded torque, per finger
    clipped_fraction_per_finger: tuple[float, ...] = ()

    @classmethod
    def from_dict(cls, data: dict) -> EpisodeReport:
        """The report as ``asdict`` wrote it into ``report.json`` (segments may be absent)."""
        segments = tuple(
            SegmentRecord(**{**s, "goal_world_m": tuple(s["goal_world_m"])})
            for s in data.get("segments", ())
        )
        recovery = data.get("recovery")
        if recovery is not None:
            recovery = RecoveryStats(
                **{
                    **recovery,
                    "drop_s": tuple(recovery["drop_s"]),
                    "recovery_s": tuple(recovery["recovery_s"]),
                }
            )
        return cls(
            **{
                **data,
                "cost": CostBreakdown(**data["cost"]),
                "segments": segments,
                "recovery": recovery,
                "saturated_fraction_per_finger": tuple(
                    data.get("saturated_fraction_per_finger", ())
                ),
                "clipped_fraction_per_finger": tuple(data.get("clipped_fraction_per_finger", ())),
            }
        )


def _recovery_cell(recovery: RecoveryStats | None) -> str:
    """Each drop's time to carry again [s]; "never" for one the episode did not recover."""
    if recovery is None:
        return ""
    cells = [f"{s:.1f}" for s in recovery.recovery_s] + ["never"] * recovery.unrecovered
    return ", ".join(cells) if cells else "–"


@dataclass(frozen=True)
class Summary:
    mean: float
    median: float
    std: float
    n: int

    @classmethod
    def of(cls, scores: list[float]) -> Summary:
        values = np.asarray(scores, dtype=float)
        return cls(float(values.mean()), float(np.median(values)), float(values.std()), len(values))


@dataclass(frozen=True)
class EvaluationReport:
    policy: str
    dynamics: str  # "nominal" or "perturbed" (see platform/randomized.py)
    backend: str  # "pybullet" (the official simulator) or "mujoco"
    workers: int
    wall_s: float  # the whole evaluation, replays included
    summary: Summary
    all_replays_verified: bool | None
    episodes: list[EpisodeReport]
    #: the resolved ``PolicyConfig`` (``as_dict``) and the code's commit (``provenance``)
    config: dict = field(default_factory=dict)
    code_commit: str | None = None

    def write(self, out_dir: str | Path) -> tuple[Path, Path]:
        out_dir = Path(out_dir)
        json_path = out_dir / "report.json"
        md_path = out_dir / "report.md"
        write_text_atomic(json_path, json.dumps(asdict(self), indent=2) + "\n")
        write_text_atomic(md_path, self.markdown())
        return json_path, md_path

    def markdown(self) -> str:
        s = self.summary
        verified = {True: "yes", False: "NO", None: "skipped"}[self.all_replays_verified]
        lines = [
            f"# Evaluation of policy `{self.policy}`",
            "",
            f"- simulator: {self.backend}; dynamics: {self.dynamics}; episodes: {s.n}, "
            f"workers: {self.workers}, "
            f"wall time: {self.wall_s:.0f} s",
            f"- score: mean **{s.mean:.0f}**, median {s.median:.0f}, std {s.std:.0f}",
            f"- every action log verified by the official replay: {verified}",
            f"- commands over the limits: {sum(e.commands_over_limits for e in self.episodes)}, "
            f"drops: {sum(e.drops for e in self.episodes)}",
            "",
            "| episode | seed | score | paper reward | replay score | verified "
            "| over-limit commands | drops | recovery [s] | not carrying [s] "
            "| saturated torque, fingers 0/1/2 [% of ticks] | wall [s] |",
            "|---:|---:|---:|---:|---:|:---:|---:|---:|---:|---:|---:|---:|",
        ]
        for e in self.episodes:
            replay = "" if e.replay_score is None else f"{e.replay_score:.0f}"
            ok = {True: "yes", False: "NO", None: "-"}[e.replay_verified]
            seed = "" if e.seed is None else str(e.seed)
            lines.append(
                f"| {e.index} | {seed} | {e.score:.0f} | {e.paper_reward:.1f} | {replay} | {ok} | "
                f"{e.commands_over_limits} | {e.drops} | {_recovery_cell(e.recovery)} | "
                f"{'' if e.recovery is None else f'{e.recovery.not_carrying_s:.1f}'} | "
                f"{'/'.join(f'{100 * f:.1f}' for f in e.saturated_fraction_per_finger)} | "
                f"{e.wall_s:.0f} |"
            )
        lines += [
            "",
            "Where the cost goes (mean per episode; see `evaluation/analysis.py`):",
            "",
            "| startup | transit xy | transit z | steady xy | steady z |",
            "|---:|---:|---:|---:|---:|",
            "| "
            + " | ".join(
                f"{np.mean([getattr(e.cost, name) for e in self.episodes]):.0f}"
                for name in ("startup", "transit_xy", "transit_z", "steady_xy", "steady_z")
            )
            + " |",
        ]
        lines += [
            "",
            "Cost per goal segment: `episodes[].segments` in `report.json`; "
            "`trifinger-hrl arena-map report.json` draws it against the goals' positions.",
        ]
        failed = [e for e in self.episodes if e.replay_verified is False]
        if failed:
            lines += ["", "## Rejected replays", ""]
            lines += [f"- episode {e.index}: {e.replay_message}" for e in failed]
        return "\n".join(lines) + "\n"


def finished_episodes(
    folder: str | Path,
    policy: str,
    dynamics: str,
    trajectories: list,
    n_steps: int,
    replayed: bool,
    backend: str = "pybullet",
) -> list[dict] | None:
    """The episodes (as dicts) of an earlier identical run in ``folder``'s
    ``report.json``: the same policy, dynamics, backend, trajectory seeds (none from a
    file), episode length and replay choice; None where there is no such run."""
    path = Path(folder) / "report.json"
    try:
        report = json.loads(path.read_text())
        episodes = report["episodes"]
        same = (
            report["policy"].split(" ")[0] == policy
            and report["dynamics"] == dynamics
            and report.get("backend", "pybullet") == backend
            and [e["seed"] for e in episodes] == [seed for seed, _ in trajectories]
            and None not in [seed for seed, _ in trajectories]
            and all(e["steps"] == n_steps for e in episodes)
            and all((e["replay_verified"] is not None) == replayed for e in episodes)
        )
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return episodes if same else None


def _episodes(path: Path) -> list[dict]:
    """The episode dicts of a ``report.json`` or of every cell of a ``robustness.json``."""
    try:
        data = json.loads(path.read_text())
    except OSError as err:
        raise ReportError(f"cannot read {path}: {err.strerror or err}") from None
    except ValueError:
        raise ReportError(f"{path} is not JSON") from None
    if isinstance(data, dict) and isinstance(data.get("episodes"), list):
        return data["episodes"]
    if isinstance(data, dict) and isinstance(data.get("cells"), list):
        return [e for cell in data["cells"] for e in cell.get("episodes", [])]
    raise ReportError(f"{path} is neither a report.json nor a robustness.json")


def load_episodes(paths: list[str | Path]) -> list[EpisodeReport]:
    """Every episode of the reports, each with its segment records."""
    episodes = []
    for path in map(Path, paths):
        found = _episodes(path)
        if not found or any("segments" not in e for e in found):
            raise ReportError(
                f"{path} has no per-segment records (written before they existed); "
                "run the evaluation again to get them"
            )
        try:
            episodes += [EpisodeReport.from_dict(e) for e in found]
        except (TypeError, KeyError, ValueError):
            raise ReportError(f"{path}: its episodes do not have the report layout") from None
    return episodes
