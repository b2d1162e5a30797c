"""``trifinger-hrl plot-log``: draw a tick log written by ``run``."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("log", help="tick log (.npz)")
    parser.add_argument("--out", help="PNG path (default: next to the log)")


def run(args: argparse.Namespace) -> int:
    from trifinger_hrl.plots.tick_log import plot_tick_log
    from trifinger_hrl.runtime.tick_log import load_tick_log

    log = load_tick_log(args.log)
    out = Path(args.out) if args.out else Path(args.log).with_suffix(".png")
    print(f"plot: {plot_tick_log(log, out)}")
    return 0
