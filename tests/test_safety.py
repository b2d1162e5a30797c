"""The safety layer: limits, damping, faults, lost tracking; runs against a stand-in robot."""

import os
import subprocess
import sys
import time
import types
from pathlib import Path

import numpy as np
import pytest

import trifinger_hrl
from trifinger_hrl import robot
from trifinger_hrl.extras import EXTRA_OF_MODULE
from trifinger_hrl.flags import all_finite
from trifinger_hrl.platform.arrays import CameraFrames, JointCommands, RobotStates
from trifinger_hrl.platform.command import JointCommand
from trifinger_hrl.platform.safety import (
    SIMULATION_SAFETY,
    SafetyConfig,
    SafetyLayer,
    _all_valid,
    _finite_rows,
)
from trifinger_hrl.runtime.episode import run_episode
from trifinger_hrl.task import parse_trajectory

REPO = Path(__file__).resolve().parents[1]
STANDIN = Path(__file__).resolve().parent / "standin"
#: what the robot's loop must never import: the [sim], [train] and [viz] extras
EXTRAS_ONLY = tuple(EXTRA_OF_MODULE)
TRAJECTORY = parse_trajectory([[0, [0.0, 0.0, 0.07]], [6000, [0.04, 0.02, 0.06]]])


def robot_obs(q=robot.JOINT_POS_DEFAULT_RAD, dq=None):
    dq = np.zeros(9) if dq is None else dq
    return types.SimpleNamespace(
        position=np.array(q, dtype=float), velocity=np.array(dq, dtype=float)
    )


def camera_obs(position=(0.0, 0.0, 0.0325), stamp=0.0, confidence=1.0):
    pose = types.SimpleNamespace(
        position=np.array(position), orientation=np.array([0.0, 0, 0, 1]), confidence=confidence
    )
    camera = types.SimpleNamespace(timestamp=stamp)
    return types.SimpleNamespace(filtered_object_pose=pose, object_pose=pose, cameras=[camera] * 3)


def constant(command):
    return lambda t, r, c: command


def test_torque_is_clipped_and_counted():
    layer = SafetyLayer()
    out = layer.command(
        0, robot_obs(), camera_obs(), constant(JointCommand(torque=np.full(9, 2.0)))
    )
    np.testing.assert_array_equal(out.torque, np.full(9, robot.TORQUE_LIMIT_NM))
    assert layer.counts.command_over_limits == 1
    np.testing.assert_array_equal(layer.torque_clipped_ticks_per_finger, [1, 1, 1])


def test_clipped_torque_is_counted_per_finger():
    layer = SafetyLayer()
    torque = np.zeros(9)
    torque[4] = -1.0  # finger 1's middle joint only
    for _ in range(3):
        out = layer.command(0, robot_obs(), camera_obs(), constant(JointCommand(torque)))
    assert out.torque[4] == -robot.TORQUE_LIMIT_NM and layer.counts.command_over_limits == 3
    np.testing.assert_array_equal(layer.torque_clipped_ticks_per_finger, [0, 3, 0])
    layer.command(0, robot_obs(), camera_obs(), constant(JointCommand(np.zeros(9))))
    np.testing.assert_array_equal(layer.torque_clipped_ticks_per_finger, [0, 3, 0])


def test_torque_towards_a_joint_limit_is_removed_near_the_limit():
    layer = SafetyLayer()
    q = robot.JOINT_POS_DEFAULT_RAD.copy()
    q[1] = robot.JOINT_POS_HIGH_RAD[1] - 0.005  # inside the soft margin
    out = layer.command(
        0, robot_obs(q), camera_obs(), constant(JointCommand(torque=np.full(9, 0.1)))
    )
    assert out.torque[1] == 0.0 and out.torque[0] == pytest.approx(0.1)
    pull_back = layer.command(
        1, robot_obs(q), camera_obs(), constant(JointCommand(torque=-np.full(9, 0.1)))
    )
    assert pull_back.torque[1] == pytest.approx(-0.1)
    assert layer.counts.joint_limit_guard == 1
    targets = layer.command(
        2, robot_obs(), camera_obs(), constant(JointCommand(np.zeros(9), np.full(9, 5.0)))
    )
    assert np.all(
        targets.position <= robot.JOINT_POS_HIGH_RAD - SafetyConfig().joint_soft_margin_rad
    )


def test_damping_above_the_velocity_threshold():
    layer = SafetyLayer()
    dq = np.zeros(9)
    dq[4] = 8.0
    out = layer.command(
        0, robot_obs(dq=dq), camera_obs(), constant(JointCommand(torque=np.zeros(9)))
    )
    assert out.torque[4] == pytest.approx(-SafetyConfig().velocity_damping_Nms_per_rad * 8.0)
    assert out.torque[3] == 0.0 and layer.counts.velocity_damping == 1


