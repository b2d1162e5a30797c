"""``trifinger-hrl``: demo, evaluate, robustness, arena-map, drops, ablation, sweep, capacity,
regrasp-table, train, export-actor, replay, run, plot-log, bench, calibrate, figures.

Bad input (a trajectory, a policy name, a path) gets one line on stderr and exit
code 2, before any episode starts or any file is written.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time
from pathlib import Path

from trifinger_hrl import robot
from trifinger_hrl.errors import TrifingerHrlError
from trifinger_hrl.evaluation.sweep_plan import SweepPlan
from trifinger_hrl.extras import missing_extra_message
from trifinger_hrl.planner.policies import known_policies, load_policy
from trifinger_hrl.planner.train_options import TrainOptions
from trifinger_hrl.platform.factory import (
    BACKENDS,
    SIMULATORS,
    check_backend,
)
from trifinger_hrl.platform.safety import SIMULATION_SAFETY, SafetyConfig
from trifinger_hrl.task import load_trajectory, load_trajectory_set

EXIT_BAD_INPUT = 2
EXIT_MISSING_EXTRA = 3

#: ``sweep`` flags that take comma-separated lists
_LIST_FLAGS = ("variants", "seeds")


class CliInputError(TrifingerHrlError, ValueError):
    """A command-line argument that cannot be used."""


def _check_steps(args: argparse.Namespace) -> None:
    if not 1 <= args.steps <= robot.EPISODE_STEPS:
        raise CliInputError(f"--steps must be in [1, {robot.EPISODE_STEPS}], got {args.steps}")


def cmd_demo(args: argparse.Namespace) -> int:
    from trifinger_hrl.evaluation.plots import plot_tracking
    from trifinger_hrl.evaluation.video import VideoRecorder
    from trifinger_hrl.platform.factory import make_platform
    from trifinger_hrl.runtime.episode import run_episode
    from trifinger_hrl.task import sample_trajectory

    _check_steps(args)
    policy = load_policy(args.policy)
    trajectory = sample_trajectory(args.seed)
    out = Path(args.out)
    recorder = None if args.no_video else VideoRecorder(trajectory)
    print(f"demo: policy '{args.policy}', trajectory seed {args.seed}, {args.steps} steps")
    start = time.perf_counter()
    result = run_episode(
        policy,
        trajectory,
        make_platform("pybullet"),
        n_steps=args.steps,
        on_tick=recorder,
        progress=True,
        safety_config=SIMULATION_SAFETY,
    )
    out.mkdir(parents=True, exist_ok=True)
    plot = plot_tracking(result.trace, out / "tracking.png", title=f"demo: {args.policy}")
    print(f"plot:  {plot}")
    if recorder is not None:
        print(f"video: {recorder.save(out / 'episode.mp4')}")
    print(f"wall time: {time.perf_counter() - start:.0f} s")
    print(f"score: {result.score:.1f}")
    return 0


def _trajectories_and_replay(args: argparse.Namespace):
    """The trajectories of ``--trajectories`` or ``--n/--seed``, and whether to replay."""
    from trifinger_hrl.evaluation.evaluate import replay_applies, seeded_trajectories

    _check_steps(args)
    if args.trajectories is not None:
        trajectories = [(None, t) for t in load_trajectory_set(args.trajectories)]
    else:
        if args.n < 1:
            raise CliInputError(f"--n must be at least 1, got {args.n}")
        trajectories = seeded_trajectories(args.n, args.seed)
    replayable = replay_applies(
        getattr(args, "dynamics", "nominal"), getattr(args, "backend", "pybullet")
    )
    replay = replayable and not args.no_replay
    if replay and args.steps != robot.EPISODE_STEPS:
        raise CliInputError(
            f"the official replay only accepts full {robot.EPISODE_STEPS}-step episodes; "
            "add --no-replay to run shorter ones"
        )
    return trajectories, replay


def cmd_evaluate(args: argparse.Namespace) -> int:
    from trifinger_hrl.evaluation.evaluate import evaluate

    settings = tuple(args.set)
    load_policy(args.policy, settings)
    trajectories, replay = _trajectories_and_replay(args)
    report = evaluate(
        args.policy,
        trajectories,
        args.out,
        workers=args.workers,
        replay=replay,
        n_steps=args.steps,
        settings=settings,
        dynamics=args.dynamics,
        backend=args.backend,
        address=args.address,
    )
    s = report.summary
    print(f"episodes: {s.n}  workers: {report.workers}  wall: {report.wall_s:.0f} s")
    print(f"score: mean {s.mean:.1f}  median {s.median:.1f}  std {s.std:.1f}")
    if replay:
        print(f"replay verified: {'all' if report.all_replays_verified else 'NOT ALL'}")
    print(f"report: {Path(args.out) / 'report.md'}")
    return 0 if report.all_replays_verified in (True, None) else 1


def cmd_rollout(args: argparse.Namespace) -> int:
    from trifinger_hrl.evaluation.rollout import BatchLine, rollout

    if args.backend != "mujoco":
        raise CliInputError(f"rollout steps batches on mujoco only, not {args.backend!r}")
    if min(args.batch, args.episodes, args.steps) < 1:
        raise CliInputError(
            f"--batch, --episodes and --steps must be ≥ 1, got "
            f"{args.batch}, {args.episodes}, {args.steps}"
        )
    settings = tuple(args.set)
    load_policy(args.policy, settings)  # a bad name or setting fails before any set-up
    batches = -(-args.episodes // args.batch)
    done = [0]

    def report(line: BatchLine) -> None:
        done[0] += 1
        scores = [r.score for r in line.results]
        drops = sum(r.drops for r in line.results)
        last = line.first_seed + len(scores) - 1
        print(
            f"batch {done[0]}/{batches}: seeds {line.first_seed}–{last}"
            f"  mean score {sum(scores) / len(scores):.1f}  drops {drops}  {line.wall_s:.1f} s"
            f"  {line.env_steps_per_s:.0f} env-steps/s",
            flush=True,
        )

    result = rollout(
        args.policy,
        args.episodes,
        args.batch,
        n_steps=args.steps,
        seed=args.seed,
        dynamics=args.dynamics,
        settings=settings,
        progress=not args.no_progress,
        on_batch=report,
    )
    print(f"episodes: {len(result.results)}")
    print(f"mean score: {result.mean_score:.1f}")
    print(f"env-steps/s: {result.env_steps_per_s:.0f}")
    return 0


def cmd_robustness(args: argparse.Namespace) -> int:
    from trifinger_hrl.evaluation.robustness import (
        RobustnessGrid,
        parse_values,
        run_robustness,
    )

    if args.workers is not None and args.workers < 1:
        raise CliInputError(f"--workers must be at least 1, got {args.workers}")
    grid = RobustnessGrid(
        policy=args.policy,
        backend=args.backend,
        n=args.n,
        seed=args.seed,
        n_steps=args.steps,
        mass_scales=parse_values(args.mass, "--mass"),
        friction_scales=parse_values(args.friction, "--friction"),
        noise_mm=parse_values(args.noise_mm, "--noise-mm"),
        settings=tuple(args.set),
    )
    cells = len(grid.cells())
    print(f"robustness: {cells} cells × {grid.n} trajectories, policy '{grid.policy}', "
          f"{grid.backend}, {grid.n_steps} steps")  # fmt: skip
    report = run_robustness(
        grid, args.out, workers=args.workers, resume=not args.fresh, address=args.address
    )
    worst = min(report.cells, key=lambda c: c.mean_score)
    print(f"episodes: {cells * grid.n} ({report.reused_episodes} reused)  "
          f"workers: {report.workers}  wall: {report.wall_s:.0f} s")  # fmt: skip
    print(f"worst cell: mass ×{worst.mass_scale:g}, friction ×{worst.friction_scale:g}, "
          f"σ {worst.noise_mm:g} mm: mean score {worst.mean_score:.1f}")  # fmt: skip
    out = Path(args.out)
    print(f"written: {out / 'robustness.md'}, robustness.json, robustness.png")
    return 0


def cmd_arena_map(args: argparse.Namespace) -> int:
    from trifinger_hrl.evaluation.arena_map import arena_map

    path = arena_map(args.reports, args.out)
    print(f"arena map: {path}")
    return 0


def cmd_drops(args: argparse.Namespace) -> int:
    from trifinger_hrl.evaluation.arena_map import load_episodes
    from trifinger_hrl.evaluation.drop_timing import DropTimingError, drop_timing, timing_table

    tables = []
    for report in args.reports:
        episodes = load_episodes([report])
        try:
            timing = drop_timing(episodes)
        except DropTimingError as err:
            raise CliInputError(f"{report}: {err}") from None
        tables.append(timing_table(timing, f"{report}: {timing.episodes} episodes"))
    print("\n".join(tables), end="")
    return 0


def cmd_grasp_trace(args: argparse.Namespace) -> int:
    from trifinger_hrl.evaluation.grasp_trace import record_grasp_trace, write_trace

    if min(args.n, args.steps) < 1:
        raise CliInputError(f"--n and --steps must be ≥ 1, got {args.n} and {args.steps}")
    settings = tuple(args.set)
    load_policy(args.policy, settings)  # a bad name or setting fails before any set-up
    seeds = list(range(args.seed, args.seed + args.n))
    trace = record_grasp_trace(
        seeds, args.dynamics, args.policy, settings, args.steps, progress=not args.no_progress
    )
    title = (
        f"Grasp trace: {args.policy}, {args.dynamics} dynamics, trajectories "
        f"{seeds[0]}–{seeds[-1]}, {args.steps} steps"
    )
    print(write_trace(trace, Path(args.out), title), end="")
    print(f"written: {Path(args.out) / 'grasp_trace.md'}")
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    from trifinger_hrl.evaluation.arena_map import load_episodes
    from trifinger_hrl.evaluation.paired import comparison_table, paired_comparison

    comparison = paired_comparison(load_episodes(args.base), load_episodes(args.new))
    print(comparison_table(comparison, " + ".join(args.base), " + ".join(args.new)), end="")
    return 0


def _train_run_variant(label: str, folder: str):
    from trifinger_hrl.evaluation.ablation import Variant

    folder_path = Path(folder)
    model = folder_path / "best_model.zip"
    if not model.is_file():
        raise CliInputError(f"{folder} is not a train output folder: no best_model.zip")
    return Variant(label, f"sac:{model}", folder_path / "episodes.csv")


def cmd_sweep(args: argparse.Namespace) -> int:
    from trifinger_hrl.evaluation.sweep_report import build_report, write_report

    out = Path(args.out)
    command = "trifinger-hrl " + " ".join(sys.argv[1:])
    if args.report:  # the table from the records alone: nothing runs
        report = build_report(out, command)
        write_report(report, out)
    else:
        from trifinger_hrl.evaluation.sweep import run_sweep

        report = run_sweep(
            _sweep_plan(args), out, command, work_dir=args.work, workers=args.workers,
            address=args.address, commit=args.commit,
        )  # fmt: skip
    print((out / "sweep.md").read_text())
    print(f"recorded: {len(report.recorded)}  missing: {len(report.missing)}  "
          f"wall: {report.wall_s:.0f} s")  # fmt: skip
    print(f"written: {out / 'sweep.md'}, sweep.json" + (", sweep.png" if report.rows else ""))
    return 0


def _sweep_plan(args: argparse.Namespace) -> SweepPlan:
    """The plan from the flags; flags left out take the dataclass defaults."""
    given = _given_options(args, SweepPlan, skip=_LIST_FLAGS)
    if args.variants is not None:
        given["variants"] = tuple(v.strip() for v in args.variants.split(",") if v.strip())
    if args.seeds is not None:
        try:
            given["seeds"] = tuple(int(s) for s in args.seeds.split(",") if s.strip())
        except ValueError:
            raise CliInputError(
                f"--seeds must be comma-separated integers, got {args.seeds!r}"
            ) from None
    return SweepPlan(**given)


def cmd_ablation(args: argparse.Namespace) -> int:
    from trifinger_hrl.evaluation.ablation import ablation_markdown, run_ablation, shipped_variants

    trajectories, replay = _trajectories_and_replay(args)
    variants = shipped_variants()
    if args.tp_cp:
        variants[1] = _train_run_variant("TP+CP", args.tp_cp)
    if args.tp_cp_dr:
        variants[2] = _train_run_variant("TP+CP+DR", args.tp_cp_dr)
    for variant in variants:
        load_policy(variant.policy)  # fail fast on a bad model
    rows = run_ablation(
        trajectories,
        Path(args.out),
        variants,
        args.workers,
        replay,
        n_steps=args.steps,
        address=args.address,
    )
    print(ablation_markdown(rows))
    print(f"written: {Path(args.out) / 'ablation.md'}, ablation.json, ablation.png")
    return 0 if all(r.replay_verified in (True, None) for r in rows) else 1


def cmd_replay(args: argparse.Namespace) -> int:
    from trifinger_hrl.evaluation.replay import replay_log

    trajectory = load_trajectory(args.trajectory)
    if not Path(args.log).is_file():
        raise CliInputError(f"action log not found: {args.log}")
    result = replay_log(args.log, trajectory)
    if not result.verified:
        print(f"replay rejected: {result.message}", file=sys.stderr)
        return 1
    print(f"replay verified ({result.wall_s:.0f} s)")
    print(f"score: {result.score:.1f}")
    return 0


def _run_trajectory(argument: str | None):
    if argument is not None:
        return load_trajectory(argument)
    goal_file = Path.cwd() / "goal.json"
    if not goal_file.is_file():
        raise CliInputError(f"no trajectory given and no goal.json in {Path.cwd()}")
    return load_trajectory(goal_file)


def cmd_run(args: argparse.Namespace) -> int:
    import numpy as np

    from trifinger_hrl.evaluation.tick_log import TickLogger
    from trifinger_hrl.platform.factory import make_platform
    from trifinger_hrl.runtime.episode import run_episode

    _check_steps(args)
    check_backend(args.backend)
    trajectory = _run_trajectory(args.trajectory)
    policy = load_policy(args.policy)
    log_path = Path(args.log)
    if not log_path.parent.is_dir():
        raise CliInputError(f"folder for the log does not exist: {log_path.parent}")
    simulated = args.backend != "real"
    if args.action_log and not simulated:
        raise CliInputError("--action-log is only for the simulators (the robot logs by itself)")
    platform = make_platform(args.backend)
    logger = TickLogger(args.steps)
    print(f"run: backend '{args.backend}', policy '{args.policy}', {args.steps} ticks")
    result = run_episode(
        policy,
        trajectory,
        platform,
        n_steps=args.steps,
        on_tick=logger,
        progress=True,
        safety_config=SIMULATION_SAFETY if simulated else SafetyConfig(),
        score=simulated,
    )
    print(f"log: {logger.save(log_path)}")
    if args.action_log:
        platform.store_action_log(args.action_log)
        print(f"action log: {args.action_log}")
    final_error = np.linalg.norm(result.trace.cube_pos_world_m[-1] - result.trace.goal_world_m[-1])
    print(f"safety interventions: {result.interventions.summary()}")
    print(
        f"late ticks: {result.late_ticks} "
        f"({result.skipped_steps} time steps ran on a repeated command)"
    )
    print(f"drops: {result.drops}")
    print(f"final distance to the last goal: {final_error * 1000:.1f} mm")
    if simulated:
        print(f"score: {result.score:.1f}")
    return 0


def cmd_plot_log(args: argparse.Namespace) -> int:
    from trifinger_hrl.evaluation.tick_log import load_tick_log, plot_tick_log

    log = load_tick_log(args.log)
    out = Path(args.out) if args.out else Path(args.log).with_suffix(".png")
    print(f"plot: {plot_tick_log(log, out)}")
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    from trifinger_hrl.evaluation.bench import backends_table, bench_backends, bench_policy
    from trifinger_hrl.task import sample_trajectory

    if args.ticks < 100:
        raise CliInputError(f"--ticks must be at least 100, got {args.ticks}")
    if args.engine:
        from trifinger_hrl.evaluation.engine_bench import bench_engine
        from trifinger_hrl.parallel import local_workers

        print(bench_engine(local_workers(args.workers, os.cpu_count() or 1)).table())
        return 0
    load_policy(args.policy)
    if args.batch is not None:
        from trifinger_hrl.evaluation.bench import TURN_TICKS, bench_batch

        if args.batch < 1 or args.ticks < TURN_TICKS:
            raise CliInputError(
                f"--batch must be ≥ 1 and --ticks ≥ {TURN_TICKS}, got {args.batch}, {args.ticks}"
            )
        print(bench_batch(args.policy, args.batch, args.ticks, args.seed).table())
        return 0
    if args.backends:
        results = bench_backends(args.policy, sample_trajectory(args.seed), args.ticks)
        print(backends_table(results, args.policy))
        return 0
    result = bench_policy(args.policy, sample_trajectory(args.seed), args.ticks)
    print(result.table())
    return 0


def cmd_calibrate(args: argparse.Namespace) -> int:
    from trifinger_hrl.evaluation.calibration import calibrate, write_calibration

    if not 20_000 < args.steps <= robot.EPISODE_STEPS:
        raise CliInputError(f"--steps must be in (20000, {robot.EPISODE_STEPS}], got {args.steps}")
    calibration = calibrate(carry_ticks=args.steps)
    print(calibration.markdown())
    for path in write_calibration(calibration, args.out):
        print(f"wrote {path}")
    return 0


def cmd_figures(args: argparse.Namespace) -> int:
    from trifinger_hrl.evaluation.figures import plot_contacts, plot_quintic

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    print(f"quintic:  {plot_quintic(out / 'quintic.png')}")
    print(f"contacts: {plot_contacts(out / 'contacts.png')}")
    return 0


def cmd_capacity(args: argparse.Namespace) -> int:
    from trifinger_hrl.evaluation.capacity_map import (
        capacity_markdown,
        capacity_table,
        write_capacity,
    )

    if args.search < 0:
        raise CliInputError(f"--search must be ≥ 0, got {args.search}")
    if args.report:
        return _segment_margins(args.report, Path(args.out))
    rows = capacity_table(search=args.search, seed=args.seed)
    written = write_capacity(rows, Path(args.out))
    print(capacity_markdown(rows), end="")
    print(f"written: {', '.join(str(path) for path in written)}")
    return 0


def cmd_regrasp_table(args: argparse.Namespace) -> int:
    import numpy as np
    from tqdm import tqdm

    from trifinger_hrl.parallel import local_workers, run_tasks
    from trifinger_hrl.planner.regrasp_table import (
        SHIPPED_TABLE,
        RegraspGrid,
        RegraspTable,
        check_lookup,
    )

    if args.check is not None or args.plot:
        if args.check is not None and args.check < 1:
            raise CliInputError(f"--check must be ≥ 1, got {args.check}")
        table = RegraspTable.load(Path(args.table) if args.table else SHIPPED_TABLE)
        if args.plot:
            from trifinger_hrl.evaluation.regrasp_plot import plot_regrasp_table

            print(f"plot: {plot_regrasp_table(table, Path(args.plot))}")
        if args.check is not None:
            print(check_lookup(table, args.check, args.seed).summary())
        return 0
    if args.candidates < 1:
        raise CliInputError(f"--candidates must be ≥ 1, got {args.candidates}")
    grid = RegraspGrid()
    columns = len(grid.columns())
    workers = local_workers(args.workers, columns)
    with tqdm(total=columns, unit="position") as bar:

        def run(function, calls):
            for result in run_tasks(function, calls, workers):
                bar.update()
                yield result

        table = RegraspTable.build(grid, args.candidates, run=run)
    out = Path(args.out)
    table.save(out)
    strongest = table.strongest_kg()
    inside = np.array([strongest[i, j] > 0 for i, j in grid.columns()])
    print(
        f"{out}: {columns} positions × {len(table.yaw_rad)} yaws × {args.candidates} "
        f"candidates; some candidate holds the cube at {inside.mean():.0%} of these poses"
    )
    return 0


def _segment_margins(reports: list[str], out: Path) -> int:
    """``capacity --report``: each goal segment's static margin against its drops."""
    from trifinger_hrl.atomic import write_text_atomic
    from trifinger_hrl.evaluation.segment_margin import (
        margin_table,
        segment_margins,
    )

    tables = []
    for report in reports:
        margins = segment_margins(report)
        tables.append(margin_table(margins, f"`{report}`: {len(margins)} goal segments"))
    out.mkdir(parents=True, exist_ok=True)
    path = out / "margins.md"
    write_text_atomic(path, "\n".join(tables))
    print("\n".join(tables), end="")
    print(f"written: {path}")
    return 0


