"""Pose utilities on :class:`scipy.spatial.transform.Rotation`.

Notation. A *pose* is a 7-vector ``(x, y, z, qw, qx, qy, qz)``: a position in metres and a unit
quaternion in MuJoCo's scalar-first order. Arrays of poses are ``(n, 7)``; every function here
broadcasts over a leading axis. ``compose(a, b)`` is the pose ``a * b`` (first ``b``, expressed in
``a``'s frame), ``invert(a)`` is ``a^-1``, and ``relative(a, b) = a^-1 * b`` is ``b`` expressed in
the frame ``a``.

The quaternion algebra is scipy's; this module only handles the layout and the conventions.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

__all__ = [
    "IDENTITY",
    "as_rotation",
    "compose",
    "from_matrix",
    "integrate_rotation_error",
    "invert",
    "normalize_quat",
    "quat_angle",
    "quat_continuity",
    "quat_wxyz_to_xyzw",
    "quat_xyzw_to_wxyz",
    "relative",
    "rotate_vectors",
    "slerp",
    "to_matrix",
    "transform_points",
    "turn_pose",
]

IDENTITY = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0])


def quat_xyzw_to_wxyz(q: np.ndarray) -> np.ndarray:
    """Reorder quaternions ``(..., 4)`` from scalar-last to scalar-first."""
    q = np.asarray(q, dtype=float)
    return np.concatenate([q[..., 3:4], q[..., :3]], axis=-1)


def quat_wxyz_to_xyzw(q: np.ndarray) -> np.ndarray:
    """Reorder quaternions ``(..., 4)`` from scalar-first to scalar-last."""
    q = np.asarray(q, dtype=float)
    return np.concatenate([q[..., 1:4], q[..., 0:1]], axis=-1)


def normalize_quat(q: np.ndarray) -> np.ndarray:
    """Quaternions ``(..., 4)`` scaled to unit norm."""
    q = np.asarray(q, dtype=float)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def as_rotation(pose_or_quat: np.ndarray) -> Rotation:
    """The rotation(s) of poses ``(..., 7)`` or quaternions ``(..., 4)`` (w, x, y, z)."""
    a = np.asarray(pose_or_quat, dtype=float)
    q = a[..., 3:7] if a.shape[-1] == 7 else a
    return Rotation.from_quat(q.reshape(-1, 4) if q.ndim > 1 else q, scalar_first=True)


def _pack(p: np.ndarray, r: Rotation, shape: tuple[int, ...]) -> np.ndarray:
    q = r.as_quat(scalar_first=True, canonical=False)
    return np.concatenate([p.reshape(-1, 3), q.reshape(-1, 4)], axis=-1).reshape(*shape, 7)


def _flat(a: np.ndarray, shape: tuple[int, ...], width: int) -> np.ndarray:
    """``a`` broadcast to ``(*shape, width)`` as a writable ``(n, width)`` array."""
    return np.array(np.broadcast_to(a, (*shape, width)).reshape(-1, width))


def _batch_shape(*arrays: np.ndarray) -> tuple[int, ...]:
    return np.broadcast_shapes(*(a.shape[:-1] for a in arrays))


def compose(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The pose ``a * b``: ``p = p_a + R_a p_b``, ``R = R_a R_b``. Shapes ``(..., 7)``."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    shape = _batch_shape(a, b)
    a = _flat(a, shape, 7)
    b = _flat(b, shape, 7)
    ra, rb = as_rotation(a), as_rotation(b)
    p = a[:, :3] + ra.apply(b[:, :3])
    return _pack(p, ra * rb, shape)


def invert(a: np.ndarray) -> np.ndarray:
    """The inverse pose ``a^-1``: ``p = -R_a^T p_a``, ``R = R_a^T``. Shape ``(..., 7)``."""
    a = np.asarray(a, dtype=float)
    shape = a.shape[:-1]
    flat = a.reshape(-1, 7)
    rinv = as_rotation(flat).inv()
    return _pack(-rinv.apply(flat[:, :3]), rinv, shape)


def relative(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pose ``b`` expressed in frame ``a``: ``a^-1 * b``. Shapes ``(..., 7)``."""
    return compose(invert(a), b)


