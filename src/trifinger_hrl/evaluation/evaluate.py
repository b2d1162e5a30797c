"""The official protocol over many trajectories, in parallel (Ray tasks).

Each worker runs one 120 000-step episode, stores the platform's action log,
draws the tracking plot and, unless skipped, re-scores the log with the official
``replay_action_log``. ``run_jobs`` hands them to Ray (``parallel``); ``evaluate``, the
ablation and the robustness grid (``robustness.py``) all feed it ``EpisodeJob``s.
"""

from __future__ import annotations

import gc
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

from tqdm import tqdm

from trifinger_hrl import robot
from trifinger_hrl.control.finger_chain import ClosedFormKinematics
from trifinger_hrl.evaluation.analysis import cost_breakdown, segment_records
from trifinger_hrl.evaluation.dynamics import check_dynamics, episode_dynamics
from trifinger_hrl.evaluation.recovery import recovery_stats
from trifinger_hrl.evaluation.replay import replay_log
from trifinger_hrl.evaluation.report import EpisodeReport, EvaluationReport, Summary
from trifinger_hrl.parallel import check_cluster, local_workers, run_tasks
from trifinger_hrl.planner.policies import (
    batchable,
    load_policy,
    policy_config,
    resolve_policy_name,
    simulation_safety,
)
from trifinger_hrl.platform.factory import check_backend, make_platform
from trifinger_hrl.platform.mujoco_batch import BatchedMujocoPlatform
from trifinger_hrl.platform.randomized import DynamicsSample
from trifinger_hrl.plots.tracking import plot_tracking
from trifinger_hrl.provenance import code_commit
from trifinger_hrl.runtime.batch import run_batch
from trifinger_hrl.runtime.episode import run_episode
from trifinger_hrl.task import Trajectory, paper_reward, parse_trajectory_json, sample_trajectory


@dataclass(frozen=True)
class EpisodeJob:
    """One episode for a worker; ``dynamics`` is a name of ``DYNAMICS``, a ranges file or an
    explicit draw."""

    index: int
    seed: int | None
    trajectory_json: str
    policy: str
    out_dir: str
    replay: bool
    n_steps: int = robot.EPISODE_STEPS
    settings: tuple[str, ...] = ()
    dynamics: str | DynamicsSample = "nominal"
    backend: str = "pybullet"
    keep_action_log: bool = True  # False: no action_log_XX.p (the report's action_log is "")


def replay_applies(dynamics: str, backend: str) -> bool:
    """The official replay re-simulates nominal PyBullet, so it checks only those runs."""
    return dynamics == "nominal" and backend == "pybullet"


def make_episode_platform(
    dynamics: str | DynamicsSample,
    seed: int | None,
    backend: str = "pybullet",
    keep_action_log: bool = True,
):
    """The backend's simulator, one with ``PERTURBED_DYNAMICS`` drawn from ``seed``
    (``episode_dynamics``), or one with the given ``DynamicsSample``.

    The ``"perturbed"`` draw depends on the trajectory seed only, so every policy (and
    backend) meets the same perturbation on the same trajectory. ``keep_action_log``
    only matters for a MuJoCo platform with a ``DynamicsSample`` (PyBullet always logs).
    """
    check_backend(backend, simulators_only=True)
    if isinstance(dynamics, DynamicsSample):
        return make_platform(backend, dynamics, keep_action_log=keep_action_log)
    return make_platform(backend, episode_dynamics(dynamics, seed))


def run_job(job: EpisodeJob) -> EpisodeReport:
    """One episode, its log, its plot and its replay (one Ray task)."""
    trajectory = parse_trajectory_json(job.trajectory_json)
    log_path = Path(job.out_dir) / f"action_log_{job.index:02d}.p"
    platform = make_episode_platform(job.dynamics, job.seed, job.backend, job.keep_action_log)
    result = run_episode(
        load_policy(job.policy, job.settings),
        trajectory,
        platform,
        job.n_steps,
        safety_config=simulation_safety(job.settings),
    )
    if job.keep_action_log:
        platform.store_action_log(str(log_path))
    del platform  # its action log holds ~1 GB; free it before the replay loads the file
    gc.collect()
    replay = replay_log(log_path, trajectory) if job.replay else None
    return _report(job, trajectory, result, replay, job.keep_action_log)


def run_batch_job(jobs: tuple[EpisodeJob, ...]) -> list[EpisodeReport]:
    """MuJoCo episodes of one policy in lockstep (``run_batch``), in one Ray task.

    The batched platform keeps no action log (the official replay re-simulates on
    PyBullet, so it could not check one anyway).
    """
    first = jobs[0]
    trajectories = [parse_trajectory_json(job.trajectory_json) for job in jobs]
    samples = [
        job.dynamics
        if isinstance(job.dynamics, DynamicsSample)
        else episode_dynamics(job.dynamics, job.seed)
        for job in jobs
    ]
    policy = load_policy(
        first.policy, first.settings, n=len(jobs), kinematics=ClosedFormKinematics()
    )
    results = run_batch(
        policy,
        trajectories,
        BatchedMujocoPlatform(samples),
        first.n_steps,
        safety_config=simulation_safety(first.settings),
    )
    return [
        _report(job, trajectory, result, None, action_log=False)
        for job, trajectory, result in zip(jobs, trajectories, results, strict=True)
    ]


