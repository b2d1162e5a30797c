"""Which code produced a result: the git commit of this package's source.

A record written by a long study (``sweep``) carries the commit, so that a later run
can tell whether a record came from the same code. The commit is read with ``git``
from the folder this module lives in; a source tree with uncommitted changes to the
package is marked ``+dirty``, and a package installed without its repository has none.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent


def _git(folder: Path, *args: str) -> str | None:
    try:
        done = subprocess.run(
            ["git", "-C", str(folder), *args], capture_output=True, text=True, timeout=30
        )
    except (OSError, subprocess.TimeoutExpired):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


def code_commit(folder: Path = PACKAGE_DIR) -> str | None:
    """``HEAD``'s hash of the repository holding ``folder``, with ``+dirty`` where tracked
    files under ``folder`` differ from it; None outside a git repository."""
    head = _git(folder, "rev-parse", "HEAD")
    if head is None:
        return None
    changed = _git(folder, "status", "--porcelain", "--untracked-files=no", "--", ".")
    return head + ("+dirty" if changed else "")
