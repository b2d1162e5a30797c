"""``trifinger-hrl sweep``: the paper's variants × training seeds, each trained on MuJoCo
and evaluated on held-back trajectories, kept as records that outlive the machine.

A *trial* is one variant trained with one seed (``train --backend mujoco``: batched,
resumable), then evaluated on the plan's held-back trajectories, seeds ``eval_seed,
eval_seed + 1, …``, with nominal and with perturbed dynamics (MuJoCo, batched). TP
(fixed contacts) has nothing to train; it is evaluated once.

Each finished trial becomes a small record in the output folder (``sweep_records``:
settings, the code's commit, the trained planner's ``.npz``, per-episode scores, drops
and wall times), committed to git at once with ``commit=True``. A sweep run again
with the same output folder runs only the trials that have no record; a trial in
progress resumes from its checkpoint in the work folder, where everything else of a
trial lives (checkpoints, logs, evaluation reports). Every trial of a plan runs on the
code of one commit, the one in ``plan.json``. The table comes from the records alone
(``sweep_report``).
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from contextlib import contextmanager, redirect_stderr, redirect_stdout
from dataclasses import asdict
from pathlib import Path

from tqdm import tqdm

from trifinger_hrl.evaluation.dynamics import DYNAMICS
from trifinger_hrl.evaluation.evaluate import evaluate, seeded_trajectories
from trifinger_hrl.evaluation.report import finished_episodes
from trifinger_hrl.experiments.sweep_plan import VARIANTS, SweepError, SweepPlan
from trifinger_hrl.experiments.sweep_records import (
    PLAN_FILE,
    EvaluationRecord,
    TrialRecord,
    claim_plan,
    commit_paths,
    file_sha256,
    plan_fields,
    read_records,
    trial_name,
    write_record,
)
from trifinger_hrl.experiments.sweep_report import SweepReport, build_report, write_report
from trifinger_hrl.parallel import local_workers, run_tasks
from trifinger_hrl.provenance import code_commit


@contextmanager
def _output_to(log_path: Path) -> Iterator[None]:
    """A trial's own output (training's and the evaluations' progress bars, warnings)
    into its log file: the sweep has one bar for all trials."""
    log_path.parent.mkdir(parents=True, exist_ok=True)
    with log_path.open("a") as log, redirect_stderr(log), redirect_stdout(log):
        yield


def run_trial(
    plan: SweepPlan, variant: str, seed: int | None, out_dir: str, work_dir: str, commit: str
) -> TrialRecord:
    """Train (or resume) one trial, evaluate it and write its record; one Ray task."""
    work = Path(work_dir) / trial_name(variant, seed)
    with _output_to(work / "trial.log"):
        training, train_wall_s, planner = _train(plan, variant, seed, work)
        policy = "heuristic" if planner is None else f"sac:{planner}"
        trajectories = seeded_trajectories(plan.eval_n, plan.eval_seed)
        evaluations = tuple(
            _evaluation(plan, policy, dynamics, trajectories, work / f"eval_{dynamics}")
            for dynamics in DYNAMICS
        )
    record = TrialRecord(
        variant=variant,
        seed=seed,
        code_commit=commit,
        plan=plan_fields(plan),
        training=training,
        train_wall_s=train_wall_s,
        planner_sha256=None if planner is None else file_sha256(planner),
        evaluations=evaluations,
    )
    write_record(Path(out_dir), record, planner)
    return record


def _evaluation(plan, policy, dynamics, trajectories, folder: Path) -> EvaluationRecord:
    """The trial's episodes on one dynamics (read back where an earlier run finished)."""
    episodes = finished_episodes(
        folder, policy, dynamics, trajectories, plan.eval_steps, replayed=False,
        backend="mujoco",
    )  # fmt: skip
    if episodes is None:
        report = evaluate(
            policy, trajectories, folder, workers=1, replay=False, n_steps=plan.eval_steps,
            progress=False, dynamics=dynamics, backend="mujoco",
        )  # fmt: skip
        episodes = [asdict(e) for e in report.episodes]
        wall_s = report.wall_s
    else:
        wall_s = json.loads((folder / "report.json").read_text())["wall_s"]
    return EvaluationRecord.of_episodes(dynamics, policy.split(":")[0], episodes, wall_s)


