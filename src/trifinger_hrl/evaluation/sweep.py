"""``trifinger-hrl sweep``: the paper's variants × training seeds, each trained on MuJoCo
and evaluated on held-back trajectories, with bootstrap confidence intervals.

A *trial* is one variant trained with one seed (``train --backend mujoco``: batched,
resumable), then evaluated on the sweep's held-back trajectories, seeds
``eval_seed, eval_seed + 1, …``, with nominal and with perturbed dynamics (MuJoCo,
batched). TP (fixed contacts) has nothing to train; it is evaluated once. The trials
run as Ray tasks, one CPU each (``parallel``), each writing its output to its folder's
``trial.log``. An interrupted sweep resumes: a trial's training continues from its
checkpoint, and a finished evaluation is read back.

The statistics, per variant and dynamics, from ``scores[trial, trajectory]``:

- the pooled mean over trials and trajectories, with a 95 % interval from a two-level
  bootstrap (training seeds drawn with replacement, then trajectories): it covers both
  the spread between training runs and that between trajectories;
- the paired difference against TP, ``scores[trial, j] − TP[j]`` on the same
  trajectory ``j``, with the same bootstrap. An interval that holds 0 is a tie.
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from contextlib import contextmanager, redirect_stderr, redirect_stdout
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from trifinger_hrl.atomic import write_text_atomic
from trifinger_hrl.evaluation.evaluate import DYNAMICS, evaluate, seeded_trajectories
from trifinger_hrl.evaluation.report import finished_episodes
from trifinger_hrl.evaluation.sweep_plan import VARIANTS, SweepError, SweepPlan, SweepVariant
from trifinger_hrl.parallel import local_workers, run_tasks

BOOTSTRAP_ROUNDS = 10_000


@dataclass(frozen=True)
class TrialResult:
    variant: str
    seed: int | None
    scores: dict[str, tuple[float, ...]]  # dynamics → score per held-back trajectory
    drops: dict[str, tuple[int, ...]]  # dynamics → drops per trajectory
    train_wall_s: float  # this session's training time (0 when it was done before)


@dataclass(frozen=True)
class Interval:
    mean: float
    low: float  # 95 % bootstrap interval
    high: float

    @property
    def verdict(self) -> str:
        return "tie" if self.low <= 0.0 <= self.high else ("better" if self.low > 0 else "worse")


@dataclass(frozen=True)
class VariantRow:
    variant: str
    dynamics: str
    seed_means: dict[str, float]  # training seed → mean score
    pooled: Interval
    drops_per_episode: float
    against_tp: Interval | None  # None for TP itself


@dataclass(frozen=True)
class SweepReport:
    plan: SweepPlan
    command: str
    wall_s: float
    trials: list[TrialResult] = field(default_factory=list)
    rows: list[VariantRow] = field(default_factory=list)


def trial_name(variant: str, seed: int | None) -> str:
    return variant if seed is None else f"{variant}_seed{seed}"


def bootstrap_interval(scores: np.ndarray, seed: int = 0) -> Interval:
    """Mean of ``scores[trial, trajectory]`` and its 95 % two-level bootstrap interval."""
    scores = np.asarray(scores, dtype=float)
    trials, trajectories = scores.shape
    rng = np.random.default_rng(seed)
    rows = rng.integers(0, trials, (BOOTSTRAP_ROUNDS, trials))
    columns = rng.integers(0, trajectories, (BOOTSTRAP_ROUNDS, trajectories))
    means = scores[rows[:, :, None], columns[:, None, :]].mean(axis=(1, 2))
    low, high = np.percentile(means, [2.5, 97.5])
    return Interval(float(scores.mean()), float(low), float(high))


@contextmanager
def _output_to(log_path: Path) -> Iterator[None]:
    """A trial's own output (training's and the evaluations' progress bars, warnings)
    into its log file: the sweep has one bar for all trials."""
    log_path.parent.mkdir(parents=True, exist_ok=True)
    with log_path.open("a") as log, redirect_stderr(log), redirect_stdout(log):
        yield


def run_trial(plan: SweepPlan, variant: str, seed: int | None, out_dir: str) -> TrialResult:
    """Train (or resume) one trial and evaluate it; one Ray task."""
    folder = Path(out_dir) / trial_name(variant, seed)
    with _output_to(folder / "trial.log"):
        policy, train_wall_s = _trained_policy(plan, VARIANTS[variant], seed, folder)
        trajectories = seeded_trajectories(plan.eval_n, plan.eval_seed)
        scores, drops = {}, {}
        for dynamics in DYNAMICS:
            episodes = finished_episodes(
                folder / f"eval_{dynamics}", policy, dynamics, trajectories, plan.eval_steps,
                replayed=False, backend="mujoco",
            )  # fmt: skip
            if episodes is None:
                report = evaluate(
                    policy, trajectories, folder / f"eval_{dynamics}", workers=1,
                    replay=False, n_steps=plan.eval_steps, progress=False,
                    dynamics=dynamics, backend="mujoco",
                )  # fmt: skip
                episodes = [asdict(e) for e in report.episodes]
            scores[dynamics] = tuple(float(e["score"]) for e in episodes)
            drops[dynamics] = tuple(int(e["drops"]) for e in episodes)
    return TrialResult(variant, seed, scores, drops, train_wall_s)


def _trained_policy(plan: SweepPlan, variant: SweepVariant, seed, folder: Path):
    """The trial's policy name (training it first, or on, where needed) and the
    training time of this call [s]."""
    if variant.dr is None:
        return "heuristic", 0.0
    from trifinger_hrl.planner.train import train
    from trifinger_hrl.planner.train_options import TrainOptions

    run = folder / "train"
    state_file = run / "checkpoint" / "state.json"
    done = state_file.is_file() and json.loads(state_file.read_text())["episodes"] >= plan.episodes
    start = time.perf_counter()
    if not done:
        options = TrainOptions(
            out=run, dr=variant.dr, dr_ranges=variant.dr_ranges, backend="mujoco",
            episodes=plan.episodes, envs=min(plan.envs, plan.episodes), workers=1,
            resume=state_file.is_file(), seed=seed, episode_s=plan.episode_s,
            gradient_steps=plan.gradient_steps, learning_starts=plan.learning_starts,
            batch_size=plan.batch_size,
        )  # fmt: skip
        train(options)
    return f"sac:{run / 'best_model.zip'}", time.perf_counter() - start


def run_sweep(
    plan: SweepPlan,
    out_dir: str | Path,
    command: str,
    workers: int | None = None,
    address: str | None = None,
    progress: bool = True,
) -> SweepReport:
    """Every trial of ``plan`` (as Ray tasks), then the table, ``sweep.json`` and the plot."""
    out_dir = Path(out_dir)
    _claim(out_dir, plan)
    trials = plan.trials()
    workers = local_workers(workers, len(trials))
    start = time.perf_counter()
    results: list[TrialResult] = []
    calls = [(plan, variant, seed, str(out_dir)) for variant, seed in trials]
    bar = tqdm(total=len(calls), unit="trial", disable=not progress)
    for _, result in run_tasks(run_trial, calls, workers, address):
        results.append(result)
        bar.update(1)
        bar.set_postfix(last=trial_name(result.variant, result.seed))
    bar.close()
    order = {trial: i for i, trial in enumerate(trials)}
    results.sort(key=lambda r: order[(r.variant, r.seed)])
    report = SweepReport(plan, command, time.perf_counter() - start, results, sweep_rows(results))
    write_sweep(report, out_dir)
    return report


def _claim(out_dir: Path, plan: SweepPlan) -> None:
    """Write ``plan.json``, or check that the folder's sweep has the same plan."""
    path = out_dir / "plan.json"
    text = json.dumps(asdict(plan), indent=1)
    if path.is_file() and json.loads(path.read_text()) != json.loads(text):
        raise SweepError(
            f"{out_dir} holds a sweep with another plan ({path}); "
            "rerun it with the same options to resume, or choose another --out"
        )
    out_dir.mkdir(parents=True, exist_ok=True)
    write_text_atomic(path, text)