def _reference_filter(config, torque, position, q, dq):
    """The filter's rules written joint by joint, without any shortcut."""
    low = robot.JOINT_POS_LOW_RAD + config.joint_soft_margin_rad
    high = robot.JOINT_POS_HIGH_RAD - config.joint_soft_margin_rad
    limit = robot.TORQUE_LIMIT_NM
    out = np.array(torque, dtype=float)
    over = any(abs(x) > limit for x in torque)
    target = None
    if position is not None:
        hard = zip(position, robot.JOINT_POS_LOW_RAD, robot.JOINT_POS_HIGH_RAD, strict=True)
        over = over or any(p < lo or p > hi for p, lo, hi in hard)
        soft = zip(position, low, high, strict=True)
        target = np.array([min(max(p, lo), hi) for p, lo, hi in soft])
    for j in range(robot.N_JOINTS):
        if (q[j] > high[j] and out[j] > 0) or (q[j] < low[j] and out[j] < 0):
            out[j] = 0.0
        if abs(dq[j]) > config.velocity_threshold_radps:
            out[j] -= config.velocity_damping_Nms_per_rad * dq[j]
        out[j] = min(max(out[j], -limit), limit)
    return out, target, over


def test_filter_matches_the_rules_joint_by_joint():
    """Random commands and states, many of them at or past a limit."""
    rng = np.random.default_rng(0)
    layer = SafetyLayer(SIMULATION_SAFETY)
    for i in range(3000):
        q = rng.uniform(robot.JOINT_POS_LOW_RAD - 0.03, robot.JOINT_POS_HIGH_RAD + 0.03)
        dq = rng.normal(0.0, 4.0, 9)
        torque = rng.normal(0.0, 0.3 if i % 2 else 0.05, 9)
        position = None
        if i % 3:
            position = rng.uniform(robot.JOINT_POS_LOW_RAD - 0.05, robot.JOINT_POS_HIGH_RAD + 0.05)
        before = layer.counts.command_over_limits
        safe = layer.filter(JointCommand(torque, position), q, dq)
        torque_ref, position_ref, over = _reference_filter(layer.config, torque, position, q, dq)
        np.testing.assert_allclose(safe.torque, torque_ref, rtol=0, atol=1e-15)
        if position is None:
            assert safe.position is None
        else:
            np.testing.assert_array_equal(safe.position, position_ref)
        assert layer.counts.command_over_limits - before == int(over)


@pytest.mark.parametrize("shape", [(1, 9), (3, 9), (64, 9), (1,), (64,)])
def test_all_finite_flags_every_nan_and_inf(shape):
    rng = np.random.default_rng(1)
    values = rng.normal(0.0, 10.0, shape)
    assert all_finite(values) and all_finite(values, values[..., :2], np.zeros(3))
    for bad in (np.nan, np.inf, -np.inf):
        for index in range(values.size):
            spoilt = values.copy()
            spoilt.flat[index] = bad
            assert not all_finite(spoilt)
            assert not all_finite(values, spoilt)
            assert not all_finite(spoilt.T)  # not contiguous
    assert not all_finite(np.array([np.inf, -np.inf]))  # their sum is NaN


def test_all_valid_commands_pass_the_exact_test_of_each_row():
    """Rows: finite targets, no targets (NaN), some targets NaN, a NaN or inf torque.
    ``_all_valid`` is sure for the common batches (all with targets, or none with any)."""
    nan, ok = np.full(9, np.nan), np.zeros(9)
    partly = ok.copy()
    partly[3] = np.nan
    bad_torque = ok.copy()
    bad_torque[8] = np.inf
    for torque_rows, position_rows, sure, valid in [
        ([ok], [ok], True, True),
        ([ok], [nan], True, True),
        ([ok, ok], [nan, nan], True, True),
        ([ok, ok], [ok, nan], False, True),  # not sure: the exact test decides
        ([ok], [partly], False, False),
        ([bad_torque], [nan], False, False),
        ([bad_torque], [ok], False, False),
        ([ok, ok], [nan, partly], False, False),
    ]:
        torque, position = np.array(torque_rows), np.array(position_rows)
        exact = _finite_rows(torque) & (np.isnan(position).all(axis=1) | _finite_rows(position))
        assert _all_valid(torque, position) == sure
        assert bool(exact.all()) == valid


