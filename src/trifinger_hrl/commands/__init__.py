"""The commands of ``trifinger-hrl``, one module each (``cli`` lists them).

A command module has ``add_arguments(parser)`` and ``run(args) -> int``; it imports the
simulators, plots and trainers inside ``run``, so that the robot's core install (no
extras) builds the whole parser. ``common`` holds what the commands share.
"""
