import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from lfdkit.data import transforms as tf
from lfdkit.primitives import DMP, CartesianDMP, QuaternionDMP

from ._data import min_jerk

T = np.linspace(0.0, 2.0, 400)
AXIS = np.array([0.0, 0.6, 0.8])
DISP = np.array([0.4, -0.2, 0.3])
ANGLE = 1.3


@pytest.fixture(scope="module")
def demo():
    """Translation and rotation along one common profile r(t): their progress is equal."""
    r = min_jerk(T / T[-1])
    q = Rotation.from_rotvec(np.outer(ANGLE * r, AXIS)).as_quat(scalar_first=True)
    return T, np.c_[np.outer(r, DISP) + [0.1, 0.2, 0.3], q]


@pytest.fixture(scope="module")
def cdmp(demo):
    return CartesianDMP(n_basis=30).fit(*demo)


def progress(poses):
    """Fraction of the translation and of the rotation done at each sample."""
    p = (poses[:, :3] - poses[0, :3]) @ DISP / (DISP @ DISP)
    rv = (Rotation.from_quat(poses[:, 3:], scalar_first=True)
          * Rotation.from_quat(poses[0, 3:], scalar_first=True).inv()).as_rotvec()
    return p, rv @ AXIS / ANGLE


def test_parts_equal_separately_fitted_dmps(demo, cdmp):
    t, poses = demo
    tt = np.linspace(0, 3, 77)
    out = cdmp.rollout(tt)
    np.testing.assert_allclose(out[:, :3], DMP(n_basis=30).fit(t, poses[:, :3]).rollout(tt))
    np.testing.assert_allclose(out[:, 3:],
                               QuaternionDMP(n_basis=30).fit(t, poses[:, 3:]).rollout(tt))


@pytest.mark.parametrize("k", [0.5, 1.0, 3.0])
def test_position_and_orientation_stay_synchronised_under_temporal_scaling(cdmp, k):
    cdmp.tau = k * cdmp.tau_
    try:
        t = np.linspace(0, 1.2 * cdmp.tau, 150)
        p, a = progress(cdmp.rollout(t))
        np.testing.assert_allclose(p, a, atol=2e-3)
        # and it is a time warp of the unscaled rollout
        np.testing.assert_allclose(cdmp.rollout(t), cdmp.rollout(t / k, tau=cdmp.tau_),
                                   atol=1e-9)
        # the closed loop shares one phase too
        pose, vel, s = cdmp.start, np.zeros(6), 1.0
        for _ in range(60):
            pose, vel, s = cdmp.step(pose, vel, s, cdmp.tau / 100)
        p, a = progress(np.vstack([cdmp.start, pose]))
        assert abs(p[-1] - a[-1]) < 2e-3
        assert 0.1 < p[-1] < 0.95
    finally:
        cdmp.reset()


def test_goal_shifted_into_a_new_object_frame(cdmp):
    obj_then = np.array([0.5, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    obj_now = np.r_[0.2, 0.4, 0.1, Rotation.from_euler("z", 0.7).as_quat(scalar_first=True)]
    goal = cdmp.goal_in_frame(obj_then, obj_now)
    # independently: the goal's pose in the object frame is the same then and now
    m = np.linalg.inv(tf.to_matrix(obj_then)) @ tf.to_matrix(cdmp.goal_)
    np.testing.assert_allclose(np.linalg.inv(tf.to_matrix(obj_now)) @ tf.to_matrix(goal), m,
                               atol=1e-12)
    out = cdmp.rollout(np.linspace(0, 5 * cdmp.tau, 300), goal=goal)
    np.testing.assert_allclose(out[-1, :3], goal[:3], atol=1e-5)
    assert abs(np.dot(out[-1, 3:], goal[3:])) > 1 - 1e-9
    np.testing.assert_allclose(np.linalg.norm(out[:, 3:], axis=1), 1.0, atol=1e-12)