def _train(plan: SweepPlan, variant: str, seed: int | None, work: Path):
    """The trial's training settings, training wall time [s] and planner ``.npz`` (after
    training it, or on, where needed); ``(None, 0.0, None)`` for TP."""
    spec = VARIANTS[variant]
    if spec.dr is None:
        return None, 0.0, None
    from trifinger_hrl.platform.randomized import RANDOMIZATIONS
    from trifinger_hrl.training.train import train
    from trifinger_hrl.training.train_options import TrainOptions

    run = work / "train"
    state_file = run / "checkpoint" / "state.json"
    done = state_file.is_file() and json.loads(state_file.read_text())["episodes"] >= plan.episodes
    options = TrainOptions(
        out=run, dr=spec.dr, dr_ranges=spec.dr_ranges, backend="mujoco",
        episodes=plan.episodes, envs=min(plan.envs, plan.episodes), workers=1,
        resume=state_file.is_file(), seed=seed, episode_s=plan.episode_s,
        gradient_steps=plan.gradient_steps, learning_starts=plan.learning_starts,
        batch_size=plan.batch_size,
    )  # fmt: skip
    if not done:
        train(options)
    settings = json.loads(json.dumps(asdict(options), default=str))
    settings.pop("resume")
    settings["randomization"] = asdict(RANDOMIZATIONS[spec.dr_ranges]) if spec.dr else None
    wall_s = float(json.loads(state_file.read_text())["wall_s"])
    return settings, wall_s, run / "best_model.npz"


def run_sweep(
    plan: SweepPlan,
    out_dir: str | Path,
    command: str,
    work_dir: str | Path | None = None,
    workers: int | None = None,
    address: str | None = None,
    progress: bool = True,
    commit: bool = False,
) -> SweepReport:
    """Every trial of ``plan`` that has no record yet (as Ray tasks), then the table.

    ``work_dir``: where trials keep their checkpoints and logs (default: ``runs/sweep/``
    and the output folder's name). ``commit``: commit each record (and the plan) to the
    git repository holding ``out_dir`` as soon as it is written.
    """
    out_dir = Path(out_dir)
    work_dir = Path(work_dir) if work_dir is not None else Path("runs/sweep") / out_dir.name
    code = code_commit()
    if code is None:
        raise SweepError("the sweep records its code's commit: run it from a git checkout")
    claim_plan(out_dir, plan, code)
    if commit:
        commit_paths([out_dir / PLAN_FILE], f"results: sweep {out_dir.name}: the plan")
    recorded = read_records(out_dir, plan)
    foreign = [r for r in recorded.values() if r.code_commit != code]
    if foreign:
        raise SweepError(
            f"sweep record {out_dir / foreign[0].name} was made by the code of "
            f"{foreign[0].code_commit}, the plan runs on {code}; remove it to run that trial"
        )
    missing = [t for t in plan.trials() if t not in recorded]
    start = time.perf_counter()
    calls = [(plan, v, s, str(out_dir), str(work_dir), code) for v, s in missing]
    bar = tqdm(total=len(plan.trials()), initial=len(recorded), unit="trial",
               disable=not progress)  # fmt: skip
    if calls:
        for _, record in run_tasks(run_trial, calls, local_workers(workers, len(calls)), address):
            if commit:
                commit_paths(
                    [out_dir / record.name], f"results: sweep {out_dir.name}: {record.name}"
                )
            bar.update(1)
            bar.set_postfix(last=record.name)
    bar.close()
    report = build_report(out_dir, command, time.perf_counter() - start)
    write_report(report, out_dir)
    return report
