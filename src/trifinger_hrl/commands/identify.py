"""``trifinger-hrl identify``: the camera, the tracker, the motors and the cube, from
tick logs."""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("logs", nargs="+", metavar="LOG", help="tick logs (.npz) written by run")
    parser.add_argument("--out", default="identify", help="output folder (default identify)")


def run(args: argparse.Namespace) -> int:
    from trifinger_hrl.atomic import write_text_atomic
    from trifinger_hrl.diagnostics.identify import identify
    from trifinger_hrl.diagnostics.identify_cube import cube_mass
    from trifinger_hrl.diagnostics.identify_motors import identify_motors
    from trifinger_hrl.runtime.tick_log import load_tick_log

    logs = [load_tick_log(path) for path in args.logs]  # every log readable before any work
    tracker = identify(logs)
    motors = identify_motors(logs)
    mass = cube_mass(logs)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    found = {"tracker": tracker.as_dict(), "motors": asdict(motors), "cube_mass_kg": asdict(mass)}
    markdown = (
        tracker.markdown()
        + "\n"
        + motors.markdown()
        + "\n## The cube\n\n"
        + f"Mass from the still grasp's force balance [g]: {mass.text(1e3, 1)}.\n"
    )
    write_text_atomic(out / "identify.json", json.dumps(found, indent=2) + "\n")
    write_text_atomic(out / "identify.md", markdown)
    print(markdown, end="")
    print(f"written: {out / 'identify.md'}, identify.json")
    return 0
