"""What Ray's embedded session costs before the first episode, beside a process pool.

``bench_engine(workers)`` times, in one run: the start of an embedded Ray session
(``parallel.ray_session``), one task per worker (each imports the episode code, as an
episode task does, and holds its worker for ``HOLD_S`` so that every worker starts),
and the session's stop; then the same tasks on a spawned ``ProcessPoolExecutor`` (the
pool that Ray replaced), as the baseline.
"""

from __future__ import annotations

import multiprocessing
import os
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

from trifinger_hrl.parallel import ray_session, run_tasks

HOLD_S = 0.5  # [s] each task keeps its worker busy this long


def _start_worker() -> int:
    """A task's start-up: the imports of an episode task; the worker's process id."""
    import trifinger_hrl.evaluation.evaluate  # noqa: F401

    time.sleep(HOLD_S)
    return os.getpid()


@dataclass(frozen=True)
class EngineTimes:
    workers: int
    ray_start_s: float  # ray.init of the embedded session
    ray_tasks_s: float  # one task per worker, submitted until the last returned
    ray_stop_s: float  # ray.shutdown
    ray_processes: int  # distinct worker processes that ran the tasks
    pool_s: float  # the same tasks on a spawned process pool, from its start to its stop

    def table(self) -> str:
        ray_total = self.ray_start_s + self.ray_tasks_s + self.ray_stop_s
        rows = [
            f"bench engine: {self.workers} workers, one task each (episode imports, "
            f"then {HOLD_S:g} s held); both measured in this run",
            f"{'':34s}{'[s]':>8s}",
            f"{'Ray: start (ray.init)':34s}{self.ray_start_s:8.2f}",
            f"{'Ray: tasks, first to last':34s}{self.ray_tasks_s:8.2f}",
            f"{'Ray: stop (ray.shutdown)':34s}{self.ray_stop_s:8.2f}",
            f"{'Ray: in all':34s}{ray_total:8.2f}",
            f"{'process pool (spawn): in all':34s}{self.pool_s:8.2f}",
            f"Ray's tasks ran in {self.ray_processes} worker processes",
        ]
        return "\n".join(rows)


def bench_engine(workers: int) -> EngineTimes:
    """Time Ray's embedded session and a process pool on ``workers`` identical tasks."""
    calls = [()] * workers
    start = time.perf_counter()
    with ray_session(workers):
        started = time.perf_counter()
        pids = {pid for _, pid in run_tasks(_start_worker, calls, workers)}
        ran = time.perf_counter()
    stopped = time.perf_counter()
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=context) as pool:
        for future in [pool.submit(_start_worker) for _ in calls]:
            future.result()
    pooled = time.perf_counter()
    return EngineTimes(
        workers=workers,
        ray_start_s=started - start,
        ray_tasks_s=ran - started,
        ray_stop_s=stopped - ran,
        ray_processes=len(pids),
        pool_s=pooled - stopped,
    )