def sweep_rows(results: list[TrialResult]) -> list[VariantRow]:
    """The statistics of the module docstring, one row per variant and dynamics."""
    rows = []
    baseline = next(r for r in results if r.variant == "TP")
    for dynamics in DYNAMICS:
        tp = np.array(baseline.scores[dynamics])
        for variant in dict.fromkeys(r.variant for r in results):
            trials = [r for r in results if r.variant == variant]
            scores = np.array([r.scores[dynamics] for r in trials])
            rows.append(
                VariantRow(
                    variant=variant,
                    dynamics=dynamics,
                    seed_means={
                        "untrained" if r.seed is None else str(r.seed): float(
                            np.mean(r.scores[dynamics])
                        )
                        for r in trials
                    },
                    pooled=bootstrap_interval(scores),
                    drops_per_episode=float(np.mean([r.drops[dynamics] for r in trials])),
                    against_tp=None if variant == "TP" else bootstrap_interval(scores - tp),
                )
            )
    return rows


def sweep_markdown(report: SweepReport) -> str:
    plan = report.plan
    lines = [
        "# Sweep: variants × training seeds",
        "",
        f"`{report.command}`",
        "",
        f"Training: {plan.episodes} MuJoCo episodes per trial ({plan.episode_s:g} s each, "
        f"rounds of {plan.envs}), seeds {', '.join(map(str, plan.seeds))}. Evaluation: "
        f"{plan.eval_n} held-back trajectories (seeds {plan.eval_seed}–"
        f"{plan.eval_seed + plan.eval_n - 1}), {plan.eval_steps} steps, MuJoCo, nominal "
        f"and perturbed dynamics. Wall time of this run: {report.wall_s:.0f} s.",
        "",
        "Intervals are 95 % two-level bootstrap intervals (training seeds, then "
        "trajectories); a difference whose interval holds 0 is a tie.",
    ]
    for dynamics in DYNAMICS:
        lines += [
            "",
            f"## {dynamics.capitalize()} dynamics",
            "",
            "| variant | mean per training seed | pooled mean [95 % CI] | drops / ep "
            "| against TP [95 % CI] |",
            "|---|---|---:|---:|---:|",
        ]
        for row in (r for r in report.rows if r.dynamics == dynamics):
            seeds = ", ".join(f"{s}: {m:.0f}" for s, m in row.seed_means.items())
            against = "" if row.against_tp is None else _interval(row.against_tp, sign=True)
            if row.against_tp is not None:
                against += f", {row.against_tp.verdict}"
            lines.append(
                f"| {row.variant} | {seeds} | {_interval(row.pooled)} | "
                f"{row.drops_per_episode:.2f} | {against} |"
            )
    return "\n".join(lines) + "\n"


