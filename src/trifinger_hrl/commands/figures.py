"""``trifinger-hrl figures``: the quintic and contact-space figures."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", default="figures", help="output folder (default figures/)")


def run(args: argparse.Namespace) -> int:
    from trifinger_hrl.plots.figures import plot_contacts, plot_quintic

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    print(f"quintic:  {plot_quintic(out / 'quintic.png')}")
    print(f"contacts: {plot_contacts(out / 'contacts.png')}")
    return 0
