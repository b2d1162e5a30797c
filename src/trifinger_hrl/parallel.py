"""Ray, the one engine for parallel work: each call of a function is one Ray task.

``run_tasks(function, calls, workers, address)`` runs ``function(*call)`` for every
call and yields ``(index, result)`` as each one ends; ``actor_group`` keeps one object
per worker alive between calls (batched training's workers). Where they run:

- ``address`` (else ``$RAY_ADDRESS``) names an existing Ray cluster, ``HOST:PORT``. The
  tasks go there, and this package travels to the cluster's workers in Ray's runtime
  environment (``py_modules``): the nodes need only its dependencies.
- Otherwise an embedded Ray starts on this machine with ``workers`` CPUs, and stops when
  the work ends. It has no dashboard web page and no authentication token (``RAY_AUTH_MODE`` is
  ``disabled`` unless set otherwise), its workers run at the caller's priority (Ray's
  default is nice 15), and its session files go to a temporary folder that is deleted
  afterwards: nothing is left in the home folder or in ``/tmp/ray``.
- ``workers == 1`` and no cluster: the calls run one after another in this process. This
  is the single-process reference, and it costs no start-up.

Every task asks for one CPU and gets one BLAS / OpenMP thread. On any exception in the
caller's loop (Ctrl-C included) the tasks not yet returned are cancelled, the running
ones killed, and the embedded Ray is stopped.
"""

from __future__ import annotations

import os
import shutil
import socket
import tempfile
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager, nullcontext
from pathlib import Path
from typing import Any

from trifinger_hrl.errors import TrifingerHrlError

PACKAGE_DIR = Path(__file__).resolve().parent  # what a cluster's workers receive
#: every worker's environment: one thread each, as the cores are shared out per task
THREAD_LIMITS = {
    name: "1" for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
}

#: "disabled" for a local session: Ray would otherwise write a token to ~/.ray/auth_token
_TOKEN_MODE = "RAY_AUTH_MODE"
_POLL_S = 0.5  # [s] longest wait for a task before the loop looks for signals again


class ClusterError(TrifingerHrlError, RuntimeError):
    """The Ray cluster named by ``--address`` / ``$RAY_ADDRESS`` cannot be reached."""


def cluster_address(address: str | None = None) -> str | None:
    """``address``, else ``$RAY_ADDRESS``; ``None`` for this machine alone."""
    return address or os.environ.get("RAY_ADDRESS") or None


def local_workers(workers: int | None, tasks: int) -> int:
    """``workers``, by default one per core; never more than ``tasks``, never under 1."""
    return max(1, min(workers or os.cpu_count() or 1, tasks))


def run_tasks(
    function: Callable[..., Any],
    calls: Sequence[tuple],
    workers: int,
    address: str | None = None,
) -> Iterator[tuple[int, Any]]:
    """``(i, function(*calls[i]))`` for every ``i``, in the order the tasks end.

    ``function`` must be importable by name (a module-level function), as Ray's workers
    import it. An exception in a task is raised here, as its own type.
    """
    address = cluster_address(address)
    if address is None and workers <= 1:
        for i, call in enumerate(calls):
            yield i, function(*call)
        return
    if not calls:
        return
    with ray_session(workers, address) as ray:
        remote = ray.remote(num_cpus=1, max_retries=0)(function)
        index_of = {remote.remote(*call): i for i, call in enumerate(calls)}
        pending = list(index_of)
        try:
            while pending:  # short waits: Ctrl-C is seen between two of them
                done, pending = ray.wait(pending, num_returns=1, timeout=_POLL_S)
                for ref in done:
                    yield index_of[ref], ray.get(ref)
        except BaseException:  # Ctrl-C, a task's error, or the caller stopped early
            for ref in pending:
                ray.cancel(ref, force=True)
            raise


