"""Single-pose helpers on MuJoCo's quaternion routines (the control loop's hot path).

Same conventions as :mod:`lfdkit.data.transforms` (poses ``(7,)``: x, y, z, qw, qx, qy, qz), for
one pose at a time and about fifty times faster than going through scipy.
"""

from __future__ import annotations

import mujoco
import numpy as np


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.empty(4)
    mujoco.mju_mulQuat(out, np.asarray(a, float), np.asarray(b, float))
    return out


def quat_conj(q: np.ndarray) -> np.ndarray:
    out = np.empty(4)
    mujoco.mju_negQuat(out, np.asarray(q, float))
    return out


def quat_to_mat(q: np.ndarray) -> np.ndarray:
    out = np.empty(9)
    mujoco.mju_quat2Mat(out, np.asarray(q, float))
    return out.reshape(3, 3)


def compose(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a * b`` for single poses ``(7,)``."""
    p = np.empty(3)
    mujoco.mju_rotVecQuat(p, np.asarray(b[:3], float), np.asarray(a[3:], float))
    return np.concatenate([a[:3] + p, quat_mul(a[3:], b[3:])])


def invert(a: np.ndarray) -> np.ndarray:
    qi = quat_conj(a[3:])
    p = np.empty(3)
    mujoco.mju_rotVecQuat(p, -np.asarray(a[:3], float), qi)
    return np.concatenate([p, qi])


def relative(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``b`` expressed in frame ``a``: ``a^-1 * b``."""
    return compose(invert(a), b)
