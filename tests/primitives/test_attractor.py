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


def test_per_axis_gains_act_on_the_frames_axes_against_an_ode_solver(segment):
    """Gains (a_x, a_y, a_z) on the frame's axes: in a frame turned by 0.5 rad about z the
    motion is the ODE ddx = R diag(a) (diag(a/4) R^T (g - x) - R^T dx), integrated
    independently, and each frame axis is the scalar attractor of its own gain."""
    t, y, obj, _ = segment
    gains = (4.0, 9.0, 20.0)
    mp = AttractorMP(alpha=gains, frame=Frame.of_object("box")).fit(t, y, frame_poses=obj)
    assert mp.per_axis
    a = np.array(gains)
    r = tf.to_matrix(obj)[:3, :3]
    g = mp.goal_world(obj)

    def rhs(_, z):
        return np.r_[z[3:], r @ (a * (a / 4 * (r.T @ (g - z[:3])) - r.T @ z[3:]))]

    tt = np.linspace(0.0, 2.0, 41)
    v0 = np.array([0.3, -0.2, 0.1])
    ref = solve_ivp(rhs, (0.0, 2.0), np.r_[y[0], v0], t_eval=tt, rtol=1e-11, atol=1e-12,
                    method="DOP853").y[:3].T
    np.testing.assert_allclose(mp.rollout(tt, start=y[0], frame_poses=obj, start_velocity=v0),
                               ref, atol=1e-8)
    x, dx = y[0], v0
    for _ in range(40):
        x, dx = mp.step(x, dx, 0.05, obj)
    np.testing.assert_allclose(x, ref[-1], atol=1e-8)
    np.testing.assert_allclose(mp.acceleration(y[0], v0, obj), rhs(0, np.r_[y[0], v0])[3:])
    # each frame axis alone is the scalar attractor of its gain
    local = (ref - g) @ r
    for i, ai in enumerate(gains):
        one = AttractorMP(alpha=ai).fit(t, y)
        phi = one.transition(0.05)
        e, v = local[0, i], (r.T @ v0)[i]
        for _ in range(40):
            e, v = phi[0, 0] * e + phi[0, 1] * v, phi[1, 0] * e + phi[1, 1] * v
        assert e == pytest.approx(local[-1, i], abs=1e-8)
    back = AttractorMP.from_dict(mp.to_dict())
    assert back.alpha == gains
    np.testing.assert_allclose(back.step(y[0], v0, 0.05, obj)[0], mp.step(y[0], v0, 0.05, obj)[0])


@pytest.mark.parametrize("alpha", [(4.0, 9.0), (4.0, -1.0, 2.0), (4.0, float("nan"), 2.0)])
def test_bad_per_axis_gains_are_refused(segment, alpha):
    t, y, *_ = segment
    with pytest.raises(ValueError, match="alpha"):
        AttractorMP(alpha=alpha).fit(t, y)


def test_axis_rates_recovers_each_axis_pace_from_critically_damped_segments():
    """Segments generated by the closed form x(t) = g + (x0 - g)(1 + w t) e^(-w t) with a
    different w per axis, cut at different times and each read as progress towards where it
    ended, give back each w; an axis that never travels 2 cm gives NaN."""
    from lfdkit.primitives.attractor import axis_rates

    w = np.array([2.0, 3.5, 7.0])
    rng = np.random.default_rng(3)
    runs = []
    for k in range(4):
        T = 3.5 + 0.5 * k
        t = np.linspace(0.0, T, 150) + 5.0 * k      # segments need not start at t = 0
        travel = rng.uniform(0.1, 0.3, 3) * rng.choice([-1, 1], 3)
        tau = w * (t - t[0])[:, None]
        x = travel * (1.0 - (1.0 + tau) * np.exp(-tau))
        x = x / (x[-1] / travel)                    # each run ends exactly at its end point
        runs.append((t, x))
    got = axis_rates(runs)
    # normalising by the end point (reached only to within e^-wT) biases w a little
    np.testing.assert_allclose(got, w, rtol=0.05)
    flat = [(t, np.c_[x[:, :2], np.full(len(t), 0.3) + 0.001 * x[:, 2]]) for t, x in runs]
    got = axis_rates(flat)
    assert np.isnan(got[2]) and np.all(np.isfinite(got[:2]))
