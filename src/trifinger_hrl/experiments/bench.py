"""Control cost per 1 kHz tick beside the simulator's own step, measured in one run.

Every tick is timed twice with ``perf_counter``: the platform step (the official
platform's ``append_desired_action`` and observation calls) and the control tick (the
rest of the loop's tick: the observations as arrays, the safety layer around the
policy, the command as the platform's ``Action``). Both run
in the same process at the same time, so machine noise affects them alike and
their ratio is meaningful. ``bench_backends`` times PyBullet and MuJoCo the same
way, their loops taking turns, beside MuJoCo's batched loop with one episode
(``rollout --batch 1``); its loop speed is the loop's whole wall time, which also
holds each loop's own bookkeeping (the scored pose, the saturation counts).
``bench_batch`` times N MuJoCo episodes in lockstep (``run_batch``) and, every
``TURN_TICKS``, ``mj_step`` alone on copies of the same episodes' states: the physics'
own cost, the ceiling of any controller.
"""

from __future__ import annotations

import copy
import time
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from trifinger_hrl.planner.policies import HoldPolicy, load_policy
from trifinger_hrl.platform.factory import SIMULATORS, make_platform
from trifinger_hrl.platform.randomized import DynamicsSample
from trifinger_hrl.platform.safety import SIMULATION_SAFETY
from trifinger_hrl.runtime.batch import BatchLoop, Tick, TickTimer, run_batch
from trifinger_hrl.runtime.episode import episode_loop
from trifinger_hrl.task import Trajectory

TURN_TICKS = 1000  # loops timed side by side take turns this often
BATCH_OF_ONE = "mujoco-batch-1"  # bench backends' row for the batched loop with N = 1


@dataclass(frozen=True)
class TickTimes:
    mean_us: float
    median_us: float
    p99_us: float
    max_us: float

    @classmethod
    def of(cls, seconds: np.ndarray) -> TickTimes:
        us = seconds * 1e6
        return cls(
            float(us.mean()), float(np.median(us)), float(np.percentile(us, 99)), float(us.max())
        )


@dataclass(frozen=True)
class BenchResult:
    policy: str
    ticks: int
    policy_tick: TickTimes
    simulator_step: TickTimes
    title: str = "bench"  # what was timed, the table's first words
    control_label: str = "control tick"
    notes: tuple[str, ...] = ()  # lines after the table (the episode's drops, searches)

    @property
    def mean_ratio(self) -> float:
        return self.policy_tick.mean_us / self.simulator_step.mean_us

    @property
    def median_ratio(self) -> float:
        return self.policy_tick.median_us / self.simulator_step.median_us

    def table(self) -> str:
        rows = [
            f"{self.title}: policy '{self.policy}', {self.ticks} ticks",
            f"{'':26s}{'mean [us]':>10s}{'median [us]':>12s}{'p99 [us]':>10s}{'max [us]':>10s}",
        ]
        for name, times in (
            (self.control_label, self.policy_tick),
            ("simulator step", self.simulator_step),
        ):
            rows.append(
                f"{name:26s}{times.mean_us:10.1f}{times.median_us:12.1f}{times.p99_us:10.1f}"
                f"{times.max_us:10.0f}"
            )
        rows.append(
            f"ratio control/simulator: mean {self.mean_ratio:.3f}, median {self.median_ratio:.3f}"
        )
        return "\n".join([*rows, *self.notes])


SLOW_TICK_S = 1e-3  # ``bench_policy`` counts the control ticks longer than this


