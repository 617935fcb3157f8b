"""Known trajectories for the primitive tests (seeded, closed form)."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation


def min_jerk(u: np.ndarray) -> np.ndarray:
    """Minimum-jerk profile 10u^3 - 15u^4 + 6u^5 on u in [0, 1]."""
    return 10 * u**3 - 15 * u**4 + 6 * u**5


def smooth_curve(t: np.ndarray, n_dims: int = 3, seed: int = 0) -> np.ndarray:
    """Minimum jerk from a random start to a random goal plus sin^2-windowed sines.

    At rest at both ends (velocity and acceleration zero), ``(len(t), n_dims)``.
    """
    rng = np.random.default_rng(seed)
    u = (t - t[0]) / (t[-1] - t[0])
    x0, g = rng.uniform(-1, 1, n_dims), rng.uniform(-1, 1, n_dims)
    y = x0 + (g - x0) * min_jerk(u)[:, None]
    amp = rng.uniform(-0.3, 0.3, n_dims)
    freq = rng.uniform(0.5, 2.0, n_dims)
    return y + amp * np.sin(2 * np.pi * freq * u[:, None]) * np.sin(np.pi * u[:, None]) ** 2


def smooth_quats(t: np.ndarray, seed: int = 0) -> np.ndarray:
    """Unit quaternions ``(len(t), 4)`` (w, x, y, z) along a smooth path, at rest at both ends."""
    rng = np.random.default_rng(seed)
    r0 = Rotation.from_rotvec(rng.uniform(-1, 1, 3))
    rv = smooth_curve(t, 3, seed + 1) - smooth_curve(t, 3, seed + 1)[0]
    return (Rotation.from_rotvec(rv) * r0).as_quat(scalar_first=True)
