"""``trifinger-hrl``: the command line, a table of commands, one module each in
``trifinger_hrl.commands`` (imported only to build the parser, and each imports its
simulators, plots and trainers only when it runs: the robot's core install runs it).

Bad input (a trajectory, a policy name, a path) gets one line on stderr and exit
code 2, before any episode starts or any file is written; a missing extra, exit code 3.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from trifinger_hrl.commands.common import CliInputError, check_shared
from trifinger_hrl.errors import TrifingerHrlError
from trifinger_hrl.extras import missing_extra_message

__all__ = ["COMMANDS", "EXIT_BAD_INPUT", "EXIT_MISSING_EXTRA", "CliInputError", "main"]

EXIT_BAD_INPUT = 2
EXIT_MISSING_EXTRA = 3

#: (name, module in ``trifinger_hrl.commands``, one-line help), in the order of ``--help``
COMMANDS = (
    ("demo", "demo", "one seeded episode with a plot and a video"),
    ("evaluate", "evaluate", "the official protocol: episodes, logs, replay, report"),
    ("rollout", "rollout", "episodes on MuJoCo in batches run in lockstep"),
    ("robustness", "robustness", "score map over cube mass × cube friction × tracking noise"),
    ("arena-map", "arena_map", "segment cost against goal radius and height"),
    ("drops", "drops", "when the cube was lost: re-lifts, moves, carries"),
    ("grasp-trace", "grasp_trace", "MuJoCo episodes sampled: the cube's turn, moves, touches"),
    ("startup", "startup", "the first seconds of MuJoCo episodes: approach, touch, lift, cost"),
    ("plan-cost", "plan_cost", "what the carry plan alone costs, with perfect tracking"),
    ("compare", "compare", "two runs paired by trajectory seed: the difference"),
    ("ablation", "ablation", "TP / TP+CP / TP+CP+DR, nominal and perturbed"),
    ("sweep", "sweep", "variants × training seeds on MuJoCo, with bootstrap intervals (Ray)"),
    ("replay", "replay", "re-score an action log with the official replay"),
    ("run", "run", "one episode on the real robot (or --backend pybullet)"),
    ("plot-log", "plot_log", "draw a tick log written by run"),
    ("identify", "identify", "the camera's delay and rate, the tracker's noise, from tick logs"),
    ("bench", "bench", "timings: a tick, the backends, a lockstep batch, the Ray engine"),
    ("calibrate", "calibrate", "MuJoCo against PyBullet on the same commands"),
    ("capacity", "capacity", "what the torque limits let the fingers hold: map, margins"),
    ("regrasp-table", "regrasp_table", "the re-grasp contacts' capacities: build, check, plot"),
    ("train", "train", "train the SAC contact planner (resumable)"),
    ("export-actor", "export_actor", "a SAC model's actor as .npz, for running without torch"),
    ("figures", "figures", "quintic and contact-space figures"),
)


def _module(name: str):
    return importlib.import_module(f"trifinger_hrl.commands.{name}")


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The whole parser (``--help``, ``cli_reference``), or with ``only`` the parser of
    that one command (``main``: it imports one command module)."""
    parser = argparse.ArgumentParser(prog="trifinger-hrl", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, module_name, help_text in COMMANDS:
        if only is not None and name != only:
            continue
        module = _module(module_name)
        command = sub.add_parser(name, help=help_text, description=help_text)
        module.add_arguments(command)
        command.set_defaults(func=module.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    names = {name for name, _, _ in COMMANDS}
    args = build_parser(argv[0] if argv and argv[0] in names else None).parse_args(argv)
    command = " ".join(filter(None, (args.command, getattr(args, "mode", None))))
    try:
        check_shared(args)
        return args.func(args)
    except TrifingerHrlError as err:  # bad input or a missing resource, in one line
        print(f"trifinger-hrl {command}: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except ImportError as err:
        message = missing_extra_message(err)
        if message is None:
            raise
        print(f"trifinger-hrl {command}: error: {message}", file=sys.stderr)
        return EXIT_MISSING_EXTRA
    except KeyboardInterrupt:
        print(f"trifinger-hrl {command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
