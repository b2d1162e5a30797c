"""Silence stderr at the file-descriptor level while noisy third-party modules import.

The old ``gym`` package (pulled in by ``trifinger_simulation`` and imported by
``stable_baselines3`` when present) prints a multi-line notice, and ``pybullet``
prints its build time from C. Command-line tools promise a single line on stderr
for bad input, so such imports happen inside ``silenced_stderr()``. Exceptions
still propagate; only their import-time chatter is dropped.
"""

import contextlib
import io
import os
import sys


@contextlib.contextmanager
def silenced_stderr():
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