def _report(job: EpisodeJob, trajectory, result, replay, action_log: bool) -> EpisodeReport:
    """The episode's report, with its tracking plot written beside it."""
    plot_path = Path(job.out_dir) / f"episode_{job.index:02d}.png"
    plot_tracking(result.trace, plot_path, title=f"{job.policy}, episode {job.index}")
    recovery = recovery_stats(result.phase_changes, result.steps * robot.CONTROL_DT_S)
    return EpisodeReport(
        index=job.index,
        seed=job.seed,
        score=result.score,
        steps=result.steps,
        paper_reward=paper_reward(result.trace.goal_world_m, result.trace.cube_pos_world_m),
        replay_verified=None if replay is None else replay.verified,
        replay_score=None if replay is None else replay.score,
        replay_message="" if replay is None else replay.message,
        wall_s=result.wall_s,
        replay_wall_s=0.0 if replay is None else replay.wall_s,
        commands_over_limits=result.commands_over_limits,
        drops=result.drops,
        cost=cost_breakdown(result.trace, trajectory),
        action_log=f"action_log_{job.index:02d}.p" if action_log else "",
        plot=plot_path.name,
        segments=segment_records(result.trace, trajectory, recovery.drop_s),
        recovery=recovery,
        saturated_fraction_per_finger=result.saturated_fraction_per_finger,
        clipped_fraction_per_finger=result.clipped_fraction_per_finger,
    )


#: the most MuJoCo episodes one worker runs in lockstep
MAX_BATCH = 64


def batches(jobs: Sequence[EpisodeJob], workers: int) -> list[tuple[EpisodeJob, ...]]:
    """The batched MuJoCo jobs of ``jobs`` in lockstep groups: same policy, settings and
    length, at most ``MAX_BATCH`` and at least ``workers`` groups where there are enough."""
    groups: dict[tuple, list[EpisodeJob]] = {}
    for job in jobs:
        if job.backend == "mujoco" and not job.replay and batchable(job.policy):
            groups.setdefault((job.policy, job.settings, job.n_steps), []).append(job)
    chunks = []
    for group in groups.values():
        size = min(MAX_BATCH, -(-len(group) // max(1, workers)))
        chunks += [tuple(group[i : i + size]) for i in range(0, len(group), size)]
    return chunks


def run_jobs(
    jobs: Sequence[EpisodeJob],
    workers: int,
    progress: bool = True,
    done_before: int = 0,
    address: str | None = None,
) -> Iterator[tuple[EpisodeJob, EpisodeReport]]:
    """Run ``jobs`` as Ray tasks (``parallel.run_tasks``: ``workers`` local CPUs, or the
    cluster at ``address``); yield ``(job, report)`` as each ends.

    MuJoCo episodes run in lockstep batches (``batches``), one batch per task; the
    others one per task. The progress bar counts ``done_before`` episodes (finished
    earlier) as done. On an exception (Ctrl-C included) every task stops at once.
    """
    if not jobs:
        return
    check_cluster(address)
    grouped = batches(jobs, workers)
    in_batches = {id(job) for chunk in grouped for job in chunk}
    tasks = [(chunk, True) for chunk in grouped]
    tasks += [((job,), False) for job in jobs if id(job) not in in_batches]
    bar = tqdm(
        total=done_before + len(jobs), initial=done_before, unit="episode", disable=not progress
    )
    for i, reports in run_tasks(_run_task, tasks, workers, address):
        bar.update(len(reports))
        bar.set_postfix(last_score=f"{reports[-1].score:.0f}")
        yield from zip(tasks[i][0], reports, strict=True)
    bar.close()


def _run_task(jobs: tuple[EpisodeJob, ...], batched: bool) -> list[EpisodeReport]:
    """One task: a lockstep batch of jobs, or a single job."""
    return run_batch_job(jobs) if batched else [run_job(jobs[0])]


def seeded_trajectories(n: int, seed: int) -> list[tuple[int, Trajectory]]:
    """``n`` official random trajectories with seeds ``seed, seed + 1, …``."""
    return [(seed + i, sample_trajectory(seed + i)) for i in range(n)]


def evaluate(
    policy: str,
    trajectories: list[tuple[int | None, Trajectory]],
    out_dir: str | Path,
    workers: int | None = None,
    replay: bool = True,
    n_steps: int = robot.EPISODE_STEPS,
    progress: bool = True,
    settings: tuple[str, ...] = (),
    dynamics: str = "nominal",
    backend: str = "pybullet",
    address: str | None = None,
) -> EvaluationReport:
    """Run every trajectory, write ``report.json``/``report.md`` and return the report.

    ``dynamics="perturbed"`` and ``backend="mujoco"`` skip the replay: the official
    replay re-simulates on PyBullet with nominal dynamics, so it cannot reproduce
    those runs. ``address``: a Ray cluster to run on (``parallel``).
    """
    check_dynamics(dynamics)
    check_backend(backend, simulators_only=True)
    replay = replay and replay_applies(dynamics, backend)
    load_policy(policy, settings)  # fail fast on bad input, before any process starts
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    workers = local_workers(workers, len(trajectories))
    jobs = [
        EpisodeJob(
            i,
            seed,
            traj.to_json(),
            policy,
            str(out_dir),
            replay,
            n_steps,
            settings,
            dynamics,
            backend,
        )
        for i, (seed, traj) in enumerate(trajectories)
    ]
    start = time.perf_counter()
    reports = [report for _, report in run_jobs(jobs, workers, progress, address=address)]
    reports.sort(key=lambda r: r.index)
    verified = None if not replay else all(r.replay_verified for r in reports)
    name = (
        policy
        if policy == resolve_policy_name(policy)
        else f"{policy} ({resolve_policy_name(policy)})"
    )
    evaluation = EvaluationReport(
        policy=" ".join([name, *settings]),
        dynamics=dynamics,
        backend=backend,
        workers=workers,
        wall_s=time.perf_counter() - start,
        summary=Summary.of([r.score for r in reports]),
        all_replays_verified=verified,
        episodes=reports,
        config=policy_config(policy, settings).as_dict(),
        code_commit=code_commit(),
    )
    evaluation.write(out_dir)
    return evaluation
