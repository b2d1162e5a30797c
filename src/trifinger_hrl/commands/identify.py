"""``trifinger-hrl identify``: the camera, the tracker, the motors and the cube, from
tick logs, and randomization ranges around them (``dr.json``)."""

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
    from trifinger_hrl.diagnostics.identify_friction import friction_lower_bound
    from trifinger_hrl.diagnostics.identify_motors import identify_motors
    from trifinger_hrl.diagnostics.identify_ranges import identified_ranges
    from trifinger_hrl.runtime.tick_log import load_tick_log

    logs = [load_tick_log(path) for path in args.logs]  # every log readable before any work
    tracker = identify(logs)
    motors = identify_motors(logs)
    mass = cube_mass(logs)
    friction = friction_lower_bound(logs)
    ranges, kept = identified_ranges(tracker, motors, mass, friction)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    found = {
        "tracker": tracker.as_dict(),
        "motors": asdict(motors),
        "cube_mass_kg": asdict(mass),
        "tip_cube_friction": asdict(friction),
    }
    markdown = (
        tracker.markdown()
        + "\n"
        + motors.markdown()
        + "\n## The cube\n\n"
        + f"Mass from the still grasp's force balance [g]: {mass.text(1e3, 1)}.\n\n"
        + f"Tip–cube friction coefficient, from the held contacts: {friction.text()}.\n"
        + "\n## Randomization ranges (`dr.json`)\n\n"
        + "For `train --dr-ranges dr.json` and `evaluate --dynamics dr.json`. "
        + "Kept from the training ranges:\n\n"
        + "".join(f"- {note}\n" for note in kept)
    )
    write_text_atomic(out / "identify.json", json.dumps(found, indent=2) + "\n")
    write_text_atomic(out / "identify.md", markdown)
    write_text_atomic(out / "dr.json", ranges.to_json())
    print(markdown, end="")
    print(f"written: {out / 'identify.md'}, identify.json, dr.json")
    return 0
