import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial.transform import Rotation

from lfdkit.data import transforms as tf

finite = st.floats(-10, 10, allow_nan=False)
quat_part = arrays(float, 4, elements=st.floats(-1, 1, allow_nan=False)).filter(
    lambda q: np.linalg.norm(q) > 0.1)


@st.composite
def poses(draw, n=3):
    p = draw(arrays(float, (n, 3), elements=finite))
    q = np.stack([draw(quat_part) for _ in range(n)])
    return np.concatenate([p, tf.normalize_quat(q)], axis=1)


def same_pose(a, b, tol=1e-9):
    assert np.allclose(a[..., :3], b[..., :3], atol=tol)
    # q and -q are one rotation
    dots = np.abs(np.sum(a[..., 3:] * b[..., 3:], axis=-1))
    assert np.allclose(dots, 1.0, atol=tol)


@settings(max_examples=60, deadline=None)
@given(poses())
def test_compose_with_inverse_is_identity(a):
    same_pose(tf.compose(a, tf.invert(a)), np.tile(tf.IDENTITY, (3, 1)))
    same_pose(tf.compose(tf.invert(a), a), np.tile(tf.IDENTITY, (3, 1)))


@settings(max_examples=60, deadline=None)
@given(poses(), poses())
def test_into_a_frame_and_back(frame, x):
    rel = tf.relative(frame, x)
    same_pose(tf.compose(frame, rel), x)


@settings(max_examples=40, deadline=None)
@given(poses(1), arrays(float, (5, 3), elements=finite))
def test_points_match_homogeneous_matrices(pose, pts):
    m = tf.to_matrix(pose[0])
    expect = (m[:3, :3] @ pts.T).T + m[:3, 3]
    assert np.allclose(tf.transform_points(pose[0], pts), expect, atol=1e-9)
    same_pose(tf.from_matrix(m), pose[0])


def test_compose_against_scipy_matrices():
    rng = np.random.default_rng(0)
    r1, r2 = Rotation.random(2, random_state=1)
    a = np.concatenate([rng.normal(size=3), r1.as_quat(scalar_first=True)])
    b = np.concatenate([rng.normal(size=3), r2.as_quat(scalar_first=True)])
    m = tf.to_matrix(a) @ tf.to_matrix(b)
    same_pose(tf.compose(a, b), tf.from_matrix(m))


def test_quaternion_order_conversions_round_trip():
    q = tf.normalize_quat(np.random.default_rng(0).normal(size=(10, 4)))
    assert np.array_equal(tf.quat_xyzw_to_wxyz(tf.quat_wxyz_to_xyzw(q)), q)


def test_sign_continuity_flips_back():
    q = tf.slerp([0, 1], np.array([[1.0, 0, 0, 0], [0.0, 0, 0, 1]]), np.linspace(0, 1, 50))
    flipped = q.copy()
    flipped[20:] *= -1
    fixed = tf.quat_continuity(flipped)
    assert np.all(np.sum(fixed[1:] * fixed[:-1], axis=1) > 0)
    assert np.allclose(fixed, q)


def test_slerp_midpoint_is_half_angle():
    q = tf.slerp([0.0, 1.0], np.array([[1.0, 0, 0, 0], [0.0, 0, 0, 1.0]]), [0.5])
    assert np.allclose(Rotation.from_quat(q, scalar_first=True).magnitude(), np.pi / 2)


def test_integrate_rotation_error_adds_the_scaled_rotation_vector_and_clips_it():
    rng = np.random.default_rng(3)
    for _ in range(20):
        target, actual = Rotation.random(2, random_state=rng)
        acc = rng.normal(0.0, 0.01, 3)
        # independent: the matrix R_target R_actual^T, its rotation vector
        want = acc + 0.01 * Rotation.from_matrix(target.as_matrix() @ actual.as_matrix().T
                                                 ).as_rotvec()
        got = tf.integrate_rotation_error(acc, target.as_quat(scalar_first=True),
                                          actual.as_quat(scalar_first=True), 0.01, 10.0)
        np.testing.assert_allclose(got, want, atol=1e-12)
        clipped = tf.integrate_rotation_error(acc, target.as_quat(scalar_first=True),
                                              actual.as_quat(scalar_first=True), 0.01, 0.005)
        np.testing.assert_allclose(np.linalg.norm(clipped), 0.005)
        np.testing.assert_allclose(clipped / 0.005, want / np.linalg.norm(want))


def test_turn_pose_turns_the_orientation_in_world_axes_and_keeps_the_position():
    rng = np.random.default_rng(4)
    for _ in range(20):
        r = Rotation.random(random_state=rng)
        pose = np.r_[rng.normal(size=3), r.as_quat(scalar_first=True)]
        v = rng.normal(0.0, 0.5, 3)
        got = tf.turn_pose(pose, v)
        np.testing.assert_array_equal(got[:3], pose[:3])
        # independent: the matrix exp([v]x) R (Rodrigues' formula)
        th = np.linalg.norm(v)
        k = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]]) / th
        turn = np.eye(3) + np.sin(th) * k + (1 - np.cos(th)) * k @ k
        np.testing.assert_allclose(Rotation.from_quat(got[3:], scalar_first=True).as_matrix(),
                                   turn @ r.as_matrix(), atol=1e-12)