@pytest.mark.parametrize("n", [1, 4])
def test_every_command_given_is_within_the_limits(n):
    """The episode loop sends the layer's commands as they are: on every path (filtered,
    held, bad, lost tracking) torques and joint targets must be inside the limits."""
    rng = np.random.default_rng(2)
    layer = SafetyLayer(SIMULATION_SAFETY, n=n)
    low, high = robot.JOINT_POS_LOW_RAD, robot.JOINT_POS_HIGH_RAD
    for t in range(3000):
        q = rng.uniform(low - 0.1, high + 0.1, (n, 9))
        dq = rng.normal(0.0, 20.0, (n, 9))
        torque = rng.normal(0.0, 2.0, (n, 9))
        position = rng.uniform(low - 1.0, high + 1.0, (n, 9))
        position[rng.random(n) < 0.3] = np.nan  # no targets
        for values in (q, torque, position):
            values[rng.random((n, 9)) < 0.005] = rng.choice([np.nan, np.inf, -np.inf])
        camera = CameraFrames(
            rng.normal(0.0, 0.01, (n, 3)),
            np.tile([0.0, 0, 0, 1], (n, 1)),
            np.full(n, t // 100 / 10),
            (rng.random(n) > 0.05).astype(float),  # lost tracking now and then
        )
        wanted = JointCommands(torque, position)
        act = (lambda *a: 1 / 0) if t % 500 == 7 else (lambda *a, wanted=wanted: wanted)
        safe = layer.command_batch(t, RobotStates(q, dq), camera, act)
        assert np.all(np.abs(safe.torque_Nm) <= robot.TORQUE_LIMIT_NM)
        targets = safe.position_rad
        assert np.all(np.isnan(targets) | ((targets >= low) & (targets <= high)))
        assert np.all(np.isnan(targets).all(axis=1) | np.isfinite(targets).all(axis=1))
    counts = [layer.counts_of(i) for i in range(n)]
    for name in ("bad_robot_observation", "bad_command", "tracking_lost", "policy_error"):
        assert all(getattr(c, name) > 0 for c in counts), name


def test_nan_observation_and_nan_command_give_a_safe_hold():
    layer = SafetyLayer()
    dq = np.full(9, 1.0)
    q_nan = robot.JOINT_POS_DEFAULT_RAD.copy()
    q_nan[2] = np.nan
    called = []
    out = layer.command(0, robot_obs(q_nan), camera_obs(), lambda *a: called.append(1))
    assert not called and np.all(out.torque == 0.0) and out.position is None
    bad = JointCommand(torque=np.full(9, np.inf))
    out = layer.command(1, robot_obs(dq=dq), camera_obs(), constant(bad))
    np.testing.assert_allclose(out.torque, -SafetyConfig().hold_damping_Nms_per_rad * dq)
    out = layer.command(2, robot_obs(dq=dq), camera_obs(), lambda *a: 1 / 0)
    np.testing.assert_allclose(out.torque, -SafetyConfig().hold_damping_Nms_per_rad * dq)
    counts = layer.counts
    assert (counts.bad_robot_observation, counts.bad_command, counts.policy_error) == (1, 1, 1)


@pytest.mark.parametrize(
    ("camera", "t"),
    [
        (camera_obs(confidence=0.0), 1),
        (camera_obs(stamp=0.0), 600),  # the same frame for 0.6 s: older than 0.5 s
        (camera_obs(position=(np.nan, 0.0, 0.03)), 1),
    ],
)
def test_lost_tracking_holds_the_joints(camera, t):
    layer = SafetyLayer()
    feed_forward = JointCommand(torque=np.full(9, 0.05))
    layer.command(0, robot_obs(), camera_obs(), constant(feed_forward))
    q_now = robot.JOINT_POS_DEFAULT_RAD + 0.02
    called = []
    out = layer.command(t, robot_obs(q_now), camera, lambda *a: called.append(1))
    assert not called, "no new motion while tracking is lost"
    np.testing.assert_allclose(out.position, q_now)
    np.testing.assert_allclose(out.torque, 0.05)
    assert layer.counts.tracking_lost == 1


def test_a_jumping_pose_is_lost_until_it_is_confirmed():
    layer = SafetyLayer()
    act = constant(JointCommand(torque=np.zeros(9)))
    layer.command(0, robot_obs(), camera_obs((0.0, 0.0, 0.03), 0.0), act)
    jumped = layer.command(100, robot_obs(), camera_obs((0.2, 0.0, 0.03), 0.1), act)
    assert jumped.position is not None and layer.counts.tracking_lost == 1
    confirmed = layer.command(200, robot_obs(), camera_obs((0.2, 0.0, 0.03), 0.2), act)
    assert confirmed.position is None and layer.counts.tracking_lost == 1
    moving = layer.command(300, robot_obs(), camera_obs((0.25, 0.0, 0.03), 0.3), act)
    assert moving.position is None  # 5 cm in 0.1 s is within reach


def test_slow_tick_repeats_the_last_safe_command():
    layer = SafetyLayer()
    first = JointCommand(torque=np.full(9, 0.01))
    layer.command(0, robot_obs(), camera_obs(), constant(first))

    def slow(*args):
        time.sleep(0.01)
        return JointCommand(torque=np.full(9, 0.2))

    out = layer.command(1, robot_obs(), camera_obs(), slow)
    np.testing.assert_allclose(out.torque, 0.01)
    assert layer.counts.slow_tick == 1
    relaxed = SafetyLayer(SIMULATION_SAFETY)
    np.testing.assert_allclose(relaxed.command(0, robot_obs(), camera_obs(), slow).torque, 0.2)
    assert relaxed.counts.slow_tick == 1


class FaultyPlatform:
    """Wraps the simulator and corrupts observations at chosen ticks."""

    def __init__(self, nan_steps=(), lost_tracking_steps=()):
        self._platform = trifinger_hrl.make_platform("pybullet")
        self._nan, self._lost = set(nan_steps), set(lost_tracking_steps)
        self.Action = self._platform.Action
        self.get_timestamp_ms = self._platform.get_timestamp_ms
        self.max_torque = 0.0

    def append_desired_action(self, action):
        self.max_torque = max(self.max_torque, float(np.max(np.abs(action.torque))))
        return self._platform.append_desired_action(action)

    def get_robot_observation(self, t):
        obs = self._platform.get_robot_observation(t)
        if t in self._nan:
            return types.SimpleNamespace(
                position=np.full(9, np.nan), velocity=obs.velocity, torque=obs.torque
            )
        return obs

    def get_camera_observation(self, t):
        obs = self._platform.get_camera_observation(t)
        if t in self._lost:
            return camera_obs(confidence=0.0, stamp=obs.cameras[0].timestamp)
        return obs


class SlowAtTicks:
    """Delegates to a policy but stalls for 10 ms at the given ticks."""

    def __init__(self, policy, slow_steps):
        self._policy, self._slow = policy, set(slow_steps)
        self.drops = 0

    @property
    def phase_changes(self):
        return self._policy.phase_changes

    def reset(self, trajectory):
        self._policy.reset(trajectory)

    def act(self, t, robot_observation, camera_observation):
        if t in self._slow:
            time.sleep(0.01)
        return self._policy.act(t, robot_observation, camera_observation)


@pytest.mark.slow
def test_faults_in_an_episode_cause_holds_not_exceptions():
    lost = range(2500, 4500)  # 2 s without tracking, while the cube is carried
    platform = FaultyPlatform(nan_steps=[800, 801, 5000], lost_tracking_steps=lost)
    policy = SlowAtTicks(trifinger_hrl.load_policy("default"), slow_steps=[6000, 6001, 6002])
    result = run_episode(policy, TRAJECTORY, platform, n_steps=9000, safety_config=SafetyConfig())
    counts = result.interventions
    assert counts.bad_robot_observation == 3
    assert counts.tracking_lost == len(lost)
    assert counts.slow_tick >= 3  # (more if the machine itself stalls a tick)
    assert counts.policy_error == counts.bad_command == 0
    assert platform.max_torque <= robot.TORQUE_LIMIT_NM
    final = result.trace.cube_pos_world_m[-1]
    assert np.linalg.norm(final - TRAJECTORY.goals_world_m[-1]) < 0.02  # and it still gets there


def standin_env(**extra):
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(STANDIN), env.get("PYTHONPATH", "")])
    env.update(extra)
    return env