def bench_policy(
    policy_name: str,
    trajectory: Trajectory,
    ticks: int,
    progress: bool = True,
    *,
    settings: tuple[str, ...] = (),
    dynamics: DynamicsSample | None = None,
    worker_search: bool = False,
) -> BenchResult:
    """The loop's control tick beside PyBullet's step, on ``dynamics`` (None: nominal).

    ``worker_search`` runs the policy's re-grasp search in a worker process, as ``./run``
    does on the robot (it needs ``regrasp_candidates`` in ``settings``); the notes then
    count the searches, and every tick longer than ``SLOW_TICK_S`` is counted, so that
    a tick that waited for a search would show."""
    loop = _episode_loop("pybullet", policy_name, trajectory, ticks, settings, dynamics)
    policy = loop.loop.policy
    if worker_search:
        if getattr(policy, "search", None) is None:
            raise ValueError("a worker search needs a policy with regrasp_candidates set")
        policy.search_in_worker()
    try:
        _advance_in_turns([loop], ticks, progress)
    finally:
        if worker_search:
            policy.search.close()
    slow = int((loop.control_s > SLOW_TICK_S).sum())
    notes = [f"drops: {policy.drops}; control ticks over {SLOW_TICK_S * 1e3:g} ms: {slow}"]
    search = getattr(policy, "search", None)
    if search is not None:
        notes.append(
            f"re-grasp searches ({'worker process' if worker_search else 'simulated latency'}):"
            f" started {search.started.sum()}, restarted {search.restarted.sum()}, taken "
            f"{search.taken.sum()}, late {search.late.sum()}, for another pose "
            f"{search.moved.sum()}"
        )
    return BenchResult(
        policy_name,
        ticks,
        TickTimes.of(loop.control_s),
        TickTimes.of(loop.platform_s),
        notes=tuple(notes),
    )


API_DYNAMICS = "perturbed"  # ``bench api`` runs on this seed's draw of these dynamics


def bench_api(
    policy_name: str, trajectory: Trajectory, ticks: int, seed: int, progress: bool = True
) -> BenchResult:
    """The public API's loop, as a user writes it (``docs/commands.md``), on PyBullet with
    trajectory ``seed``'s draw of the perturbed dynamics: per tick, the time of
    ``policy.act`` and ``to_platform_action`` beside the platform's own calls
    (``append_desired_action`` and the two observations). No safety layer and no loop
    bookkeeping: this is what a team's own loop on the robot would pay for the policy."""
    from trifinger_hrl.evaluation.dynamics import episode_dynamics
    from trifinger_hrl.platform.command import to_platform_action

    platform = make_platform("pybullet", episode_dynamics(API_DYNAMICS, seed))
    policy = load_policy(policy_name)
    policy.reset(trajectory)
    control_s, platform_s = np.zeros(ticks), np.zeros(ticks)
    clock = time.perf_counter
    action = to_platform_action(platform, policy.act(0, *_observed(platform, 0)))
    for k in tqdm(range(ticks), unit="tick", unit_scale=True, disable=not progress):
        start = clock()
        t = platform.append_desired_action(action)
        robot_observation, camera_observation = _observed(platform, t)
        mid = clock()
        action = to_platform_action(platform, policy.act(t, robot_observation, camera_observation))
        control_s[k], platform_s[k] = clock() - mid, mid - start
    return BenchResult(
        policy_name,
        ticks,
        TickTimes.of(control_s),
        TickTimes.of(platform_s),
        title=f"bench api ({API_DYNAMICS} PyBullet, seed {seed})",
        control_label="act + to_platform_action",
    )


def _observed(platform, t: int):
    return platform.get_robot_observation(t), platform.get_camera_observation(t)


@dataclass(frozen=True)
class BackendThroughput:
    """Mean cost of one 1 kHz step on one backend; steps/s are throughputs (1 / mean)."""

    backend: str
    ticks: int
    platform_mean_us: float  # append_desired_action + reading the observations
    control_mean_us: float  # safety layer + policy.act + to_platform_action
    loop_mean_us: float  # the whole tick: the loop's wall time ÷ ticks (bookkeeping included)
    bare_platform_mean_us: float | None  # the platform alone, holding still (None: not timed)

    @property
    def loop_steps_per_s(self) -> float:
        return 1e6 / self.loop_mean_us

    @property
    def bare_steps_per_s(self) -> float | None:
        return None if self.bare_platform_mean_us is None else 1e6 / self.bare_platform_mean_us


class _TimedLoop:
    """An episode loop (a ``FrontendBatch``'s, or MuJoCo's batched platform of one) with its
    ``TickTimer``, advanced in chunks so that loops can take turns; ``wall_s`` is the
    time spent in its turns, every part of its ticks included."""

    def __init__(self, loop, timer: TickTimer) -> None:
        self.loop, self.timer = loop, timer
        self.wall_s = 0.0

    @property
    def platform_s(self) -> np.ndarray:
        return self.timer.platform_s

    @property
    def control_s(self) -> np.ndarray:
        return self.timer.control_s

    def advance(self, ticks: int) -> None:
        start = time.perf_counter()
        self.loop.run(stop_k=self.loop.k + ticks)
        self.wall_s += time.perf_counter() - start


