"""``trifinger-hrl identify``: the camera's and the tracker's figures from tick logs."""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("logs", nargs="+", metavar="LOG", help="tick logs (.npz) written by run")
    parser.add_argument("--out", default="identify", help="output folder (default identify)")


def run(args: argparse.Namespace) -> int:
    from trifinger_hrl.atomic import write_text_atomic
    from trifinger_hrl.diagnostics.identify import identify
    from trifinger_hrl.runtime.tick_log import load_tick_log

    logs = [load_tick_log(path) for path in args.logs]  # every log readable before any work
    found = identify(logs)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out / "identify.json", json.dumps(found.as_dict(), indent=2) + "\n")
    write_text_atomic(out / "identify.md", found.markdown())
    print(found.markdown(), end="")
    print(f"written: {out / 'identify.md'}, identify.json")
    return 0
