"""Record the commands of short episodes, to check that a refactor changed nothing.

    python tests/record_commands.py record OUT.npz [--steps 6000] [--seed 3]
    python tests/record_commands.py compare BEFORE.npz AFTER.npz

``record`` runs ``heuristic`` and ``sac`` on PyBullet and MuJoCo (nominal dynamics,
``sample_trajectory(seed)``) and stores every tick's commanded torque and joint
targets, and the score. ``compare`` says, array by array, whether two recordings are
bit-identical (NaN equal to NaN) and prints the largest difference where not.
Run ``record`` on each commit (for example in a ``git worktree``) and compare.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

POLICIES = ("heuristic", "sac")
BACKENDS = ("pybullet", "mujoco")


def record(path: str, steps: int, seed: int) -> None:
    import trifinger_hrl
    from trifinger_hrl.evaluation.tick_log import TickLogger
    from trifinger_hrl.platform.safety import SIMULATION_SAFETY
    from trifinger_hrl.runtime.episode import run_episode
    from trifinger_hrl.task import sample_trajectory

    arrays = {}
    for backend in BACKENDS:
        for name in POLICIES:
            log = TickLogger(steps)
            result = run_episode(
                trifinger_hrl.load_policy(name),
                sample_trajectory(seed),
                trifinger_hrl.make_platform(backend),
                steps,
                on_tick=log,
                safety_config=SIMULATION_SAFETY,
            )
            logged = log.arrays()
            arrays[f"{backend}_{name}_torque"] = logged["command_torque"]
            arrays[f"{backend}_{name}_position"] = logged["command_position"]
            arrays[f"{backend}_{name}_score"] = np.array(result.score)
            print(f"{backend:8s} {name:10s} score {result.score:.4f}", flush=True)
    np.savez(path, **arrays)
    print(f"written: {path}")


def compare(before: str, after: str) -> bool:
    a, b = np.load(before), np.load(after)
    same = sorted(a.files) == sorted(b.files)
    for key in sorted(a.files):
        if key not in b.files:
            print(f"{key}: missing in {after}")
            continue
        if np.array_equal(a[key], b[key], equal_nan=True):
            print(f"{key}: bit-identical")
        else:
            same = False
            print(f"{key}: differs, largest |difference| {np.nanmax(np.abs(a[key] - b[key])):.3g}")
    return same


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    rec = sub.add_parser("record")
    rec.add_argument("out")
    rec.add_argument("--steps", type=int, default=6000)
    rec.add_argument("--seed", type=int, default=3)
    cmp_ = sub.add_parser("compare")
    cmp_.add_argument("before")
    cmp_.add_argument("after")
    args = parser.parse_args(argv)
    if args.command == "record":
        record(args.out, args.steps, args.seed)
        return 0
    return 0 if compare(args.before, args.after) else 1


if __name__ == "__main__":
    sys.exit(main())