def cmd_train(args: argparse.Namespace) -> int:
    from trifinger_hrl.planner.train import train

    given = _given_options(args, TrainOptions)
    options = TrainOptions(**given)  # flags left out take the dataclass defaults
    best = train(options, given_flags=frozenset(given))
    print(f"best model: {best}")
    if (options.out / "episodes.csv").is_file():
        from trifinger_hrl.evaluation.training_curve import plot_training_run

        print(f"training curve: {plot_training_run(options.out)}")
    return 0


def cmd_export_actor(args: argparse.Namespace) -> int:
    from trifinger_hrl.planner.learned import load_sac_model
    from trifinger_hrl.planner.numpy_actor import export_actor

    out = Path(args.out) if args.out else Path(args.model).with_suffix(".npz")
    if out.suffix != ".npz":
        raise CliInputError(f"--out must end in .npz, got {out}")
    if not out.parent.is_dir():
        raise CliInputError(f"folder for the actor does not exist: {out.parent}")
    actor = export_actor(load_sac_model(args.model))
    actor.save(out)
    widths = [weight.shape[0] for weight, _ in actor.hidden_layers]
    print(f"actor: {actor.observation_dim} → {widths} ({actor.activation}) → {actor.action_dim}")
    print(f"written: {out} ({out.stat().st_size / 1000:.1f} kB)")
    return 0


