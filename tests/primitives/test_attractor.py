import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from lfdkit.data import transforms as tf
from lfdkit.data.frames import Frame
from lfdkit.primitives import AttractorMP


def frame_pose(p, yaw):
    return np.r_[p, Rotation.from_euler("z", yaw).as_quat(scalar_first=True)]


@pytest.fixture(scope="module")
def segment():
    """An approach to a point 5 cm above an object, pressing down with 4 N at the end."""
    rng = np.random.default_rng(0)
    t = np.sort(np.r_[0.0, rng.uniform(0, 1.5, 100), 1.5])
    obj = frame_pose([0.4, 0.1, 0.0], 0.5)
    target = tf.transform_points(obj, np.array([0.0, 0.0, 0.05]))
    y = target + np.outer(np.exp(-4 * t), [0.2, -0.1, 0.3])
    y[-1] = target
    forces = np.c_[rng.normal(0, 0.1, (len(t), 2)), -4.0 + rng.normal(0, 0.1, len(t))]
    return t, y, obj, forces


def test_goal_is_expressed_in_the_frame_and_follows_it(segment):
    t, y, obj, _ = segment
    mp = AttractorMP(alpha=20.0, frame=Frame.of_object("box")).fit(t, y, frame_poses=obj)
    np.testing.assert_allclose(mp.goal_, [0.0, 0.0, 0.05], atol=1e-12)
    moved = frame_pose([-0.3, 0.5, 0.2], -1.0)
    expected = tf.transform_points(moved, np.array([0.0, 0.0, 0.05]))
    np.testing.assert_allclose(mp.goal_world(moved), expected, atol=1e-12)
    x = mp.rollout(np.linspace(0, 3, 100), start=y[0], frame_poses=moved)
    np.testing.assert_allclose(x[-1], expected, atol=1e-4)


def test_rollout_matches_an_adaptive_ode_solver(segment):
    t, y, *_ = segment
    a, b = 12.0, 5.0
    mp = AttractorMP(alpha=a, beta=b).fit(t, y)
    g = mp.goal_world()

    def rhs(_, z):
        return np.r_[z[3:], a * (b * (g - z[:3]) - z[3:])]

    tt = np.sort(np.random.default_rng(1).uniform(0, 2, 40))
    v0 = np.array([0.5, 0.0, -0.2])
    ref = solve_ivp(rhs, (tt[0], tt[-1]), np.r_[y[0], v0], t_eval=tt, rtol=1e-11,
                    atol=1e-12, method="DOP853").y[:3].T
    np.testing.assert_allclose(mp.rollout(tt, start=y[0], start_velocity=v0), ref, atol=1e-8)
    x, dx = y[0], v0
    for k in range(len(tt) - 1):
        x, dx = mp.step(x, dx, tt[k + 1] - tt[k])
    np.testing.assert_allclose(x, ref[-1], atol=1e-8)
    np.testing.assert_allclose(mp.acceleration(y[0], v0), rhs(0, np.r_[y[0], v0])[3:])


def test_critically_damped_by_default_no_overshoot(segment):
    t, y, *_ = segment
    mp = AttractorMP(alpha=25.0).fit(t, y)
    assert mp.beta_ == pytest.approx(25.0 / 4)
    x = mp.rollout(np.linspace(0, 3, 300), start=y[0])
    g = mp.goal_world()
    progress = (x - y[0]) @ (g - y[0]) / np.sum((g - y[0]) ** 2)
    assert np.all(np.diff(progress) >= -1e-12) and progress.max() <= 1 + 1e-12


def test_hybrid_axes_in_the_frame(segment):
    t, y, obj, forces = segment
    mp = AttractorMP(frame=Frame.of_object("box"),
                     modes=("position", "position", "force")).fit(t, y, obj, forces)
    r = tf.to_matrix(obj)[:3, :3]
    local_f = np.einsum("ji,nj->ni", r, forces).mean(axis=0)
    np.testing.assert_allclose(mp.force_target_, [0.0, 0.0, local_f[2]], atol=1e-12)
    assert mp.force_target_[2] == pytest.approx(-4.0, abs=0.05)
    moved = frame_pose([0.0, 0.0, 0.0], math.pi / 2)
    cmd = mp.command(y[0], np.zeros(3), moved)
    s = cmd.selection
    np.testing.assert_allclose(s @ s, s, atol=1e-12)
    np.testing.assert_allclose(s, np.diag([1.0, 1.0, 0.0]), atol=1e-12)  # z stays z
    np.testing.assert_allclose(cmd.force, [0.0, 0.0, mp.force_target_[2]], atol=1e-12)
    np.testing.assert_allclose((np.eye(3) - s) @ cmd.acceleration, 0.0, atol=1e-12)
    # tilt the object: the force axis turns with it
    tilted = np.r_[0.0, 0.0, 0.0, Rotation.from_euler("x", math.pi / 2).as_quat(
        scalar_first=True)]
    cmd = mp.command(y[0], np.zeros(3), tilted)
    np.testing.assert_allclose(cmd.selection, np.diag([1.0, 0.0, 1.0]), atol=1e-12)
    np.testing.assert_allclose(cmd.force, [0.0, -mp.force_target_[2], 0.0], atol=1e-12)


def test_force_axes_need_forces(segment):
    t, y, obj, _ = segment
    with pytest.raises(ValueError, match="forces"):
        AttractorMP(modes=("force", "position", "position")).fit(t, y, obj)
    with pytest.raises(ValueError, match="mode"):
        AttractorMP(modes=("pos", "position", "position")).fit(t, y)
    with pytest.raises(ValueError, match="modes"):
        AttractorMP(modes=("position",)).fit(t, y)