def _interval(interval: Interval, sign: bool = False) -> str:
    f = "+.1f" if sign else ".1f"
    return f"{interval.mean:{f}} [{interval.low:{f}}, {interval.high:{f}}]"


def write_sweep(report: SweepReport, out_dir: Path) -> None:
    write_text_atomic(out_dir / "sweep.json", json.dumps(asdict(report), indent=1))
    write_text_atomic(out_dir / "sweep.md", sweep_markdown(report))
    plot_sweep(report, out_dir / "sweep.png")


def plot_sweep(report: SweepReport, path: Path) -> Path:
    """Per dynamics: each training seed's mean (dots) and the pooled mean with its
    interval (bar), per variant."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(DYNAMICS), figsize=(5 * len(DYNAMICS), 4), sharey=True)
    for ax, dynamics in zip(axes, DYNAMICS, strict=True):
        rows = [r for r in report.rows if r.dynamics == dynamics]
        for x, row in enumerate(rows):
            p = row.pooled
            ax.bar(x, p.mean, color="tab:blue", alpha=0.35)
            ax.errorbar(x, p.mean, yerr=[[p.mean - p.low], [p.high - p.mean]], color="k",
                        capsize=6)  # fmt: skip
            ax.plot([x] * len(row.seed_means), list(row.seed_means.values()), "o", color="k")
        ax.set_xticks(range(len(rows)), [r.variant for r in rows])
        ax.set_title(f"{dynamics} dynamics")
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylabel("official score (higher is better)")
    fig.suptitle("pooled mean with 95 % bootstrap interval; dots: one per training seed")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
