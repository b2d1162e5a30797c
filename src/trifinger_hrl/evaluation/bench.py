"""Control cost per 1 kHz tick beside the simulator's own step, measured in one run.

Every tick is timed twice with ``perf_counter``: the platform step
(``append_desired_action`` plus reading the observations) and the control tick
(the safety layer around ``policy.act``, plus ``to_platform_action``). Both run
in the same process at the same time, so machine noise affects them alike and
their ratio is meaningful.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from trifinger_hrl.planner.policies import load_policy
from trifinger_hrl.platform.command import JointCommand, to_platform_action
from trifinger_hrl.platform.factory import make_platform
from trifinger_hrl.platform.safety import SIMULATION_SAFETY, SafetyLayer
from trifinger_hrl.task import Trajectory


@dataclass(frozen=True)
class TickTimes:
    median_us: float
    p99_us: float
    max_us: float

    @classmethod
    def of(cls, seconds: np.ndarray) -> TickTimes:
        us = seconds * 1e6
        return cls(float(np.median(us)), float(np.percentile(us, 99)), float(us.max()))


@dataclass(frozen=True)
class BenchResult:
    policy: str
    ticks: int
    policy_tick: TickTimes
    simulator_step: TickTimes

    @property
    def median_ratio(self) -> float:
        return self.policy_tick.median_us / self.simulator_step.median_us

    def table(self) -> str:
        rows = [
            f"bench: policy '{self.policy}', {self.ticks} ticks",
            f"{'':22s}{'median [us]':>12s}{'p99 [us]':>10s}{'max [us]':>10s}",
        ]
        for name, times in (
            ("control tick", self.policy_tick),
            ("simulator step", self.simulator_step),
        ):
            rows.append(
                f"{name:22s}{times.median_us:12.1f}{times.p99_us:10.1f}{times.max_us:10.0f}"
            )
        rows.append(f"ratio control/simulator (median): {self.median_ratio:.3f}")
        return "\n".join(rows)


def bench_policy(
    policy_name: str, trajectory: Trajectory, ticks: int, progress: bool = True
) -> BenchResult:
    platform = make_platform("sim")
    policy = load_policy(policy_name)
    policy.reset(trajectory)
    safety = SafetyLayer(SIMULATION_SAFETY)
    policy_s = np.empty(ticks)
    sim_s = np.empty(ticks)
    action = to_platform_action(platform, JointCommand.hold())
    for k in tqdm(
        range(ticks), unit="tick", unit_scale=True, disable=not progress, mininterval=1.0
    ):
        start = time.perf_counter()
        t = platform.append_desired_action(action)
        robot_obs = platform.get_robot_observation(t)
        camera_obs = platform.get_camera_observation(t)
        middle = time.perf_counter()
        now_s = platform.get_timestamp_ms(t) / 1000.0
        command = safety.command(t, now_s, robot_obs, camera_obs, policy.act)
        action = to_platform_action(platform, command)
        end = time.perf_counter()
        sim_s[k] = middle - start
        policy_s[k] = end - middle
    return BenchResult(policy_name, ticks, TickTimes.of(policy_s), TickTimes.of(sim_s))