def _episode_loop(
    kind: str,
    policy_name: str | None,
    trajectory: Trajectory,
    ticks: int,
    settings: tuple[str, ...] = (),
    dynamics: DynamicsSample | None = None,
) -> _TimedLoop:
    """One official-interface platform's loop; without a policy the platform holds still."""
    policy = HoldPolicy() if policy_name is None else load_policy(policy_name, settings)
    timer = TickTimer(ticks)
    loop = episode_loop(
        policy,
        trajectory,
        make_platform(kind, dynamics),
        ticks + 1,  # the last step of an episode sends no command: time one more
        safety_config=SIMULATION_SAFETY,
        timer=timer,
    )
    return _TimedLoop(loop, timer)


def _batch_of_one(policy_name: str, trajectory: Trajectory, ticks: int) -> _TimedLoop:
    """MuJoCo's batched loop with one episode (``BatchLoop`` on a ``BatchedMujocoPlatform``
    of N = 1), as ``rollout --batch 1`` runs it."""
    from trifinger_hrl.control.finger_chain import ClosedFormKinematics
    from trifinger_hrl.platform.mujoco_batch import BatchedMujocoPlatform

    timer = TickTimer(ticks)
    loop = BatchLoop(
        load_policy(policy_name, n=1, kinematics=ClosedFormKinematics()),
        [trajectory],
        BatchedMujocoPlatform([None]),
        ticks + 1,  # the last tick sends no command: time one more
        safety_config=SIMULATION_SAFETY,
        timer=timer,
    )
    return _TimedLoop(loop, timer)


def _advance_in_turns(loops: list[_TimedLoop], ticks: int, progress: bool) -> None:
    """Run every loop for ``ticks``, taking turns every ``TURN_TICKS``."""
    bar = tqdm(total=len(loops) * ticks, unit="tick", unit_scale=True, disable=not progress)
    done = 0
    while done < ticks:
        n = min(TURN_TICKS, ticks - done)
        for loop in loops:
            loop.advance(n)
            bar.update(n)
        done += n
    bar.close()


def bench_backends(
    policy_name: str, trajectory: Trajectory, ticks: int, progress: bool = True
) -> list[BackendThroughput]:
    """Both simulator backends with the controller in the loop, in one process, and
    MuJoCo's batched loop with one episode (``BATCH_OF_ONE``).

    The loops take turns every ``TURN_TICKS`` (and the bare platforms, which only
    hold still, likewise), so machine noise falls on all of them alike.
    """
    loops = {name: _episode_loop(name, policy_name, trajectory, ticks) for name in SIMULATORS}
    bare = {name: _episode_loop(name, None, trajectory, ticks) for name in SIMULATORS}
    batch = _batch_of_one(policy_name, trajectory, ticks)
    _advance_in_turns([*loops.values(), batch, *bare.values()], ticks, progress)
    return [
        *(_throughput(name, ticks, loops[name], bare[name]) for name in SIMULATORS),
        _throughput(BATCH_OF_ONE, ticks, batch, None),
    ]


def _throughput(
    name: str, ticks: int, loop: _TimedLoop, bare: _TimedLoop | None
) -> BackendThroughput:
    return BackendThroughput(
        backend=name,
        ticks=ticks,
        platform_mean_us=loop.platform_s.mean() * 1e6,
        control_mean_us=loop.control_s.mean() * 1e6,
        loop_mean_us=loop.wall_s / ticks * 1e6,
        bare_platform_mean_us=None if bare is None else bare.platform_s.mean() * 1e6,
    )


