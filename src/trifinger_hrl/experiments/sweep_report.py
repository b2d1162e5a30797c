"""The sweep's table, from its records alone: no training, no episode.

For each variant and dynamics, with ``scores[s, j]`` the score of training seed ``s``
on held-back trajectory ``j`` (every trial plays the same trajectories):

- each seed's mean over trajectories, with its 95 % bootstrap interval;
- the pooled mean over seeds and trajectories, its interval from the per-trajectory
  means ``m_j = mean_s scores[s, j]`` (trajectories resampled), and beside it the
  spread across seeds (the standard deviation of the seed means): training seeds are
  the unit of replication for a claim about training;
- paired differences, by trajectory: ``d_j = m_j(A) − m_j(B)`` for each variant against
  TP, TP+CP+DR against TP+CP and TP+CP+DR-map against TP+CP+DR, over all trajectories
  and on each of their two disjoint halves (a result must hold on both). An interval
  that holds 0 is a tie.

Intervals are ``scipy.stats.bootstrap``'s percentile intervals of the mean (10 000
resamples, a fixed seed), shown with the standard error ``σ/√n``.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from trifinger_hrl.atomic import write_text_atomic
from trifinger_hrl.evaluation.dynamics import DYNAMICS
from trifinger_hrl.experiments.sweep_default import (
    FinalistReading,
    finalist_markdown,
    read_finalist,
    read_incumbent,
)
from trifinger_hrl.experiments.sweep_plan import SweepPlan
from trifinger_hrl.experiments.sweep_records import (
    TrialRecord,
    read_plan,
    read_records,
    trial_name,
)
from trifinger_hrl.plots.sweep import plot_sweep

BOOTSTRAP_ROUNDS = 10_000
#: the paired comparisons of the table, (variant, against)
COMPARISONS = (
    ("TP+CP", "TP"),
    ("TP+CP+DR", "TP"),
    ("TP+CP+DR-map", "TP"),
    ("TP+CP+DR", "TP+CP"),
    ("TP+CP+DR-map", "TP+CP+DR"),
)


@dataclass(frozen=True)
class Interval:
    mean: float
    low: float  # 95 % bootstrap interval
    high: float
    standard_error: float

    @property
    def verdict(self) -> str:
        return "tie" if self.low <= 0.0 <= self.high else ("better" if self.low > 0 else "worse")


def mean_interval(values, seed: int = 0) -> Interval:
    """The mean of ``values`` with its 95 % percentile bootstrap interval."""
    from scipy.stats import bootstrap

    values = np.asarray(values, dtype=float)
    se = float(values.std(ddof=1) / np.sqrt(values.size)) if values.size > 1 else 0.0
    if np.ptp(values) == 0.0:  # every resample has the same mean
        return Interval(float(values[0]), float(values[0]), float(values[0]), 0.0)
    result = bootstrap(
        (values,), np.mean, n_resamples=BOOTSTRAP_ROUNDS, confidence_level=0.95,
        method="percentile", rng=np.random.default_rng(seed),
    )  # fmt: skip
    ci = result.confidence_interval
    return Interval(float(values.mean()), float(ci.low), float(ci.high), se)


@dataclass(frozen=True)
class VariantRow:
    variant: str
    dynamics: str
    seed_means: dict[str, Interval]  # training seed ("untrained" for TP) → its mean
    seed_spread: float  # standard deviation of the seed means (0 for one seed)
    pooled: Interval
    drops_per_episode: float


@dataclass(frozen=True)
class Comparison:
    variant: str
    against: str
    dynamics: str
    difference: Interval  # paired by trajectory, mean over seeds first; all trajectories
    halves: tuple[Interval, Interval]  # the same on each disjoint half of the trajectories


@dataclass(frozen=True)
class SweepReport:
    plan: SweepPlan
    code_commit: str
    command: str
    wall_s: float  # of the run that wrote it (0 for --report)
    recorded: list[str]  # trials whose records the table uses
    missing: list[str]  # trials with no usable record
    foreign: list[str] = field(default_factory=list)  # records of other code: left out
    rows: list[VariantRow] = field(default_factory=list)
    comparisons: list[Comparison] = field(default_factory=list)
    train_wall_s: dict[str, float] = field(default_factory=dict)  # trial → training [s]
    eval_wall_s: dict[str, float] = field(default_factory=dict)  # trial → evaluations [s]
    finalist: FinalistReading | None = None  # where ``incumbent.json`` is beside the records


def _scores(records: list[TrialRecord], dynamics: str) -> np.ndarray:
    return np.array([r.evaluation(dynamics).scores for r in records])


def variant_rows(records: list[TrialRecord]) -> list[VariantRow]:
    """One row per recorded variant and dynamics (statistics of the module docstring)."""
    rows = []
    for dynamics in DYNAMICS:
        for variant in dict.fromkeys(r.variant for r in records):
            trials = [r for r in records if r.variant == variant]
            scores = _scores(trials, dynamics)
            means = scores.mean(axis=1)
            rows.append(
                VariantRow(
                    variant=variant,
                    dynamics=dynamics,
                    seed_means={
                        "untrained" if r.seed is None else str(r.seed): mean_interval(s)
                        for r, s in zip(trials, scores, strict=True)
                    },
                    seed_spread=float(means.std(ddof=1)) if len(means) > 1 else 0.0,
                    pooled=mean_interval(scores.mean(axis=0)),
                    drops_per_episode=float(
                        np.mean([r.evaluation(dynamics).drops for r in trials])
                    ),
                )
            )
    return rows


def comparisons(records: list[TrialRecord]) -> list[Comparison]:
    """The table's paired differences, for the pairs whose variants are both recorded."""
    present = {r.variant for r in records}
    out = []
    for dynamics in DYNAMICS:
        for variant, against in COMPARISONS:
            if variant in present and against in present:
                a = _scores([r for r in records if r.variant == variant], dynamics)
                b = _scores([r for r in records if r.variant == against], dynamics)
                d = a.mean(axis=0) - b.mean(axis=0)
                first, second = np.array_split(d, 2)
                halves = (mean_interval(first), mean_interval(second))
                out.append(Comparison(variant, against, dynamics, mean_interval(d), halves))
    return out