def transform_points(pose: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Points ``(..., 3)`` given in frame ``pose`` mapped to the parent frame: ``p + R x``."""
    pose = np.asarray(pose, dtype=float)
    points = np.asarray(points, dtype=float)
    shape = np.broadcast_shapes(pose.shape[:-1], points.shape[:-1])
    pose = _flat(pose, shape, 7)
    points = _flat(points, shape, 3)
    return (pose[:, :3] + as_rotation(pose).apply(points)).reshape(*shape, 3)


def rotate_vectors(quat: np.ndarray, vectors: np.ndarray, inverse: bool = False) -> np.ndarray:
    """Rotate vectors ``(..., 3)`` by quaternions ``(..., 4)`` (or poses ``(..., 7)``).

    With ``inverse=True`` applies ``R^T``: a world vector expressed in the rotated frame.
    """
    quat = np.asarray(quat, dtype=float)
    q = quat[..., 3:7] if quat.shape[-1] == 7 else quat
    vectors = np.asarray(vectors, dtype=float)
    shape = np.broadcast_shapes(q.shape[:-1], vectors.shape[:-1])
    q = _flat(q, shape, 4)
    v = _flat(vectors, shape, 3)
    return as_rotation(q).apply(v, inverse=inverse).reshape(*shape, 3)


def to_matrix(pose: np.ndarray) -> np.ndarray:
    """Homogeneous matrices ``(..., 4, 4)`` of poses ``(..., 7)``."""
    pose = np.asarray(pose, dtype=float)
    shape = pose.shape[:-1]
    flat = pose.reshape(-1, 7)
    m = np.zeros((flat.shape[0], 4, 4))
    m[:, :3, :3] = as_rotation(flat).as_matrix().reshape(-1, 3, 3)
    m[:, :3, 3] = flat[:, :3]
    m[:, 3, 3] = 1.0
    return m.reshape(*shape, 4, 4)


def from_matrix(m: np.ndarray) -> np.ndarray:
    """Poses ``(..., 7)`` of homogeneous matrices ``(..., 4, 4)``."""
    m = np.asarray(m, dtype=float)
    shape = m.shape[:-2]
    flat = m.reshape(-1, 4, 4)
    r = Rotation.from_matrix(flat[:, :3, :3])
    return _pack(flat[:, :3, 3], r, shape)


def quat_angle(a: np.ndarray, b: np.ndarray) -> float:
    """The angle (rad, in [0, pi]) of the rotation between unit quaternions ``a`` and ``b``
    ``(4,)``: ``2 arccos |a . b|`` (``q`` and ``-q`` are one rotation).

    >>> round(quat_angle(np.array([1.0, 0, 0, 0]), np.array([0.0, 0, 0, 1])), 6)
    3.141593
    """
    return float(2.0 * np.arccos(min(1.0, abs(float(np.dot(a, b))))))


def integrate_rotation_error(acc: np.ndarray, target: np.ndarray, actual: np.ndarray,
                             rate: float, limit: float) -> np.ndarray:
    """``acc (3,)`` plus ``rate`` times the rotation vector of ``R_target R_actual^-1`` (world
    axes; poses ``(7,)`` or quaternions ``(4,)``), its norm clipped at ``limit`` rad: the
    integral term that turns a command until an orientation that lags it reaches ``target``
    (``rate`` = gain * time step).

    >>> a = integrate_rotation_error(np.zeros(3), np.array([0.0, 1, 0, 0]), IDENTITY, 0.1, 1.0)
    >>> np.round(a, 4).tolist()
    [0.3142, 0.0, 0.0]
    """
    err = (as_rotation(target) * as_rotation(actual).inv()).as_rotvec()
    out = np.asarray(acc, dtype=float) + rate * err
    size = float(np.linalg.norm(out))
    return out * (limit / size) if size > limit else out


def turn_pose(pose: np.ndarray, rotvec: np.ndarray) -> np.ndarray:
    """``pose (7,)`` with its orientation turned by the rotation vector ``rotvec (3,)``
    (world axes, about the pose's own position): ``R = exp(rotvec) R_pose``.

    >>> np.round(turn_pose(IDENTITY, [0.0, 0.0, np.pi / 2]), 4).tolist()
    [0.0, 0.0, 0.0, 0.7071, 0.0, 0.0, 0.7071]
    """
    out = np.array(pose, dtype=float)
    out[3:] = (Rotation.from_rotvec(rotvec) * as_rotation(out)).as_quat(scalar_first=True)
    return out


def quat_continuity(q: np.ndarray) -> np.ndarray:
    """Flip signs along a trajectory ``(T, 4)`` so that ``q_t . q_{t-1} >= 0`` throughout.

    ``q`` and ``-q`` are the same rotation; segmenters and DMPs need a continuous path. Also works
    on poses ``(T, 7)`` (the quaternion part is made continuous).
    """
    a = np.array(q, dtype=float, copy=True)
    part = a[:, 3:7] if a.shape[-1] == 7 else a
    if len(part) < 2:
        return a
    dots = np.einsum("ij,ij->i", part[1:], part[:-1])
    flips = np.concatenate([[1.0], np.cumprod(np.where(dots < 0.0, -1.0, 1.0))])
    part *= flips[:, None]
    return a


def slerp(t_key: np.ndarray, quats: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Spherical interpolation of quaternions ``(K, 4)`` at times ``t_key (K,)``, to ``t (n,)``."""
    s = Slerp(np.asarray(t_key, dtype=float), as_rotation(np.asarray(quats, dtype=float)))
    return s(np.asarray(t, dtype=float)).as_quat(scalar_first=True)
