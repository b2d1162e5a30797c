"""``trifinger-hrl arena-map``: segment cost against the goal's radius and height."""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "reports", nargs="+", metavar="REPORT", help="report.json or robustness.json"
    )
    parser.add_argument("--out", default="arena_map.png", help="PNG path (default arena_map.png)")


def run(args: argparse.Namespace) -> int:
    from trifinger_hrl.diagnostics.arena_map import arena_map

    print(f"arena map: {arena_map(args.reports, args.out)}")
    return 0