def _given_options(args: argparse.Namespace, options_class, skip: tuple[str, ...] = ()) -> dict:
    """The flags of ``_add_dataclass_options`` that were given, by field name."""
    names = [f.name for f in dataclasses.fields(options_class) if f.name not in skip]
    return {name: getattr(args, name) for name in names if getattr(args, name) is not None}


def _add_dataclass_options(
    parser: argparse.ArgumentParser, options_class, skip: tuple[str, ...] = ()
) -> None:
    """One flag per dataclass field but those in ``skip``: ``--name`` (``--x/--no-x`` for
    booleans). A flag left out parses as None, so that a command can tell it from one
    given as the default."""
    for f in dataclasses.fields(options_class):
        if f.name in skip:
            continue
        flag = "--" + f.name.replace("_", "-")
        help_text = f"{f.metadata.get('help', '')} (default: {f.default})"
        if isinstance(f.default, bool):
            parser.add_argument(
                flag,
                dest=f.name,
                default=None,
                action=argparse.BooleanOptionalAction,
                help=help_text,
            )
        else:
            parser.add_argument(
                flag, dest=f.name, type=type(f.default), default=None, help=help_text
            )


def _add_parallel_options(parser: argparse.ArgumentParser) -> None:
    """Where the episodes run: Ray on this machine, or on a cluster (``parallel``)."""
    parser.add_argument(
        "--workers",
        type=int,
        default=None,
        help="parallel episodes on this machine (default: all cores; 1: in this process)",
    )
    parser.add_argument(
        "--address",
        default=None,
        metavar="HOST:PORT",
        help="run on this Ray cluster (default: $RAY_ADDRESS, else Ray on this machine)",
    )