def backends_table(results: list[BackendThroughput], policy_name: str) -> str:
    by_name = {r.backend: r for r in results}
    rows = [
        f"bench backends: policy '{policy_name}', {results[0].ticks} ticks per backend "
        f"(means; the backends take turns every {TURN_TICKS} ticks; loop: whole ticks)",
        f"{'':16s}{'platform [us]':>15s}{'control [us]':>14s}{'loop [steps/s]':>16s}"
        f"{'bare platform [steps/s]':>25s}",
    ]
    for r in results:
        bare = "–" if r.bare_steps_per_s is None else f"{r.bare_steps_per_s:.0f}"
        rows.append(
            f"{r.backend:16s}{r.platform_mean_us:15.1f}{r.control_mean_us:14.1f}"
            f"{r.loop_steps_per_s:16.0f}{bare:>25s}"
        )
    pb, mj, one = by_name["pybullet"], by_name["mujoco"], by_name[BATCH_OF_ONE]
    rows.append(
        f"speed-up mujoco / pybullet: {mj.loop_steps_per_s / pb.loop_steps_per_s:.1f}x with the "
        f"controller in the loop, {mj.bare_steps_per_s / pb.bare_steps_per_s:.1f}x platform alone"
    )
    rows.append(
        f"batched loop of one / mujoco loop: {one.loop_steps_per_s / mj.loop_steps_per_s:.2f}x"
    )
    return "\n".join(rows)


BARE_STEPS = 20  # mj_step calls per episode copy in each bare timing


@dataclass(frozen=True)
class BatchThroughput:
    """Mean cost per env-step (one episode's 1 kHz step) of a lockstep batch [µs]."""

    policy: str
    episodes: int
    ticks: int
    platform_us: float  # BatchedMujocoPlatform.step and the observations, ÷ N
    control_us: float  # safety layer and policy over the batch, ÷ N
    mj_step_us: float  # mj_step alone on copies of the same states

    def table(self) -> str:
        loop_us = self.platform_us + self.control_us
        rows = [
            f"bench batch --batch {self.episodes}: policy '{self.policy}', {self.ticks} ticks "
            f"(means per env-step; mj_step alone timed every {TURN_TICKS} ticks in the same run)",
            f"{'':28s}{'[us/env-step]':>15s}{'[env-steps/s]':>15s}",
            f"{'mj_step alone':28s}{self.mj_step_us:15.1f}{1e6 / self.mj_step_us:15.0f}",
            f"{'platform (mj_step and I/O)':28s}{self.platform_us:15.1f}",
            f"{'control':28s}{self.control_us:15.1f}",
            f"{'loop':28s}{loop_us:15.1f}{1e6 / loop_us:15.0f}",
        ]
        return "\n".join(rows)


def bench_batch(
    policy_name: str, episodes: int, ticks: int, seed: int = 0, progress: bool = True
) -> BatchThroughput:
    """``episodes`` nominal MuJoCo episodes (trajectory seeds ``seed …``) in lockstep."""
    import mujoco

    from trifinger_hrl.control.finger_chain import ClosedFormKinematics
    from trifinger_hrl.platform.mujoco_batch import BatchedMujocoPlatform
    from trifinger_hrl.task import sample_trajectory

    platform = BatchedMujocoPlatform([None] * episodes)
    policy = load_policy(policy_name, n=episodes, kinematics=ClosedFormKinematics())
    timer = TickTimer(ticks)
    bare_s: list[float] = []

    def time_bare_physics(tick: Tick) -> None:
        if tick.t % TURN_TICKS != TURN_TICKS - 1:
            return
        copies = [(m, copy.copy(d)) for m, d in zip(platform.models, platform.datas, strict=True)]
        start = time.perf_counter()
        for _ in range(BARE_STEPS):
            for model, data in copies:
                mujoco.mj_step(model, data)
        bare_s.append((time.perf_counter() - start) / (BARE_STEPS * episodes))

    run_batch(
        policy,
        [sample_trajectory(seed + i) for i in range(episodes)],
        platform,
        ticks,
        progress=progress,
        safety_config=SIMULATION_SAFETY,
        timer=timer,
        on_tick=time_bare_physics,
    )
    return BatchThroughput(
        policy=policy_name,
        episodes=episodes,
        ticks=ticks,
        platform_us=float(timer.platform_s[: timer.n].mean()) * 1e6 / episodes,
        control_us=float(timer.control_s[: timer.n].mean()) * 1e6 / episodes,
        mj_step_us=float(np.mean(bare_s)) * 1e6,
    )
