"""``trifinger-hrl compare``: two runs paired by trajectory seed, and their difference."""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    for name in ("base", "new"):
        parser.add_argument(
            f"--{name}",
            nargs="+",
            required=True,
            metavar="REPORT",
            help=f"the {name} run's report.json or robustness.json (several: their seeds pooled)",
        )


def run(args: argparse.Namespace) -> int:
    from trifinger_hrl.evaluation.paired import comparison_table, paired_comparison
    from trifinger_hrl.evaluation.report import load_episodes

    comparison = paired_comparison(load_episodes(args.base), load_episodes(args.new))
    print(comparison_table(comparison, " + ".join(args.base), " + ".join(args.new)), end="")
    return 0