class ActorGroup:
    """``count`` instances of one class, each a Ray actor with one CPU or (one worker,
    no cluster) an object in this process; ``call`` runs a method on all of them."""

    def __init__(self, ray, instances: list) -> None:
        self._ray, self._instances = ray, instances

    def __len__(self) -> int:
        return len(self._instances)

    def call(self, method: str, arguments: Sequence[tuple]) -> list:
        """``getattr(instance_i, method)(*arguments[i])`` for every ``i``, in parallel;
        the results in order."""
        if self._ray is None:
            return [getattr(o, method)(*a) for o, a in zip(self._instances, arguments, strict=True)]
        refs = [
            getattr(o, method).remote(*a) for o, a in zip(self._instances, arguments, strict=True)
        ]
        pending = refs
        while pending:  # short waits: Ctrl-C is seen between two of them
            _, pending = self._ray.wait(pending, num_returns=len(pending), timeout=_POLL_S)
        return self._ray.get(refs)


@contextmanager
def actor_group(cls, arguments: tuple, count: int, address: str | None = None):
    """An ``ActorGroup`` of ``count`` instances ``cls(*arguments)``, for the ``with`` block;
    on a cluster (``address``), else on an embedded Ray with ``count`` CPUs."""
    address = cluster_address(address)
    if address is None and count <= 1:
        yield ActorGroup(None, [cls(*arguments) for _ in range(count)])
        return
    with ray_session(count, address) as ray:
        remote = ray.remote(num_cpus=1, max_restarts=0)(cls)
        yield ActorGroup(ray, [remote.remote(*arguments) for _ in range(count)])


def shared_session(workers: int, address: str | None = None):
    """One Ray session for a block of several ``run_tasks`` calls (the ablation's runs),
    so that Ray starts once; a no-op where the calls would run in this process."""
    if cluster_address(address) is None and workers <= 1:
        return nullcontext()
    return ray_session(workers, address)


@contextmanager
def ray_session(workers: int, address: str | None = None):
    """The ``ray`` module, connected: to the cluster at ``address``, else to an embedded
    Ray with ``workers`` CPUs that is stopped on exit. A session that is already
    connected (the caller's own) is used as it is, and left running."""
    if address is None:  # read when ray is first imported, and by the processes it starts
        # (set here, not as a runtime environment: one of those starts a second set of
        # workers, 1.5 s more before the first task on this machine)
        for name, value in {_TOKEN_MODE: "disabled", **THREAD_LIMITS}.items():
            os.environ.setdefault(name, value)
    import ray

    if ray.is_initialized():
        yield ray
        return
    temp_dir = tempfile.mkdtemp(prefix="trifinger_hrl_ray_") if address is None else None
    try:
        if address is None:
            ray.init(
                address="local",
                num_cpus=workers,
                include_dashboard=False,
                logging_level="ERROR",
                _temp_dir=temp_dir,
                # Ray runs workers at nice 15; this session is the user's own foreground
                # work, as the episodes in this process are
                _system_config={"worker_niceness": 0},
            )
        else:
            _connect(ray, address)
        yield ray
    finally:
        ray.shutdown()
        if temp_dir is not None:
            shutil.rmtree(temp_dir, ignore_errors=True)


def _connect(ray, address: str) -> None:
    """Join the cluster at ``address``, shipping this package (its folder) to its workers."""
    check_cluster(address)
    try:
        ray.init(
            address=address,
            logging_level="ERROR",
            runtime_env={"py_modules": [str(PACKAGE_DIR)], "env_vars": THREAD_LIMITS},
        )
    except ConnectionError as err:
        raise ClusterError(
            f"no Ray cluster at {address} ({err}); start one with `ray start --head`, "
            "or leave out --address (and unset RAY_ADDRESS) to run on this machine"
        ) from None


def check_cluster(address: str | None, timeout_s: float = 5.0) -> None:
    """Fail fast where nothing listens at the cluster's ``HOST:PORT`` (``ray.init`` would
    retry for ever); nothing to check for this machine alone."""
    address = cluster_address(address)
    if address is None:
        return
    host, _, port = address.removeprefix("ray://").rpartition(":")
    if not host or not port.isdigit():
        if address == "auto":
            return  # Ray finds a cluster started on this machine, or says it found none
        raise ClusterError(f"--address must be HOST:PORT (or auto), got {address!r}")
    try:
        socket.create_connection((host, int(port)), timeout=timeout_s).close()
    except OSError as err:
        raise ClusterError(
            f"no Ray cluster at {address}: {err}; start one with `ray start --head`, "
            "or leave out --address (and unset RAY_ADDRESS) to run on this machine"
        ) from None
