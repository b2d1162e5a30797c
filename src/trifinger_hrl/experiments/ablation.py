"""The paper's ablation: TP, TP+CP and TP+CP+DR on the same trajectories.

Each variant runs the official protocol twice: with the simulator's nominal
dynamics (replay verified) and with ``PERTURBED_DYNAMICS`` (cube mass ×0.75–1.3,
cube friction ×0.6–1.0, 2 mm tracking noise; the same draw per trajectory for
every variant). Writes ``ablation.json``, ``ablation.md``, the bar chart
``ablation.png`` (paper reward and official score, mean ± std) and
``training_curves.png`` (from the ``*.episodes.csv`` shipped with each model).

The runs take about an hour on two cores, so a variant whose ``report.json``
already sits in the output folder, for the same policy, dynamics, trajectory
seeds, episode length and replay choice, is reused instead of run again: an
interrupted ablation resumes where it stopped.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from trifinger_hrl import robot
from trifinger_hrl.atomic import write_text_atomic
from trifinger_hrl.evaluation.dynamics import DYNAMICS
from trifinger_hrl.evaluation.evaluate import evaluate, replay_applies
from trifinger_hrl.evaluation.report import Summary, finished_episodes
from trifinger_hrl.parallel import local_workers, shared_session
from trifinger_hrl.planner.policies import resolve_policy_name
from trifinger_hrl.plots.ablation import plot_ablation
from trifinger_hrl.plots.training_curve import plot_training_curves
from trifinger_hrl.task import Trajectory
from trifinger_hrl.training.training_log import read_training_log


@dataclass(frozen=True)
class Variant:
    label: str  # the paper's name
    policy: str  # load_policy name
    training_log: Path | None  # episodes.csv of its training run


@dataclass(frozen=True)
class AblationRow:
    variant: str
    policy: str
    dynamics: str
    score: Summary
    paper_reward: Summary
    drops_per_episode: float
    replay_verified: bool | None
    training_paper_reward: Summary | None  # last 10 training episodes


def shipped_variants() -> list[Variant]:
    from trifinger_hrl.planner.learned import MODEL_DIR, SHIPPED_MODELS

    def log(name: str) -> Path:
        return MODEL_DIR / SHIPPED_MODELS[name].replace(".zip", ".episodes.csv")

    default = resolve_policy_name("default")  # a shipped TP+CP+DR planner (test_episode)

    return [
        Variant("TP", "heuristic", None),
        Variant("TP+CP", "sac-nodr", log("sac-nodr")),
        Variant("TP+CP+DR", default, log(default)),
    ]


def run_ablation(
    trajectories: list[tuple[int | None, Trajectory]],
    out_dir: Path,
    variants: list[Variant] | None = None,
    workers: int | None = None,
    replay: bool = True,
    n_steps: int | None = None,
    address: str | None = None,
) -> list[AblationRow]:
    variants = variants or shipped_variants()
    out_dir = Path(out_dir)
    steps = robot.EPISODE_STEPS if n_steps is None else n_steps
    rows = []
    # one Ray session for all six runs (it would otherwise start once per run)
    with shared_session(local_workers(workers, len(trajectories)), address):
        for variant in variants:
            training = None
            if variant.training_log is not None and variant.training_log.is_file():
                log = read_training_log(variant.training_log)
                training = Summary.of(list(log["paper_reward"][-10:]))
            for dynamics in DYNAMICS:
                folder = out_dir / f"{variant.label}_{dynamics}"
                episodes, verified = _run(
                    variant, dynamics, trajectories, folder, workers, replay, steps, address
                )
                rows.append(
                    AblationRow(
                        variant=variant.label,
                        policy=variant.policy,
                        dynamics=dynamics,
                        score=Summary.of([e["score"] for e in episodes]),
                        paper_reward=Summary.of([e["paper_reward"] for e in episodes]),
                        drops_per_episode=float(np.mean([e["drops"] for e in episodes])),
                        replay_verified=verified,
                        training_paper_reward=training,
                    )
                )
    write_ablation(rows, variants, out_dir)
    return rows


def _run(variant, dynamics, trajectories, folder, workers, replay, steps, address):
    """One variant's episodes (as dicts) on one dynamics, and whether all replays
    verified; an earlier identical run in ``folder`` is reused."""
    replayed = replay and replay_applies(dynamics, "pybullet")
    episodes = finished_episodes(folder, variant.policy, dynamics, trajectories, steps, replayed)
    if episodes is not None:
        print(f"== {variant.label}, {dynamics}: reusing {folder / 'report.json'}")
        return episodes, None if not replayed else all(e["replay_verified"] for e in episodes)
    print(f"== {variant.label} ({variant.policy}), {dynamics} dynamics", flush=True)
    report = evaluate(
        variant.policy, trajectories, folder, workers=workers, replay=replay,
        n_steps=steps, dynamics=dynamics, address=address,
    )  # fmt: skip
    return [asdict(e) for e in report.episodes], report.all_replays_verified


def ablation_markdown(rows: list[AblationRow]) -> str:
    lines = [
        "# Ablation: TP / TP+CP / TP+CP+DR",
        "",
        "| variant | dynamics | score mean | median | std | paper reward | drops / ep "
        "| replay | training paper reward (last 10 ep) |",
        "|---|---|---:|---:|---:|---:|---:|:---:|---:|",
    ]
    for r in rows:
        verified = {True: "verified", False: "REJECTED", None: "n/a"}[r.replay_verified]
        training = (
            "–"
            if r.training_paper_reward is None
            else f"{r.training_paper_reward.mean:.1f} ± {r.training_paper_reward.std:.1f}"
        )
        lines.append(
            f"| {r.variant} | {r.dynamics} | {r.score.mean:.0f} | {r.score.median:.0f} "
            f"| {r.score.std:.0f} | {r.paper_reward.mean:.1f} ± {r.paper_reward.std:.1f} "
            f"| {r.drops_per_episode:.1f} | {verified} | {training} |"
        )
    lines += [
        "",
        "Perturbed: cube mass ×0.75–1.3, cube friction ×0.6–1.0, 2 mm tracking noise; "
        "its replay is n/a because the official replay re-simulates nominal dynamics.",
    ]
    return "\n".join(lines) + "\n"


def write_ablation(rows: list[AblationRow], variants: list[Variant], out_dir: Path) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    write_text_atomic(
        out_dir / "ablation.json", json.dumps([asdict(r) for r in rows], indent=2) + "\n"
    )
    write_text_atomic(out_dir / "ablation.md", ablation_markdown(rows))
    plot_ablation(rows, DYNAMICS, out_dir / "ablation.png")
    logs = {
        v.label: v.training_log for v in variants if v.training_log and v.training_log.is_file()
    }
    if logs:
        plot_training_curves(logs, out_dir / "training_curves.png")