def _add_protocol_options(parser: argparse.ArgumentParser, out_default: str) -> None:
    """The episode-set flags of ``evaluate`` and ``ablation`` (read by
    ``_trajectories_and_replay``)."""
    source = parser.add_mutually_exclusive_group()
    source.add_argument("--trajectories", metavar="FILE", help="JSON: one trajectory or a list")
    source.add_argument("--n", type=int, default=10, help="number of seeded trajectories")
    parser.add_argument("--seed", type=int, default=0, help="first trajectory seed (default 0)")
    _add_parallel_options(parser)
    parser.add_argument(
        "--out", default=out_default, help=f"output folder (default {out_default}/)"
    )
    parser.add_argument("--no-replay", action="store_true", help="skip the official replay check")
    parser.add_argument("--steps", type=int, default=robot.EPISODE_STEPS, help="episode length")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="trifinger-hrl", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    policies = ", ".join(known_policies())

    demo = sub.add_parser("demo", help="one seeded episode with a plot and a video")
    demo.add_argument("--policy", default="default", help=f"one of: {policies}")
    demo.add_argument("--seed", type=int, default=0, help="trajectory seed (default 0)")
    demo.add_argument("--out", default="demo", help="output folder (default demo/)")
    demo.add_argument("--steps", type=int, default=robot.EPISODE_STEPS, help="episode length")
    demo.add_argument("--no-video", action="store_true", help="skip the MP4")
    demo.set_defaults(func=cmd_demo)

    ev = sub.add_parser("evaluate", help="the official protocol: episodes, logs, replay, report")
    ev.add_argument("--policy", default="default", help=f"one of: {policies}")
    _add_protocol_options(ev, out_default="eval")
    ev.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="skill setting, repeatable, e.g. timing.anticipation_s=0.3",
    )
    ev.add_argument(
        "--dynamics",
        choices=("nominal", "perturbed"),
        default="nominal",
        help="perturbed: cube mass ×0.75–1.3, friction ×0.6–1.0, tracking noise σ = 2 mm "
        "unclipped (no replay)",
    )
    ev.add_argument(
        "--backend",
        choices=SIMULATORS,
        default="pybullet",
        help="simulator (default pybullet, the official one; mujoco: no replay)",
    )
    ev.set_defaults(func=cmd_evaluate)

    ro = sub.add_parser("rollout", help="episodes on MuJoCo in batches run in lockstep")
    ro.add_argument("--policy", default="default", help=f"one of: {policies}")
    ro.add_argument("--backend", choices=SIMULATORS, default="mujoco", help="mujoco only")
    ro.add_argument("--batch", type=int, default=64, help="episodes per batch (default 64)")
    ro.add_argument("--episodes", type=int, default=64, help="episodes in all (default 64)")
    ro.add_argument("--steps", type=int, default=robot.EPISODE_STEPS, help="episode length")
    ro.add_argument("--seed", type=int, default=0, help="first trajectory seed (default 0)")
    ro.add_argument(
        "--dynamics",
        choices=("nominal", "perturbed"),
        default="nominal",
        help="perturbed: as evaluate's, drawn per trajectory seed",
    )
    ro.add_argument(
        "--set", action="append", default=[], metavar="NAME=VALUE", help="skill setting"
    )
    ro.add_argument("--no-progress", action="store_true", help="no progress bar")
    ro.set_defaults(func=cmd_rollout)

    rb = sub.add_parser(
        "robustness", help="score map over cube mass × cube friction × tracking noise"
    )
    rb.add_argument("--policy", default="default", help=f"one of: {policies}")
    rb.add_argument(
        "--backend",
        choices=SIMULATORS,
        default="mujoco",
        help="simulator (default mujoco, ~3x faster; no replay either way)",
    )
    rb.add_argument("--n", type=int, default=3, help="seeded trajectories per cell (default 3)")
    rb.add_argument("--seed", type=int, default=0, help="first trajectory seed (default 0)")
    _add_parallel_options(rb)
    rb.add_argument("--out", default="robustness", help="output folder (default robustness/)")
    rb.add_argument("--steps", type=int, default=robot.EPISODE_STEPS, help="episode length")
    rb.add_argument(
        "--mass",
        default="0.6,1.0,1.4,1.8",
        help="cube mass scales, × 0.094 kg (default %(default)s)",
    )
    rb.add_argument(
        "--friction", default="0.5,0.75,1.0", help="cube friction scales (default %(default)s)"
    )
    rb.add_argument(
        "--noise-mm",
        default="0,2,4",
        help="tracking noise σ per axis [mm], unclipped Gaussian (default %(default)s)",
    )
    rb.add_argument(
        "--set", action="append", default=[], metavar="NAME=VALUE", help="skill setting, repeatable"
    )
    rb.add_argument(
        "--fresh", action="store_true", help="run every episode again, even those already in --out"
    )
    rb.set_defaults(func=cmd_robustness)

    am = sub.add_parser("arena-map", help="segment cost against goal radius and height")
    am.add_argument("reports", nargs="+", metavar="REPORT", help="report.json or robustness.json")
    am.add_argument("--out", default="arena_map.png", help="PNG path (default arena_map.png)")
    am.set_defaults(func=cmd_arena_map)

    dr = sub.add_parser("drops", help="when the cube was lost: re-lifts, moves, carries")
    dr.add_argument("reports", nargs="+", metavar="REPORT", help="report.json or robustness.json")
    dr.set_defaults(func=cmd_drops)

    gt = sub.add_parser(
        "grasp-trace", help="MuJoCo episodes sampled: the cube's turn, moves, lone finger's touch"
    )
    gt.add_argument("--policy", default="default", help=f"one of: {policies}")
    gt.add_argument("--n", type=int, default=64, help="episodes, run as one batch (default 64)")
    gt.add_argument("--seed", type=int, default=0, help="first trajectory seed (default 0)")
    gt.add_argument("--steps", type=int, default=robot.EPISODE_STEPS, help="episode length")
    gt.add_argument(
        "--dynamics", choices=("nominal", "perturbed"), default="nominal", help="as evaluate's"
    )
    gt.add_argument(
        "--set", action="append", default=[], metavar="NAME=VALUE", help="skill setting"
    )
    gt.add_argument("--out", default="grasp_trace", help="output folder (default grasp_trace)")
    gt.add_argument("--no-progress", action="store_true", help="no progress bar")
    gt.set_defaults(func=cmd_grasp_trace)

    cm = sub.add_parser("compare", help="two runs paired by trajectory seed: the difference")
    for name in ("base", "new"):
        cm.add_argument(
            f"--{name}",
            nargs="+",
            required=True,
            metavar="REPORT",
            help=f"the {name} run's report.json or robustness.json (several: their seeds pooled)",
        )
    cm.set_defaults(func=cmd_compare)

    ab = sub.add_parser("ablation", help="TP / TP+CP / TP+CP+DR, nominal and perturbed")
    _add_protocol_options(ab, out_default="ablation")
    ab.add_argument("--tp-cp", metavar="DIR", help="train output to use instead of sac-nodr")
    ab.add_argument("--tp-cp-dr", metavar="DIR", help="train output to use instead of default")
    ab.set_defaults(func=cmd_ablation)

    sw = sub.add_parser(
        "sweep", help="variants × training seeds on MuJoCo, with bootstrap intervals (Ray)"
    )
    for name in _LIST_FLAGS:  # comma-separated lists, parsed by cmd_sweep
        f = next(f for f in dataclasses.fields(SweepPlan) if f.name == name)
        default = ",".join(map(str, f.default))
        sw.add_argument(
            f"--{name}", default=None, help=f"{f.metadata['help']} (default: {default})"
        )
    _add_dataclass_options(sw, SweepPlan, skip=_LIST_FLAGS)
    _add_parallel_options(sw)
    sw.add_argument(
        "--out",
        default="results/sweep/paper-ablation",
        help="records folder (default results/sweep/paper-ablation); runs only missing trials",
    )
    sw.add_argument(
        "--work",
        default=None,
        metavar="DIR",
        help="checkpoints and logs of trials in progress (default runs/sweep/<out's name>)",
    )
    sw.add_argument(
        "--commit", action="store_true", help="git-commit the plan and each record as it lands"
    )
    sw.add_argument(
        "--report", action="store_true", help="write the table from the records; run nothing"
    )
    sw.set_defaults(func=cmd_sweep)

    rp = sub.add_parser("replay", help="re-score an action log with the official replay")
    rp.add_argument("log", help="action log written by store_action_log")
    rp.add_argument("trajectory", help="trajectory: JSON string or file")
    rp.set_defaults(func=cmd_replay)

    run = sub.add_parser("run", help="one episode on the real robot (or --backend pybullet)")
    run.add_argument("trajectory", nargs="?", help="JSON string or file (default: ./goal.json)")
    run.add_argument(
        "--backend",
        default="real",
        metavar="{" + ",".join(BACKENDS) + "}",
        help="real (default), pybullet or mujoco",
    )
    run.add_argument("--policy", default="default", help=f"one of: {policies}")
    run.add_argument("--log", default="run_log.npz", help="tick log (default run_log.npz)")
    run.add_argument("--action-log", help="sim only: also store the platform's action log")
    run.add_argument("--steps", type=int, default=robot.EPISODE_STEPS, help="episode length")
    run.set_defaults(func=cmd_run)

    plot_log = sub.add_parser("plot-log", help="draw a tick log written by run")
    plot_log.add_argument("log", help="tick log (.npz)")
    plot_log.add_argument("--out", help="PNG path (default: next to the log)")
    plot_log.set_defaults(func=cmd_plot_log)

    bench = sub.add_parser("bench", help="control time per tick beside the simulator step")
    bench.add_argument("--policy", default="default", help=f"one of: {policies}")
    bench.add_argument("--ticks", type=int, default=20000, help="ticks to time (default 20000)")
    bench.add_argument("--seed", type=int, default=0, help="trajectory seed (default 0)")
    bench.add_argument(
        "--backends",
        action="store_true",
        help="steps per second of PyBullet and MuJoCo, controller in the loop, in one run",
    )
    bench.add_argument(
        "--batch",
        type=int,
        metavar="N",
        help="N MuJoCo episodes in lockstep: cost per env-step beside mj_step alone",
    )
    bench.add_argument(
        "--engine",
        action="store_true",
        help="start, first tasks and stop of Ray on this machine, beside a process pool",
    )
    bench.add_argument(
        "--workers", type=int, default=None, help="with --engine: workers (default: all cores)"
    )
    bench.set_defaults(func=cmd_bench)

    cal = sub.add_parser("calibrate", help="MuJoCo against PyBullet on the same commands")
    cal.add_argument("--out", default="calibration", help="output folder (default calibration/)")
    cal.add_argument(
        "--steps", type=int, default=40_000, help="ticks of the grasp-and-carry run (default 40000)"
    )
    cal.set_defaults(func=cmd_calibrate)

    cap = sub.add_parser(
        "capacity", help="heaviest cube the torque limits let the fingers hold, over the arena"
    )
    cap.add_argument(
        "--search", type=int, default=0, help="also the best of N random contact actions (slow)"
    )
    cap.add_argument("--seed", type=int, default=0, help="seed of the random actions")
    cap.add_argument(
        "--report",
        action="append",
        metavar="REPORT_JSON",
        help="instead: each goal segment of an evaluation's report.json, its static margin "
        "(face-centre grasp, the episode's cube) against its drops; repeatable",
    )
    cap.add_argument("--out", default="capacity", help="output folder (default capacity/)")
    cap.set_defaults(func=cmd_capacity)

    rg = sub.add_parser(
        "regrasp-table", help="the re-grasp contacts' capacities over cube poses on the table"
    )
    rg.add_argument("--candidates", type=int, default=64, help="candidate contacts (default 64)")
    rg.add_argument("--workers", type=int, default=None, help="processes (default: one per core)")
    rg.add_argument(
        "--out", default="regrasp_table.npz", help="output file (default regrasp_table.npz)"
    )
    rg.add_argument(
        "--check",
        type=int,
        metavar="N",
        help="instead: the look-up against an exact search at N random poses on the table",
    )
    rg.add_argument(
        "--plot", metavar="PNG", help="instead: top views of the table's strongest candidates"
    )
    rg.add_argument(
        "--table", help="with --check or --plot: the table file (default: the shipped one)"
    )
    rg.add_argument("--seed", type=int, default=0, help="with --check: seed of the poses")
    rg.set_defaults(func=cmd_regrasp_table)

    tr = sub.add_parser("train", help="train the SAC contact planner (resumable)")
    _add_dataclass_options(tr, TrainOptions)
    tr.set_defaults(func=cmd_train)

    ex = sub.add_parser(
        "export-actor", help="a SAC model's actor as .npz, for running without torch"
    )
    ex.add_argument("model", help="SB3 SAC model (.zip), e.g. a train output's best_model.zip")
    ex.add_argument("--out", help="actor file (default: the model's path with .npz)")
    ex.set_defaults(func=cmd_export_actor)

    figures = sub.add_parser("figures", help="quintic and contact-space figures")
    figures.add_argument("--out", default="figures", help="output folder (default figures/)")
    figures.set_defaults(func=cmd_figures)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except TrifingerHrlError as err:  # bad input or a missing resource, in one line
        print(f"trifinger-hrl {args.command}: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except ImportError as err:
        message = missing_extra_message(err)
        if message is None:
            raise
        print(f"trifinger-hrl {args.command}: error: {message}", file=sys.stderr)
        return EXIT_MISSING_EXTRA
    except KeyboardInterrupt:
        print(f"trifinger-hrl {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
