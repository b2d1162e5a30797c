"""Re-score an action log with the official ``replay_action_log``.

The official function re-simulates every logged action, checks every robot and
object state bit for bit, prints to stdout and calls ``sys.exit`` or raises on a
mismatch. This wrapper captures all of that into a ``ReplayResult``.
"""

from __future__ import annotations

import contextlib
import io
import time
from dataclasses import dataclass
from pathlib import Path

from trifinger_hrl.official import replay_action_log
from trifinger_hrl.task import Trajectory


@dataclass(frozen=True)
class ReplayResult:
    verified: bool  # every step matched the re-simulation
    score: float | None  # the official accumulated reward, None if rejected
    message: str  # why it was rejected, or "Passed."
    wall_s: float


def replay_log(log_path: str | Path, trajectory: Trajectory) -> ReplayResult:
    """Replay ``log_path`` against ``trajectory`` with the official checker."""
    log_path = Path(log_path)
    if not log_path.is_file():
        return ReplayResult(False, None, f"action log not found: {log_path}", 0.0)
    captured = io.StringIO()
    start = time.perf_counter()
    try:
        with contextlib.redirect_stdout(captured), contextlib.redirect_stderr(captured):
            score = replay_action_log.replay_action_log(str(log_path), trajectory.to_official())
    except SystemExit:
        lines = [line for line in captured.getvalue().splitlines() if line.strip()]
        return ReplayResult(False, None, " ".join(lines[-3:]), time.perf_counter() - start)
    except (AssertionError, ValueError, OSError, EOFError, KeyError) as err:
        return ReplayResult(
            False, None, f"{type(err).__name__}: {err}".strip(), time.perf_counter() - start
        )
    return ReplayResult(True, float(score), "Passed.", time.perf_counter() - start)
