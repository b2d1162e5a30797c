"""A slow contact search beside the 1 kHz tick, which never waits for it.

The re-grasp search after a drop (``strong_regrasp.StrongestContacts``: an inverse
kinematics and a linear programme per candidate, 0.2–0.4 s for 64) is far longer than a
tick. ``DeferredSearch`` starts it as soon as the re-grasp's planned contacts are known,
while the fingers release the cube and it settles, and the re-grasp takes its answer
only if the answer is there when the approach begins; otherwise the planner's contacts.
An answer is also dropped if the cube has moved or turned since the search began
(``MAX_MOVE_M``, ``MAX_TURN_RAD``): it was chosen for another pose. So the search
follows the cube while it falls and rolls: ``follow`` restarts it for the pose a
confident camera frame shows, whenever that pose is that far from the one searched.

When an answer counts as there depends on the clock:

- ``SimulatedLatency(latency_s)`` (simulation): the search runs at once, since simulated
  time waits for it, but its answer counts as arriving ``latency_s`` of episode time
  after the start. Declare a latency at least the search's measured p99, so that a
  simulated score does not assume an instant answer; the episode stays deterministic.
- ``WorkerProcess`` (the robot): the search runs in a process of its own, so the tick
  thread keeps the interpreter (a thread would share it: Python switches threads every
  5 ms, five ticks). The answer is there once the process has returned it. A search
  that fails gives no answer, never an exception in the tick.

One ``DeferredSearch`` serves N episodes (``episode`` indexes them), in the batched
and in the one-row path alike.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np

from trifinger_hrl.geometry import Contacts
from trifinger_hrl.skills.grasp_and_carry import CubeView

#: an answer is dropped if the cube moved farther than this since its search began [m]
MAX_MOVE_M = 0.02
#: … or turned further than this about the vertical [rad]
MAX_TURN_RAD = 0.2

Search = Callable[[Contacts, CubeView], Contacts]  # (planned, view) → the contacts to take


@dataclass
class _Pending:
    view: CubeView  # the pose the search was started for
    ready_s: float  # SimulatedLatency: episode time from which the answer counts
    answer: Contacts | None = None  # SimulatedLatency: computed at the start
    future: Future | None = None  # WorkerProcess


class SimulatedLatency:
    """Runs the search at once; its answer counts from ``latency_s`` after the start."""

    def __init__(self, search: Search, latency_s: float) -> None:
        if not latency_s >= 0.0:
            raise ValueError(f"latency_s must be ≥ 0, got {latency_s}")
        self.search, self.latency_s = search, latency_s

    def start(self, planned: Contacts, view: CubeView, time_s: float) -> _Pending:
        return _Pending(view, time_s + self.latency_s, answer=self.search(planned, view))

    def answer(self, pending: _Pending, time_s: float) -> Contacts | None:
        return pending.answer if time_s >= pending.ready_s else None

    def drop(self, pending: _Pending) -> None:
        pass

    def close(self) -> None:
        pass


class WorkerProcess:
    """Runs the search in one worker process, built once by ``make_search()`` there."""

    def __init__(self, make_search: Callable[[], Search]) -> None:
        self._pool = ProcessPoolExecutor(1, initializer=_install, initargs=(make_search,))
        # the pool starts its process at the first submit: here, before the loop, not at
        # the first drop (a fork of the whole simulator process, inside a tick)
        self._pool.submit(_ready).result()

    def start(self, planned: Contacts, view: CubeView, time_s: float) -> _Pending:
        return _Pending(view, time_s, future=self._pool.submit(_run, planned, view))

    def answer(self, pending: _Pending, time_s: float) -> Contacts | None:
        future = pending.future
        if not future.done() or future.cancelled() or future.exception() is not None:
            return None
        return future.result()

    def drop(self, pending: _Pending) -> None:
        """A search no longer wanted: cancelled if the worker has not begun it."""
        pending.future.cancel()

    def close(self) -> None:
        self._pool.shutdown(wait=False, cancel_futures=True)


_worker_search: Search | None = None  # the worker process's own search


def _install(make_search: Callable[[], Search]) -> None:
    global _worker_search
    _worker_search = make_search()


def _ready() -> bool:
    return _worker_search is not None


def _run(planned: Contacts, view: CubeView) -> Contacts:
    return _worker_search(planned, view)


class DeferredSearch:
    """One pending search per episode, on ``clock`` (``SimulatedLatency`` or
    ``WorkerProcess``)."""

    def __init__(self, clock: SimulatedLatency | WorkerProcess, n: int = 1) -> None:
        self.clock = clock
        self._pending: list[_Pending | None] = [None] * n
        self.started = np.zeros(n, dtype=int)  # searches started per episode
        self.taken = np.zeros(n, dtype=int)  # answers taken (in time, for the same pose)
        self.late = np.zeros(n, dtype=int)  # searches with no answer when it was wanted
        self.moved = np.zeros(n, dtype=int)  # answers dropped: the cube moved or turned
        self.restarted = np.zeros(n, dtype=int)  # searches begun again for a new pose
        self.pending = np.zeros(n, dtype=bool)  # (N,) a search waits to be taken

    def start(self, episode: int, planned: Contacts, view: CubeView, time_s: float) -> None:
        """Begin the search for ``episode``'s next grasp; a search still pending is dropped."""
        self._replace(episode, self.clock.start(planned, view, time_s))
        self.started[episode] += 1

    def follow(self, episode: int, planned: Contacts, view: CubeView, time_s: float) -> None:
        """Begin ``episode``'s pending search again for ``view`` (a confident frame's pose)
        if the cube has moved or turned off the pose searched; else nothing."""
        pending = self._pending[episode]
        if pending is not None and not _same_pose(pending.view, view):
            self._replace(episode, self.clock.start(planned, view, time_s))
            self.restarted[episode] += 1

    def _replace(self, episode: int, pending: _Pending) -> None:
        if self._pending[episode] is not None:
            self.clock.drop(self._pending[episode])
        self._pending[episode] = pending
        self.pending[episode] = True

    def take(self, episode: int, view: CubeView, time_s: float) -> Contacts | None:
        """The answer for ``episode`` if it is there at ``time_s`` and was searched for a
        pose near ``view``'s; None otherwise. Either way the search is spent."""
        pending, self._pending[episode] = self._pending[episode], None
        self.pending[episode] = False
        if pending is None:
            return None
        answer = self.clock.answer(pending, time_s)
        if answer is None:
            self.late[episode] += 1
            return None
        if not _same_pose(pending.view, view):
            self.moved[episode] += 1
            return None
        self.taken[episode] += 1
        return answer

    def close(self) -> None:
        self.clock.close()


def _same_pose(searched: CubeView, now: CubeView) -> bool:
    """Near enough that the answer still fits. The yaws are reduced modulo 90°, and
    contacts are placed in the frame of that reduced yaw: a turn across the reduction's
    boundary moves every contact to another face, so it counts as the ~90° it reads."""
    moved_m = float(np.linalg.norm(now.position_world_m - searched.position_world_m))
    return moved_m <= MAX_MOVE_M and abs(now.yaw_rad - searched.yaw_rad) <= MAX_TURN_RAD
