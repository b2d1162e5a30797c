"""``trifinger-hrl capacity map|margins``: what the torque limits let the fingers hold."""

from __future__ import annotations

import argparse
from pathlib import Path

from trifinger_hrl.commands.common import CliInputError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    modes = parser.add_subparsers(dest="mode", required=True, metavar="MODE")
    help = "heaviest cube the torque limits let the fingers hold, over the arena"
    cap = modes.add_parser("map", help=help, description=help)
    cap.add_argument(
        "--search",
        type=int,
        metavar="N",
        default=0,
        help="also the best of N random contact actions (slow)",
    )
    cap.add_argument(
        "--seed", type=int, metavar="N", default=0, help="seed of the random actions (default 0)"
    )
    help = "each goal segment's static margin (face-centre grasp, the episode's cube) by drops"
    margins = modes.add_parser("margins", help=help, description=help)
    margins.add_argument("reports", nargs="+", metavar="REPORT", help="an evaluation's report.json")
    for mode in cap, margins:
        mode.add_argument("--out", default="capacity", help="output folder (default capacity/)")


def _map(args: argparse.Namespace) -> int:
    from trifinger_hrl.diagnostics.capacity_map import (
        capacity_markdown,
        capacity_table,
        write_capacity,
    )

    if args.search < 0:
        raise CliInputError(f"--search must be ≥ 0, got {args.search}")
    rows = capacity_table(search=args.search, seed=args.seed)
    written = write_capacity(rows, Path(args.out))
    print(capacity_markdown(rows), end="")
    print(f"written: {', '.join(str(path) for path in written)}")
    return 0


def _margins(args: argparse.Namespace) -> int:
    from trifinger_hrl.atomic import write_text_atomic
    from trifinger_hrl.diagnostics.segment_margin import margin_table, segment_margins

    tables = []
    for report in args.reports:
        margins = segment_margins(report)
        tables.append(margin_table(margins, f"`{report}`: {len(margins)} goal segments"))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "margins.md"
    write_text_atomic(path, "\n".join(tables))
    print("\n".join(tables), end="")
    print(f"written: {path}")
    return 0


def run(args: argparse.Namespace) -> int:
    return {"map": _map, "margins": _margins}[args.mode](args)
