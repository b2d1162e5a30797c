#!/usr/bin/env python3
"""Challenge entry point: one official episode with the default policy.

    python evaluate_policy.py TRAJECTORY_JSON ACTION_LOG

Runs 120 000 steps of ``trifinger_hrl.load_policy("default")`` on
``trifinger_simulation.TriFingerPlatform`` and writes the platform's action log to
ACTION_LOG, as ``move_cube_on_trajectory evaluate_and_check`` expects. A bad
trajectory gets one line on stderr and exit code 2; no episode starts and no
file is written.
"""

import os
import sys
from pathlib import Path

EXIT_BAD_INPUT = 2
_REPO = Path(__file__).resolve().parent
_VENV = _REPO / ".venv"
_VENV_PYTHON = _VENV / "bin" / "python"

try:
    import trifinger_hrl  # noqa: F401
except ImportError:
    # The official runner calls plain `python3`; use the project's venv if it exists.
    if _VENV_PYTHON.is_file() and Path(sys.prefix).resolve() != _VENV.resolve():
        os.execv(str(_VENV_PYTHON), [str(_VENV_PYTHON), __file__, *sys.argv[1:]])
    raise

from trifinger_hrl import load_policy, make_platform  # noqa: E402
from trifinger_hrl.platform.safety import SIMULATION_SAFETY  # noqa: E402
from trifinger_hrl.runtime.episode import run_episode  # noqa: E402
from trifinger_hrl.task import InvalidTrajectoryError, load_trajectory  # noqa: E402


def main(argv: list[str]) -> int:
    if len(argv) != 3:
        print("usage: evaluate_policy.py TRAJECTORY_JSON ACTION_LOG", file=sys.stderr)
        return EXIT_BAD_INPUT
    _, trajectory_arg, log_arg = argv
    try:
        trajectory = load_trajectory(trajectory_arg)
    except InvalidTrajectoryError as err:
        print(f"evaluate_policy.py: invalid trajectory: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    log_path = Path(log_arg)
    if not log_path.parent.is_dir():
        print(
            f"evaluate_policy.py: folder for the action log does not exist: {log_path.parent}",
            file=sys.stderr,
        )
        return EXIT_BAD_INPUT

    platform = make_platform("pybullet")
    result = run_episode(
        load_policy("default"), trajectory, platform, safety_config=SIMULATION_SAFETY
    )
    platform.store_action_log(str(log_path))
    print(f"score: {result.score:.1f}  ({result.wall_s:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
