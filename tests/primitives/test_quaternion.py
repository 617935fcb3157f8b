import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from lfdkit.primitives import DMP, QuaternionDMP
from lfdkit.primitives.quaternion import exp_map, log_map, quat_conj, quat_mul

from ._data import min_jerk, smooth_quats

T = np.linspace(0.0, 1.5, 300)


@pytest.fixture(scope="module")
def demo():
    return T, smooth_quats(T, seed=2)


@pytest.fixture(scope="module")
def qdmp(demo):
    return QuaternionDMP(n_basis=40).fit(*demo)


def angle_between(a, b):
    """Rotation angle (rad) between quaternions, from scipy (independent of our maps)."""
    ra = Rotation.from_quat(a, scalar_first=True)
    rb = Rotation.from_quat(b, scalar_first=True)
    return (rb * ra.inv()).magnitude()


def test_log_and_exp_maps_match_scipy_rotation_vectors():
    rng = np.random.default_rng(0)
    r = Rotation.random(50, random_state=rng)
    q = r.as_quat(scalar_first=True)
    np.testing.assert_allclose(log_map(q), r.as_rotvec(), atol=1e-12)
    np.testing.assert_allclose(log_map(-q), r.as_rotvec(), atol=1e-12)  # same rotation
    rv = rng.normal(0, 1, (50, 3))
    expected = Rotation.from_rotvec(rv).as_quat(scalar_first=True)
    got = exp_map(rv)
    np.testing.assert_allclose(got * np.sign(got[:, :1] * expected[:, :1]), expected, atol=1e-12)
    np.testing.assert_allclose(exp_map(np.zeros(3)), [1, 0, 0, 0])
    np.testing.assert_allclose(log_map(np.array([1.0, 0, 0, 0])), 0.0)
    a, b = q[:25], q[25:]
    prod = (Rotation.from_quat(a, scalar_first=True) * Rotation.from_quat(b, scalar_first=True))
    np.testing.assert_allclose(np.abs(np.sum(quat_mul(a, b) * prod.as_quat(scalar_first=True),
                                             axis=1)), 1.0, atol=1e-12)
    np.testing.assert_allclose(quat_mul(q, quat_conj(q)), np.tile([1.0, 0, 0, 0], (50, 1)),
                               atol=1e-12)


def test_rotation_about_one_axis_equals_a_dmp_on_the_angle():
    """About a fixed axis, 2log(g q*) is the angle difference: the 1-D DMP is the reference."""
    t = np.linspace(0, 2, 500)
    u = t / 2
    angle = 1.2 * min_jerk(u) + 0.4 * np.sin(3 * np.pi * u) * np.sin(np.pi * u) ** 2
    axis = np.array([1.0, 2.0, -2.0]) / 3.0
    q = Rotation.from_rotvec(np.outer(angle, axis)).as_quat(scalar_first=True)
    qd = QuaternionDMP(n_basis=30).fit(t, q)
    ad = DMP(n_basis=30).fit(t, angle)
    tt = np.linspace(0, 3, 300)
    got = Rotation.from_quat(qd.rollout(tt), scalar_first=True).as_rotvec() @ axis
    np.testing.assert_allclose(got, ad.rollout(tt)[:, 0], atol=1e-4)
    goal = Rotation.from_rotvec(0.3 * axis).as_quat(scalar_first=True)
    got = Rotation.from_quat(qd.rollout(tt, goal=goal), scalar_first=True).as_rotvec() @ axis
    np.testing.assert_allclose(got, ad.rollout(tt, goal=[0.3])[:, 0], atol=1e-4)


def test_imitation_and_unit_norm(demo, qdmp):
    t, q = demo
    out = qdmp.rollout()
    np.testing.assert_allclose(np.linalg.norm(out, axis=1), 1.0, atol=1e-12)
    assert angle_between(out, q).max() < 2e-3


def test_keeps_unit_norm_and_reaches_a_new_goal(qdmp):
    rng = np.random.default_rng(5)
    for _ in range(3):
        goal = Rotation.random(random_state=rng).as_quat(scalar_first=True)
        start = Rotation.random(random_state=rng).as_quat(scalar_first=True)
        out = qdmp.rollout(np.linspace(0, 6 * qdmp.tau, 500), start=start, goal=goal)
        np.testing.assert_allclose(np.linalg.norm(out, axis=1), 1.0, atol=1e-12)
        assert angle_between(out[0], start) < 1e-12
        assert angle_between(out[-1], goal) < 1e-4


def test_sign_flipped_samples_give_the_same_primitive(demo, qdmp):
    t, q = demo
    flipped = q.copy()
    flipped[::3] *= -1
    other = QuaternionDMP(n_basis=40).fit(t, flipped)
    np.testing.assert_allclose(other.weights_, qdmp.weights_, atol=1e-9)


def test_numba_and_numpy_backends_agree(qdmp):
    t = np.linspace(0, 2, 200)
    np.testing.assert_allclose(qdmp.rollout(t, backend="numba"),
                               qdmp.rollout(t, backend="numpy"), atol=1e-12)


@settings(max_examples=15, deadline=None)
@given(k=st.floats(0.25, 4.0))
def test_temporal_scaling_is_a_time_warp(qdmp, k):
    t = np.linspace(0, 2 * qdmp.tau, 40)
    np.testing.assert_allclose(qdmp.rollout(t * k, tau=qdmp.tau * k), qdmp.rollout(t),
                               atol=1e-9)


def test_step_matches_rollout_and_recovers_after_a_push(qdmp):
    dt, n = 0.005, 900
    t = np.arange(n + 1) * dt
    ref = qdmp.rollout(t)
    q, eta, s = qdmp.start, np.zeros(3), 1.0
    out, pushed = [q], []
    for _ in range(n):
        q, eta, s = qdmp.step(q, eta, s, dt)
        out.append(q)
    assert angle_between(np.array(out), ref).max() < 1e-6
    q, eta, s = qdmp.start, np.zeros(3), 1.0
    for k in range(n):
        ext = np.array([0.0, 200.0, 0.0]) if 40 <= k < 80 else None
        q, eta, s = qdmp.step(q, eta, s, dt, external=ext)
        pushed.append(q)
    dev = angle_between(np.array(pushed), ref[1:])
    assert dev[80] > 0.05
    assert dev[-1] < 1e-3 * dev.max()
    assert abs(np.linalg.norm(q) - 1.0) < 1e-12