def build_report(out_dir: Path, command: str, wall_s: float = 0.0) -> SweepReport:
    """The table of the sweep in ``out_dir``, from its plan and records."""
    plan, commit = read_plan(out_dir)
    records = read_records(out_dir, plan)
    incumbent = read_incumbent(out_dir)
    usable = [r for r in records.values() if r.code_commit == commit]
    names = [trial_name(v, s) for v, s in plan.trials()]
    recorded = [r.name for r in usable]
    foreign = [
        f"{r.name} (code {r.code_commit})" for r in records.values() if r.code_commit != commit
    ]
    return SweepReport(
        plan=plan,
        code_commit=commit,
        command=command,
        wall_s=wall_s,
        recorded=recorded,
        missing=[n for n in names if n not in recorded],
        foreign=foreign,
        rows=variant_rows(usable),
        comparisons=comparisons(usable),
        train_wall_s={r.name: r.train_wall_s for r in usable},
        eval_wall_s={r.name: sum(e.wall_s for e in r.evaluations) for r in usable},
        finalist=None if incumbent is None else read_finalist(usable, incumbent),
    )


def _interval(interval: Interval, sign: bool = False) -> str:
    f = "+.1f" if sign else ".1f"
    return (
        f"{interval.mean:{f}} ± {interval.standard_error:.1f} "
        f"[{interval.low:{f}}, {interval.high:{f}}]"
    )


def sweep_markdown(report: SweepReport) -> str:
    plan = report.plan
    core_h = (sum(report.train_wall_s.values()) + sum(report.eval_wall_s.values())) / 3600
    lines = [
        "# Sweep: variants × training seeds",
        "",
        f"`{report.command}`",
        "",
        f"Code: commit `{report.code_commit}`. Training: {plan.episodes} MuJoCo episodes "
        f"per trial ({plan.episode_s:g} s each, rounds of {plan.envs}), seeds "
        f"{', '.join(map(str, plan.seeds))}. Evaluation: {plan.eval_n} held-back "
        f"trajectories (seeds {plan.eval_seed}–{plan.eval_seed + plan.eval_n - 1}), "
        f"{plan.eval_steps} steps, MuJoCo, nominal and perturbed dynamics.",
        "",
        f"Recorded: {len(report.recorded)} of {len(report.recorded) + len(report.missing)} "
        f"trials ({', '.join(report.recorded) or 'none'}); their training and evaluation "
        f"took {core_h:.1f} core-hours. Missing: {', '.join(report.missing) or 'none'}.",
    ]
    if report.foreign:
        lines += [
            "",
            f"Left out, made by other code than the plan's: {', '.join(report.foreign)}.",
        ]
    lines += [
        "",
        "Mean ± standard error [95 % bootstrap interval] over trajectories; a difference "
        "whose interval holds 0 is a tie. Seed spread: the standard deviation of the "
        "training seeds' means.",
    ]
    for dynamics in DYNAMICS:
        lines += [
            "",
            f"## {dynamics.capitalize()} dynamics",
            "",
            "| variant | mean per training seed | seed spread | pooled | drops / ep |",
            "|---|---|---:|---:|---:|",
        ]
        for row in (r for r in report.rows if r.dynamics == dynamics):
            seeds = ", ".join(f"{s}: {m.mean:.0f}" for s, m in row.seed_means.items())
            lines.append(
                f"| {row.variant} | {seeds} | {row.seed_spread:.0f} | {_interval(row.pooled)} "
                f"| {row.drops_per_episode:.2f} |"
            )
        pairs = [c for c in report.comparisons if c.dynamics == dynamics]
        if pairs:
            n = plan.eval_n
            first = f"{plan.eval_seed}–{plan.eval_seed + (n + 1) // 2 - 1}"
            second = f"{plan.eval_seed + (n + 1) // 2}–{plan.eval_seed + n - 1}"
            lines += [
                "",
                f"| paired by trajectory | all {n} | verdict | {first} | {second} |",
                "|---|---:|---|---:|---:|",
            ]
            lines += [
                f"| {c.variant} − {c.against} | {_interval(c.difference, sign=True)} "
                f"| {c.difference.verdict} | {_interval(c.halves[0], sign=True)} "
                f"| {_interval(c.halves[1], sign=True)} |"
                for c in pairs
            ]
    if report.finalist is not None:
        lines += finalist_markdown(report.finalist)
    return "\n".join(lines) + "\n"


def write_report(report: SweepReport, out_dir: Path) -> None:
    """``sweep.md``, ``sweep.json`` and, where any trial is recorded, ``sweep.png``."""
    write_text_atomic(out_dir / "sweep.json", json.dumps(asdict(report), indent=1) + "\n")
    write_text_atomic(out_dir / "sweep.md", sweep_markdown(report))
    if report.rows:
        plot_sweep(report, DYNAMICS, out_dir / "sweep.png")
