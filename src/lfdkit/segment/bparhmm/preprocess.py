"""Niekum et al.'s preprocessing for the BP-AR-HMM, and the AR design matrices.

Niekum et al. (2012, Sec. IV-B; 2013, Sec. IV-A) smooth every channel, then scale each dimension
so that its first differences have unit variance (pooled over all demonstrations), and take the
noise prior of the AR modes from the data (:func:`noise_scale`).

For AR order ``r``, frame ``t >= r`` of a ``(T, d)`` demo gives the pair
``y_t (d,)`` and ``x_t = [y_{t-1}, ..., y_{t-r}] (d r,)``.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter1d

from lfdkit.errors import LfdkitError

__all__ = ["ar_design", "noise_scale", "standardise"]


def standardise(series: list[np.ndarray], smooth: float = 0.0,
                names: list[str] | None = None) -> tuple[list[np.ndarray], np.ndarray]:
    """Smooth (Gaussian, ``smooth`` frames standard deviation; 0 = off) and scale each dimension
    so that its pooled first differences have unit variance.

    Parameters
    ----------
    series : per demo a ``(T_i, d)`` array.
    smooth : Gaussian smoothing width in frames.
    names : the demos' names, for error messages.

    Returns
    -------
    The scaled series (same shapes) and the ``(d,)`` scale that divided each dimension. A
    dimension whose first differences are all zero (a constant channel) keeps scale 1: it is
    exactly predictable and its noise prior is floored (:func:`noise_scale`).
    """
    if not series:
        raise LfdkitError("no demonstrations to segment")
    d = series[0].shape[1]
    out = []
    for i, s in enumerate(series):
        where = names[i] if names else f"demo {i}"
        if s.ndim != 2 or s.shape[1] != d:
            raise LfdkitError(f"{where}: has {s.shape[1] if s.ndim == 2 else '?'} dimensions, "
                              f"the first demo has {d}")
        if not np.all(np.isfinite(s)):
            raise LfdkitError(f"{where}: holds NaN or inf at frame "
                              f"{int(np.flatnonzero(~np.all(np.isfinite(s), axis=1))[0])}")
        s = np.asarray(s, dtype=float)
        if smooth > 0 and len(s) > 1:
            s = gaussian_filter1d(s, smooth, axis=0, mode="nearest")
        out.append(s)
    diffs = np.concatenate([np.diff(s, axis=0) for s in out if len(s) > 1], axis=0) \
        if any(len(s) > 1 for s in out) else np.zeros((0, d))
    sd = diffs.std(axis=0) if len(diffs) > 1 else np.ones(d)
    scale = np.where(sd > 1e-12 * max(1.0, float(np.max(np.abs(sd), initial=0.0))), sd, 1.0)
    return [s / scale for s in out], scale


def ar_design(y: np.ndarray, order: int, affine: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """The AR pairs of one ``(T, d)`` series: ``Y (T - r, d)`` and ``X (T - r, d r)``, with a
    last column of ones (``(T - r, d r + 1)``, an offset per mode) when ``affine``."""
    T, d = y.shape
    Y = y[order:]
    parts = [y[order - j:T - j] for j in range(1, order + 1)]
    if affine:
        parts.append(np.ones((T - order, 1)))
    return Y, np.concatenate(parts, axis=1)


def noise_scale(series: list[np.ndarray], floor: float = 1e-3) -> np.ndarray:
    """The average empirical covariance ``(d, d)`` of the first differences (Fox et al. 2011,
    Sec. 6: ``S0 = 0.75 * this``), its eigenvalues floored at ``floor`` times the largest one so
    that a constant channel does not make it singular."""
    d = series[0].shape[1]
    diffs = [np.diff(s, axis=0) for s in series if len(s) > 2]
    if diffs:
        covs = [np.atleast_2d(np.cov(df, rowvar=False)) for df in diffs]
        c = np.mean(covs, axis=0)
    else:
        c = np.eye(d)
    w, V = np.linalg.eigh(0.5 * (c + c.T))
    top = max(float(w.max()), 1e-12)
    w = np.maximum(w, floor * top)
    return (V * w) @ V.T
