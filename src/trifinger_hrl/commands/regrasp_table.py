"""``trifinger-hrl regrasp-table build|check|plot``: the re-grasp contacts' capacities
over cube poses on the table (``training.regrasp_table``, ``planner.regrasp_table``)."""

from __future__ import annotations

import argparse
from pathlib import Path

from trifinger_hrl.commands.common import CliInputError, add_parallel


def add_arguments(parser: argparse.ArgumentParser) -> None:
    modes = parser.add_subparsers(dest="mode", required=True, metavar="MODE")
    help = "compute the table: every candidate's capacity at every pose"
    build = modes.add_parser("build", help=help, description=help)
    build.add_argument(
        "--candidates", type=int, metavar="N", default=64, help="candidate contacts (default 64)"
    )
    add_parallel(build, address=False, help="processes (default: one per core)")
    build.add_argument(
        "--out", default="regrasp_table.npz", help="output file (default regrasp_table.npz)"
    )
    help = "the look-up against an exact search at random poses on the table"
    check = modes.add_parser("check", help=help, description=help)
    check.add_argument(
        "--poses", type=int, metavar="N", default=100, help="random poses (default 100)"
    )
    check.add_argument(
        "--seed", type=int, metavar="N", default=0, help="seed of the poses (default 0)"
    )
    help = "top views of the table's strongest candidates"
    plot = modes.add_parser("plot", help=help, description=help)
    plot.add_argument(
        "--out", default="regrasp_table.png", help="PNG path (default regrasp_table.png)"
    )
    for mode in check, plot:
        mode.add_argument("--table", help="the table file (default: the shipped one)")


def _load(args: argparse.Namespace):
    from trifinger_hrl.planner.regrasp_table import SHIPPED_TABLE, RegraspTable

    return RegraspTable.load(Path(args.table) if args.table else SHIPPED_TABLE)


def _check(args: argparse.Namespace) -> int:
    from trifinger_hrl.training.regrasp_table import check_lookup

    if args.poses < 1:
        raise CliInputError(f"--poses must be ≥ 1, got {args.poses}")
    print(check_lookup(_load(args), args.poses, args.seed).summary())
    return 0


def _plot(args: argparse.Namespace) -> int:
    from trifinger_hrl.diagnostics.capacity_map import MASS_SCALES
    from trifinger_hrl.plots.regrasp_table import plot_regrasp_table

    print(f"plot: {plot_regrasp_table(_load(args), Path(args.out), MASS_SCALES)}")
    return 0


def _build(args: argparse.Namespace) -> int:
    import numpy as np
    from tqdm import tqdm

    from trifinger_hrl.parallel import local_workers, run_tasks
    from trifinger_hrl.training.regrasp_table import RegraspGrid, build_table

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

        table = build_table(grid, args.candidates, run=run)
    out = Path(args.out)
    table.save(out)
    strongest = table.strongest_kg()
    inside = np.array([strongest[i, j] > 0 for i, j in grid.columns()])
    print(
        f"{out}: {columns} positions × {len(table.yaw_rad)} yaws × {args.candidates} "
        f"candidates; some candidate holds the cube at {inside.mean():.0%} of these poses"
    )
    return 0


def run(args: argparse.Namespace) -> int:
    return {"build": _build, "check": _check, "plot": _plot}[args.mode](args)
