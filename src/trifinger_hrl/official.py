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

__all__ = [
    "TriFingerPlatform",
    "mct",
    "move_cube",
    "replay_action_log",
    "trifinger_simulation",
    "trifingerpro_limits",
]
