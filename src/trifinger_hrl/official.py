"""The one place that imports ``trifinger_simulation``.

Importing it pulls in the old ``gym`` package, which prints a multi-line notice
on stderr, and ``pybullet``, which prints its build time from C. Command-line
tools promise a single line on stderr for bad input, so the import happens here
with stderr silenced, at the file-descriptor level. Everything else in the
package takes the official modules from here.
"""

import contextlib
import io
import os
import sys


@contextlib.contextmanager
def _silenced_stderr():
    sys.stderr.flush()
    saved_fd = os.dup(2)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 2)
            with contextlib.redirect_stderr(io.StringIO()):
                yield
    finally:
        os.dup2(saved_fd, 2)
        os.close(saved_fd)


with _silenced_stderr():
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
