"""Shared helpers of the primitives: input validation, phase and basis, serialisation checks.

Notation used throughout :mod:`lfdkit.primitives`: ``n_steps`` samples of an ``n_dims``
trajectory, timestamps ``t (n_steps,)`` in seconds, strictly increasing; ``tau`` the duration
(temporal scaling) in seconds; ``s`` the phase, ``tau ds/dt = -alpha_s s``, ``s(0) = 1``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from lfdkit.primitives import _kernels

__all__ = [
    "basis_centers",
    "check_dict",
    "check_times",
    "check_trajectory",
    "forcing_features",
    "phase",
    "trapezoid_weights",
]

SCHEMA_VERSION = 1


def check_times(t: Any, name: str = "t", min_len: int = 1) -> np.ndarray:
    """``t`` as a float ``(n,)`` array; ValueError unless finite and strictly increasing."""
    t = np.asarray(t, dtype=float)
    if t.ndim != 1:
        raise ValueError(f"{name} must be one-dimensional (n_steps,), got shape {t.shape}")
    if len(t) < min_len:
        raise ValueError(f"{name} has {len(t)} samples, need at least {min_len}")
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        raise ValueError(f"{name} is not finite at index {int(bad[0])}")
    steps = np.diff(t)
    bad = np.flatnonzero(steps <= 0.0)
    if bad.size:
        i = int(bad[0])
        raise ValueError(
            f"{name} is not strictly increasing: {name}[{i + 1}] = {t[i + 1]!r} "
            f"<= {name}[{i}] = {t[i]!r}")
    return t


def check_trajectory(t: Any, y: Any, width: int | None = None,
                     name: str = "y") -> tuple[np.ndarray, np.ndarray]:
    """Validate a demonstration: ``t (n_steps,)``, ``y (n_steps, n_dims)`` (1-D ``y`` is one dim).

    Raises ValueError for fewer than 3 samples, NaN/inf, non-increasing ``t``, mismatched lengths
    or a ``y`` whose width is not ``width``.
    """
    t = check_times(t, "t", min_len=3)
    y = np.asarray(y, dtype=float)
    if y.ndim == 1:
        y = y[:, None]
    if y.ndim != 2:
        raise ValueError(f"{name} must be (n_steps, n_dims), got shape {y.shape}")
    if len(y) != len(t):
        raise ValueError(f"{name} has {len(y)} samples but t has {len(t)}")
    if width is not None and y.shape[1] != width:
        raise ValueError(f"{name} must have {width} columns, got {y.shape[1]}")
    bad = np.argwhere(~np.isfinite(y))
    if bad.size:
        i, j = (int(v) for v in bad[0])
        raise ValueError(f"{name} is not finite at sample {i}, dimension {j}")
    return t, y


def check_vector(x: Any, n: int, name: str) -> np.ndarray:
    """``x`` as a finite float ``(n,)`` array (scalars broadcast)."""
    a = np.asarray(x, dtype=float)
    if a.ndim == 0:
        a = np.full(n, float(a))
    if a.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} is not finite: {a}")
    return a.copy()


def check_positive(x: Any, name: str) -> float:
    v = float(x)
    if not np.isfinite(v) or v <= 0.0:
        raise ValueError(f"{name} must be a positive finite number, got {x!r}")
    return v


def check_dict(d: dict[str, Any], kind: str) -> None:
    """Check a serialised primitive's ``type`` and ``version`` fields."""
    if not isinstance(d, dict):
        raise ValueError(f"expected a dict for a {kind}, got {type(d).__name__}")
    if d.get("type") != kind:
        raise ValueError(f"expected a serialised {kind}, got type {d.get('type')!r}")
    if int(d.get("version", -1)) != SCHEMA_VERSION:
        raise ValueError(f"{kind}: unsupported schema version {d.get('version')!r}")


def phase(t_rel: np.ndarray, tau: float, alpha_s: float) -> np.ndarray:
    """Phase ``s(t) = exp(-alpha_s t / tau)``, the solution of ``tau ds = -alpha_s s dt``."""
    return np.exp(-alpha_s * np.asarray(t_rel, dtype=float) / tau)


def basis_centers(n_basis: int, alpha_s: float, overlap: float) -> tuple[np.ndarray, np.ndarray]:
    """Centres ``c_i`` and widths ``h_i`` of Gaussian bases ``psi_i(s) = exp(-h_i (s - c_i)^2)``.

    The centres are equally spaced in time over the movement, ``c_i = exp(-alpha_s i/(n-1))``;
    ``h_i = 1 / (2 (overlap * gap_i)^2)`` with ``gap_i`` the distance to the next centre (the
    last basis uses the previous gap), so neighbours cross at about ``overlap`` widths.
    """
    if n_basis == 1:
        return np.array([np.exp(-alpha_s / 2)]), np.array([1.0])
    c = np.exp(-alpha_s * np.linspace(0.0, 1.0, n_basis))
    gaps = np.abs(np.diff(c))
    gaps = np.append(gaps, gaps[-1])
    return c, 1.0 / (2.0 * (overlap * gaps) ** 2)


def forcing_features(s: np.ndarray, centers: np.ndarray, widths: np.ndarray,
                     backend: str = "auto") -> np.ndarray:
    """Features ``Phi (n_steps, n_basis)``: ``psi_i(s) s / sum_j psi_j(s)``, so ``f = Phi w``.

    ``backend`` "numpy" is the vectorised reference, "numba" a compiled loop (same numbers).
    """
    return _kernels.features(np.atleast_1d(np.asarray(s, dtype=float)), centers, widths,
                             backend)


def trapezoid_weights(t: np.ndarray) -> np.ndarray:
    """Quadrature weights ``(n_steps,)`` of the trapezoid rule on ``t``, normalised to sum 1.

    Least squares weighted by them approximates the time integral of the squared error, so a
    densely sampled stretch of a non-uniform demonstration does not dominate the fit.
    """
    dt = np.diff(t)
    w = np.zeros_like(t)
    w[:-1] += dt / 2
    w[1:] += dt / 2
    return w / w.sum()
