"""Which planner the sweep puts forward for ``default``: steps 1 and 2 of the rule
"`default` after the sweep" in ``docs/decisions.md``.

Candidates are the incumbent (the shipped ``default``, evaluated on the sweep's own
sets) and every recorded trained trial. With ``d_c = s_best − s_c`` the paired
difference per trajectory between the candidate with the best nominal mean and
candidate ``c``:

1. ``c`` stays in if ``mean(d_c) ≤ 2 · se(d_c)`` (nominal dynamics);
2. of those, the one with the best perturbed mean is the finalist.

The incumbent's episodes are kept beside the records as ``incumbent.json`` (made once
from the two ``evaluate`` reports by ``sweep --finalist``), so ``sweep --report``
rebuilds this reading in a fresh clone without running anything.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from trifinger_hrl.atomic import write_text_atomic
from trifinger_hrl.evaluation.dynamics import DYNAMICS
from trifinger_hrl.evaluation.stats import standard_error
from trifinger_hrl.experiments.sweep_plan import SweepError, SweepPlan
from trifinger_hrl.experiments.sweep_records import EvaluationRecord, TrialRecord

INCUMBENT_FILE = "incumbent.json"
INCUMBENT_FORMAT = 1


@dataclass(frozen=True)
class Incumbent:
    """The shipped ``default``'s episodes on the plan's evaluation sets."""

    policy: str  # its name, as ``evaluate --policy`` took it
    evaluations: tuple[EvaluationRecord, ...]

    def evaluation(self, dynamics: str) -> EvaluationRecord:
        return next(e for e in self.evaluations if e.dynamics == dynamics)


@dataclass(frozen=True)
class CandidateRow:
    name: str
    nominal_mean: float
    perturbed_mean: float
    behind_best: float  # mean of (best − this) on nominal dynamics, paired by trajectory
    behind_best_se: float  # its standard error (0 for the best itself)
    kept: bool  # step 1: behind_best ≤ 2 · behind_best_se


@dataclass(frozen=True)
class FinalistReading:
    incumbent: str
    best_nominal: str
    rows: list[CandidateRow]
    finalist: str

    @property
    def incumbent_stays(self) -> bool:
        """Step 2 chose the incumbent: it stays ``default`` and nothing more runs."""
        return self.finalist == self.incumbent


def incumbent_from_reports(reports: list[Path], plan: SweepPlan) -> Incumbent:
    """The incumbent from ``evaluate``'s ``report.json`` of each dynamics, checked to be
    the plan's evaluation: MuJoCo, its trajectory seeds, its episode length, one policy.

    Raises:
        SweepError: naming the report that does not fit.
    """
    seeds = tuple(range(plan.eval_seed, plan.eval_seed + plan.eval_n))
    evaluations, policies = {}, set()
    for path in map(Path, reports):
        try:
            report = json.loads(path.read_text())
            episodes = sorted(report["episodes"], key=lambda e: e["seed"])
            record = EvaluationRecord.of_episodes(
                report["dynamics"], report["policy"], episodes, report["wall_s"]
            )
            steps = {int(e["steps"]) for e in episodes}
            backend = report["backend"]
        except (OSError, ValueError, KeyError, TypeError) as err:
            raise SweepError(f"{path} is not an evaluate report: {err}") from None
        if backend != "mujoco" or record.trajectory_seeds != seeds or steps != {plan.eval_steps}:
            raise SweepError(
                f"{path} is not the plan's evaluation (MuJoCo, seeds {seeds[0]}–{seeds[-1]}, "
                f"{plan.eval_steps} steps)"
            )
        evaluations[record.dynamics] = record
        policies.add(record.policy)
    if sorted(evaluations) != sorted(DYNAMICS) or len(reports) != len(DYNAMICS):
        raise SweepError(f"give one report per dynamics ({', '.join(DYNAMICS)})")
    if len(policies) != 1:
        raise SweepError(f"the reports evaluate different policies: {', '.join(sorted(policies))}")
    return Incumbent(policies.pop(), tuple(evaluations[d] for d in DYNAMICS))


def write_incumbent(out_dir: Path, incumbent: Incumbent) -> Path:
    path = Path(out_dir) / INCUMBENT_FILE
    data = {"format": INCUMBENT_FORMAT, **asdict(incumbent)}
    write_text_atomic(path, json.dumps(data, indent=1) + "\n")
    return path


def read_incumbent(out_dir: Path) -> Incumbent | None:
    """``incumbent.json`` in ``out_dir``; None where there is none.

    Raises:
        SweepError: for a file that cannot be read back.
    """
    path = Path(out_dir) / INCUMBENT_FILE
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text())
        if data.pop("format") != INCUMBENT_FORMAT:
            raise ValueError(f"format is not {INCUMBENT_FORMAT}")
        evaluations = tuple(EvaluationRecord.from_dict(e) for e in data["evaluations"])
        return Incumbent(data["policy"], evaluations)
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise SweepError(f"damaged {path}: {err}") from None


def read_finalist(records: list[TrialRecord], incumbent: Incumbent) -> FinalistReading:
    """Steps 1 and 2 of the rule over the incumbent and the trained trials of ``records``."""
    candidates = {incumbent.policy: incumbent} | {r.name: r for r in records if r.seed is not None}
    nominal = {n: np.array(c.evaluation("nominal").scores) for n, c in candidates.items()}
    perturbed = {n: np.array(c.evaluation("perturbed").scores) for n, c in candidates.items()}
    best = max(nominal, key=lambda n: nominal[n].mean())
    rows = []
    for name in candidates:
        behind = nominal[best] - nominal[name]
        se = 0.0 if name == best else standard_error(behind)
        rows.append(
            CandidateRow(
                name=name,
                nominal_mean=float(nominal[name].mean()),
                perturbed_mean=float(perturbed[name].mean()),
                behind_best=float(behind.mean()),
                behind_best_se=se,
                kept=bool(behind.mean() <= 2.0 * se),
            )
        )
    finalist = max((r for r in rows if r.kept), key=lambda r: r.perturbed_mean).name
    return FinalistReading(incumbent.policy, best, rows, finalist)


def finalist_markdown(reading: FinalistReading) -> list[str]:
    """The reading as a section of ``sweep.md``."""
    lines = [
        "",
        "## `default` after the sweep: steps 1 and 2 of the rule (docs/decisions.md)",
        "",
        f"Candidates: `{reading.incumbent}` (the incumbent, on the same sets) and the "
        f"trained trials. Best nominal mean: {reading.best_nominal}. Step 1 keeps a "
        "candidate whose nominal mean is behind the best by at most 2 standard errors "
        "of the paired difference; step 2 takes the kept one with the best perturbed mean.",
        "",
        "| candidate | nominal mean | behind the best (paired) | kept | perturbed mean |",
        "|---|---:|---:|---|---:|",
    ]
    for r in sorted(reading.rows, key=lambda r: -r.perturbed_mean):
        lines.append(
            f"| {r.name} | {r.nominal_mean:.1f} | {r.behind_best:.1f} ± {r.behind_best_se:.1f} "
            f"| {'yes' if r.kept else 'no'} | {r.perturbed_mean:.1f} |"
        )
    outcome = (
        f"`{reading.incumbent}` stays `default`; nothing more runs."
        if reading.incumbent_stays
        else f"Finalist: {reading.finalist}. Step 3 checks it against `{reading.incumbent}` "
        "on trajectories that chose nothing."
    )
    return [*lines, "", outcome]
