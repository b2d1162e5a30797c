"""Batched closed-form kinematics and gravity against pinocchio."""

import numpy as np
import pytest

from trifinger_hrl import robot
from trifinger_hrl.control.finger_chain import ClosedFormKinematics
from trifinger_hrl.control.kinematics import TriFingerKinematics

RNG = np.random.default_rng(7)


@pytest.fixture(scope="module")
def closed():
    return ClosedFormKinematics()


@pytest.fixture(scope="module")
def kin():
    return TriFingerKinematics()


def inside_limits(n):
    return RNG.uniform(robot.JOINT_POS_LOW_RAD, robot.JOINT_POS_HIGH_RAD, (n, 9))


def outside_limits(n):
    """Every joint 0.01…3 rad below its lower or above its upper limit."""
    offset = RNG.uniform(0.01, 3.0, (n, 9))
    below = RNG.random((n, 9)) < 0.5
    return np.where(below, robot.JOINT_POS_LOW_RAD - offset, robot.JOINT_POS_HIGH_RAD + offset)


# -- agreement with pinocchio --------------------------------------------------------------
@pytest.mark.parametrize("configurations", [inside_limits, outside_limits])
def test_matches_pinocchio(closed, kin, configurations):
    for _ in range(3):
        q = configurations(16)
        tips, jacobians = closed.tips_and_jacobians(q)
        gravity = closed.gravity(q)
        assert tips.shape == (16, 3, 3) and jacobians.shape == (16, 3, 3, 3)
        assert gravity.shape == (16, 9)
        np.testing.assert_array_equal(closed.tip_positions(q), tips)
        for i in range(16):
            tips_pin, jacobians_pin = kin.tips_and_jacobians(q[i])
            np.testing.assert_allclose(tips[i], tips_pin, rtol=0, atol=1e-12)
            np.testing.assert_allclose(jacobians[i], jacobians_pin, rtol=0, atol=1e-12)
            np.testing.assert_allclose(gravity[i], kin.gravity(q[i]), rtol=0, atol=1e-12)


def test_jacobian_matches_central_differences(closed):
    h = 1e-6
    q = inside_limits(4)
    _, jacobians = closed.tips_and_jacobians(q)
    step = h * np.eye(9)[:, None, :]  # (joint, 1, 9)
    # all 2 × 9 × 4 perturbed configurations in one batch
    tips = closed.tip_positions(np.concatenate([q + step, q - step]).reshape(-1, 9))
    tips_plus, tips_minus = tips.reshape(2, 9, 4, 3, 3)
    numeric = (tips_plus - tips_minus) / (2 * h)  # (joint, N, finger, xyz)
    for joint in range(9):
        finger, column = divmod(joint, 3)
        np.testing.assert_allclose(
            jacobians[:, finger, :, column], numeric[joint, :, finger], atol=1e-7
        )
        # a finger's joints never move another finger's tip
        others = [f for f in range(3) if f != finger]
        np.testing.assert_array_equal(numeric[joint][:, others], 0.0)


# -- batches -------------------------------------------------------------------------------
def test_rows_do_not_depend_on_the_batch(closed):
    q = np.concatenate([inside_limits(32), outside_limits(32)])
    tips, jacobians = closed.tips_and_jacobians(q)
    gravity = closed.gravity(q)
    for i in range(64):
        tips_i, jacobians_i = closed.tips_and_jacobians(q[i : i + 1])
        assert np.array_equal(tips_i[0], tips[i])
        assert np.array_equal(jacobians_i[0], jacobians[i])
        assert np.array_equal(closed.gravity(q[i : i + 1])[0], gravity[i])
        assert np.array_equal(closed.tip_positions(q[i][None])[0], tips[i])
    # a strided view and a sub-batch give the same rows
    wide = np.repeat(q, 2, axis=1)
    assert np.array_equal(closed.gravity(wide[:, ::2]), gravity)
    assert np.array_equal(closed.tips_and_jacobians(q[5:12])[1], jacobians[5:12])


def test_repeated_batch_returns_fresh_arrays(closed, kin):
    q = inside_limits(2)
    tips, jacobians = closed.tips_and_jacobians(q)
    gravity = closed.gravity(q)
    for result in (tips, jacobians, gravity):
        result[...] = np.nan
    tips, jacobians = closed.tips_and_jacobians(q)
    np.testing.assert_allclose(tips[1], kin.tip_positions(q[1]), rtol=0, atol=1e-12)
    np.testing.assert_allclose(closed.gravity(q)[0], kin.gravity(q[0]), rtol=0, atol=1e-12)


@pytest.mark.parametrize("shape", [(9,), (), (4, 8), (1, 10), (4, 9, 1), (3, 3, 3)], ids=str)
def test_rejects_wrong_shapes(closed, shape):
    q = np.zeros(shape)
    for evaluate in (closed.tip_positions, closed.tips_and_jacobians, closed.gravity):
        with pytest.raises(ValueError, match=r"q_rad must have shape \(N, 9\), got"):
            evaluate(q)