@pytest.mark.parametrize("policy", ["default", "heuristic"])
def test_real_backend_imports_none_of_the_extras(tmp_path, policy):
    script = f"""
import sys
BLOCKED = {EXTRAS_ONLY!r}
class Block:
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in BLOCKED:
            raise ImportError('blocked: ' + name)
sys.meta_path.insert(0, Block())
from trifinger_hrl.cli import main
log = r'{tmp_path / "log.npz"}'
code = main(['run', '[[0, [0, 0, 0.06]]]', '--steps', '300', '--log', log, '--policy', '{policy}'])
assert code == 0, code
assert not [m for m in sys.modules if m.split('.')[0] in BLOCKED], 'an extra was imported'
print('core only')
"""
    proc = subprocess.run(
        [sys.executable, "-c", script],
        env=standin_env(TRIFINGER_STANDIN_STATIC="1"),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    assert "core only" in proc.stdout and (tmp_path / "log.npz").is_file()


@pytest.mark.slow
def test_full_run_against_standin_robot(tmp_path):
    """./run on the 'real' backend, a whole 120 000-tick episode, as on the robot."""
    from trifinger_hrl.runtime.tick_log import load_tick_log
    from trifinger_hrl.task import sample_trajectory

    trajectory = sample_trajectory(3)
    log = tmp_path / "run.npz"
    proc = subprocess.run(
        [str(REPO / "run"), trajectory.to_json(), "--log", str(log)],
        env=standin_env(),
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert proc.returncode == 0, proc.stderr
    assert "120000 actions, 0 unsafe" in proc.stdout
    data = load_tick_log(log)
    assert len(data["t"]) == robot.EPISODE_STEPS
    assert np.max(np.abs(data["command_torque"])) <= robot.TORQUE_LIMIT_NM
    targets = data["command_position"]
    finite = np.isfinite(targets)
    assert np.all(
        targets[finite] >= np.broadcast_to(robot.JOINT_POS_LOW_RAD, targets.shape)[finite]
    )
    assert np.all(
        targets[finite] <= np.broadcast_to(robot.JOINT_POS_HIGH_RAD, targets.shape)[finite]
    )
    final_error = np.linalg.norm(data["object_position"][-1] - trajectory.goals_world_m[-1])
    assert final_error < 0.03


@pytest.mark.parametrize("camera_clock_offset_s", [3 * 3600.0, -3 * 3600.0])
def test_pose_age_is_counted_in_robot_steps_not_by_comparing_clocks(camera_clock_offset_s):
    layer = SafetyLayer()
    act = constant(JointCommand(torque=np.zeros(9)))
    for t in range(1000):  # a new 10 Hz frame every 100 steps, on the camera's own clock
        layer.command(t, robot_obs(), camera_obs(stamp=camera_clock_offset_s + t // 100 / 10), act)
    assert layer.counts.tracking_lost == 0
    frozen = camera_obs(stamp=camera_clock_offset_s + 0.9)  # the camera stops at t = 999
    for t in range(1000, 1600):
        layer.command(t, robot_obs(), frozen, act)
    max_age_steps = SafetyConfig().max_pose_age_s / robot.CONTROL_DT_S
    assert layer.counts.tracking_lost == 1600 - 900 - max_age_steps - 1


def test_run_follows_the_robots_time_index_when_it_is_late(tmp_path):
    """The robot repeats the last action when the user is late; the loop ends on time."""
    from trifinger_hrl.runtime.tick_log import load_tick_log

    log = tmp_path / "log.npz"
    proc = subprocess.run(
        [str(REPO / "run"), "[[0, [0, 0, 0.06]]]", "--steps", "1000", "--log", str(log)],
        env=standin_env(
            TRIFINGER_STANDIN_STATIC="1",
            TRIFINGER_STANDIN_LATE="100:5,400:30",
            TRIFINGER_STANDIN_CAMERA_CLOCK_S=str(-3 * 3600.0),
        ),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    assert "late ticks: 2 (35 time steps ran on a repeated command)" in proc.stdout
    assert "stand-in frontend: 965 actions, 0 unsafe" in proc.stdout
    assert "tracking_lost" not in proc.stdout
    t = load_tick_log(log)["t"]
    assert len(t) == 965 and t[-1] == 999
    np.testing.assert_array_equal(np.flatnonzero(np.diff(t) > 1), [100, 395])


@pytest.mark.slow
def test_after_a_tracking_hold_the_carry_resumes_where_it_stopped():
    """A 1 s dropout in the middle of a transit: the joint targets must not jump after it."""
    lost = range(5900, 6900)  # the carry sets off for the goal of step 6000 at about 5860
    platform = FaultyPlatform(lost_tracking_steps=lost)
    targets = {}

    def record(tick):
        if tick.commands is not None:
            targets[tick.t] = tick.commands.position_rad[0]

    policy = trifinger_hrl.load_policy("heuristic")
    result = run_episode(
        policy, TRAJECTORY, platform, n_steps=9000, on_tick=record, safety_config=SafetyConfig()
    )
    assert result.interventions.tracking_lost == len(lost) and policy.drops == 0
    before = targets[lost[0] - 1]  # the policy's last command before the dropout
    resumed = targets[lost[-1] + 1]  # and its first one after it
    assert np.abs(resumed - before).max() < 0.01  # rad (0.096 when the plan jumped ahead)
    final = result.trace.cube_pos_world_m[-1]
    assert np.linalg.norm(final - TRAJECTORY.goals_world_m[-1]) < 0.02
