"""The one place that imports ``trifinger_simulation``.

Importing it pulls in the old ``gym`` package and ``pybullet``, both of which print
on stderr, so the import happens here inside ``quiet.silenced_stderr``. Everything
else in the package takes the official modules from here.
"""

from trifinger_hrl.quiet import silenced_stderr

with silenced_stderr():
    import pybullet  # noqa: F401  (prints its build time on import)
    import trifinger_simulation
    from trifinger_simulation import TriFingerPlatform, trifingerpro_limits
    from trifinger_simulation.tasks import move_cube
    from trifinger_simulation.tasks import move_cube_on_trajectory as mct
    from trifinger_simulation.tasks.move_cube_on_trajectory import replay_action_log

#: The ranges that weight the official cost's xy and z errors [m] (``move_cube.
#: evaluate_state``). trifinger_simulation keeps them private; this is the one place that
#: reads them, and tests/test_task.py checks that they still exist and that
#: ``task.step_costs`` built on them equals the official function.
COST_RANGE_XY_M = move_cube._ARENA_RADIUS * 2
COST_RANGE_Z_M = move_cube._max_height

__all__ = [
    "COST_RANGE_XY_M",
    "COST_RANGE_Z_M",
    "TriFingerPlatform",
    "mct",
    "move_cube",
    "replay_action_log",
    "trifinger_simulation",
    "trifingerpro_limits",
]
