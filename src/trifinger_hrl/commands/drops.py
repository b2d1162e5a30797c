"""``trifinger-hrl drops``: when the cube was lost (re-lifts, moves, carries)."""

from __future__ import annotations

import argparse

from trifinger_hrl.commands.common import CliInputError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "reports", nargs="+", metavar="REPORT", help="report.json or robustness.json"
    )


def run(args: argparse.Namespace) -> int:
    from trifinger_hrl.diagnostics.drop_timing import DropTimingError, drop_timing, timing_table
    from trifinger_hrl.evaluation.report import load_episodes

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
