"""The Directional Normal Distribution (Manschitz et al. 2020, Sec. 3, eq. 3-6, App. A).

A movement primitive with attractor ``mu`` makes the robot move *towards* ``mu``; a segment may
stop before reaching it (the reason the DND exists: an end-point Gaussian would put the
attractor where the segment stopped). The DND scores a point ``x`` with velocity ``v`` by how
well the ray ``x + t v/|v|, t >= 0`` meets a Gaussian ``N(mu, Sigma)``.

Notation (per point, ``u = v / |v|``, ``d = mu - x``, ``P = Sigma^-1``)::

    a = u^T P u          sigma_t = a^(-1/2)
    b = u^T P d          mu_t    = b / a

``t`` is the distance along the ray; conditioned on the Gaussian it is normal with mean
``mu_t`` and standard deviation ``sigma_t`` and restricted to ``t >= 0``. Integrating the
Gaussian along the ray and choosing the paper's constants with ``c1 * d3 = 1`` gives

    log p(x, v) = log N(x; mu, Sigma) + mu_t^2 / (2 sigma_t^2) + log 2 + log Phi(mu_t / sigma_t)

which is evaluated with ``scipy.special.log_ndtr`` (``2 Phi(z) = erfc(-z / sqrt 2)``) so that a
large ``|mu_t / sigma_t|`` cannot overflow. Below a velocity threshold the direction is
undefined and, as the paper says, ``mu_t = 0, sigma_t = 1``: the factor is 1 and the DND is the
Gaussian (a point at rest sits at its attractor). With these constants a point moving towards
``mu`` scores higher than the same point moving away from it.

EM (the paper's Algorithm 1, in its latent-ray form): the E-step takes the posterior of ``t_i``
(a normal truncated to ``t >= 0``) and its first two moments; the M-step sets ``mu`` to the
weighted mean of the expected attractor sightings ``x_i + E[t_i] u_i`` and ``Sigma`` to their
weighted scatter plus ``Var[t_i] u_i u_i^T``, plus ``reg_covar * I``.

The orientation extension (Sec. 3.2, App. B) is :class:`DirectionalNormalRotation`: rotations
as 9-vectors (flattened matrices), the velocity direction taken in that 9-space from a first-
order Taylor expansion of the geodesic at ``alpha = atan2(b, a)`` towards the current mean, and
the mean projected back onto the nearest rotation by SVD after each M-step.
"""

from __future__ import annotations

import numpy as np
from scipy.special import log_ndtr

__all__ = ["DirectionalNormal", "DirectionalNormalRotation", "dnd_logpdf", "nearest_rotation"]

LOG2 = float(np.log(2.0))
LOG2PI = float(np.log(2.0 * np.pi))


def _ray_terms(x: np.ndarray, v: np.ndarray, mu: np.ndarray, prec: np.ndarray,
               min_speed: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per point: unit directions ``u (n, d)``, ``mu_t (n,)``, ``sigma_t (n,)``, moving mask."""
    speed = np.linalg.norm(v, axis=1)
    moving = speed > min_speed
    u = np.zeros_like(v)
    u[moving] = v[moving] / speed[moving, None]
    pu = u @ prec
    a = np.einsum("ij,ij->i", pu, u)
    b = pu @ mu - np.einsum("ij,ij->i", pu, x)
    mu_t = np.zeros(len(x))
    sigma_t = np.ones(len(x))
    ok = moving & (a > 0)
    mu_t[ok] = b[ok] / a[ok]
    sigma_t[ok] = 1.0 / np.sqrt(a[ok])
    return u, mu_t, sigma_t, ok


def dnd_logpdf(x: np.ndarray, v: np.ndarray, mu: np.ndarray, cov: np.ndarray,
               min_speed: float = 1e-3) -> np.ndarray:
    """Log-density of points ``x (n, d)`` with velocities ``v (n, d)`` under DND(mu, cov).

    Returns ``(n,)``; finite for every finite input (see the module docstring for the formula).
    """
    x = np.atleast_2d(np.asarray(x, dtype=float))
    v = np.atleast_2d(np.asarray(v, dtype=float))
    mu = np.asarray(mu, dtype=float)
    cov = np.asarray(cov, dtype=float)
    chol = np.linalg.cholesky(cov)
    prec = np.linalg.inv(cov)
    d = x.shape[1]
    diff = np.linalg.solve(chol, (x - mu).T).T
    log_gauss = -0.5 * (np.sum(diff**2, axis=1) + d * LOG2PI) - np.sum(np.log(np.diag(chol)))
    _, mu_t, sigma_t, ok = _ray_terms(x, v, mu, prec, min_speed)
    z = mu_t / sigma_t
    ray = np.where(ok, 0.5 * z**2 + LOG2 + log_ndtr(z), 0.0)
    return log_gauss + ray


def _truncated_moments(mu_t: np.ndarray, sigma_t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and variance of N(mu_t, sigma_t^2) truncated to t >= 0 (stable for any z)."""
    z = mu_t / sigma_t
    # inverse Mills ratio lambda = phi(z) / Phi(z), via logs to survive z << 0
    lam = np.exp(-0.5 * z**2 - 0.5 * LOG2PI - log_ndtr(z))
    mean = mu_t + sigma_t * lam
    var = sigma_t**2 * np.maximum(1.0 - lam * (z + lam), 1e-12)
    return np.maximum(mean, 0.0), var


class DirectionalNormal:
    """DND over positions (or any Euclidean task-space quantity, e.g. scaled forces).

    Parameters
    ----------
    max_iter, tol : EM stops after ``max_iter`` iterations or when the mean log-likelihood
        improves by less than ``tol`` (None: always ``max_iter`` iterations).
    reg_covar : added to the covariance diagonal (units^2) at each M-step.
    min_speed : speeds below it count as "at rest" (mu_t = 0, sigma_t = 1).

    Attributes
    ----------
    mean_ : (d,) the attractor.  covariance_ : (d, d).  n_iter_ : EM iterations run.
    """

    def __init__(self, *, max_iter: int = 100, tol: float = 1e-6, reg_covar: float = 1e-6,
                 min_speed: float = 1e-3) -> None:
        self.max_iter = max_iter
        self.tol = tol
        self.reg_covar = reg_covar
        self.min_speed = min_speed

    @staticmethod
    def _stack(x, v, weights):
        if isinstance(x, list | tuple):
            xs = np.concatenate([np.atleast_2d(np.asarray(a, float)) for a in x])
            vs = np.concatenate([np.atleast_2d(np.asarray(a, float)) for a in v])
        else:
            xs = np.atleast_2d(np.asarray(x, dtype=float))
            vs = np.atleast_2d(np.asarray(v, dtype=float))
        if xs.shape != vs.shape:
            raise ValueError(f"points {xs.shape} and velocities {vs.shape} differ in shape")
        if len(xs) == 0:
            raise ValueError("no points to fit")
        if not (np.all(np.isfinite(xs)) and np.all(np.isfinite(vs))):
            raise ValueError("points or velocities contain NaN or inf")
        w = np.ones(len(xs)) if weights is None else np.asarray(weights, dtype=float).ravel()
        if w.shape != (len(xs),) or np.any(w < 0) or not np.all(np.isfinite(w)):
            raise ValueError(f"weights must be {len(xs)} finite non-negative numbers")
        return xs, vs, w

    def fit(self, x, v, weights=None, *, init_mean=None, init_cov=None) -> DirectionalNormal:
        """Fit by EM to points ``x`` and velocities ``v``: ``(n, d)`` arrays, or lists of
        per-segment arrays; ``weights (n,)`` optional (responsibilities in an HMM);
        ``init_mean``, ``init_cov`` warm-start EM (an HMM's previous M-step)."""
        xs, vs, w = self._stack(x, v, weights)
        wsum = w.sum()
        if wsum <= 0:
            raise ValueError("weights sum to zero")
        d = xs.shape[1]
        eye = np.eye(d)
        mu = np.average(xs, axis=0, weights=w) if init_mean is None else np.asarray(
            init_mean, float)
        diff = xs - mu
        cov = ((w[:, None] * diff).T @ diff / wsum + (self.reg_covar + 1e-4) * eye
               if init_cov is None else np.asarray(init_cov, float))
        prev = -np.inf
        self.n_iter_ = 0
        for it in range(self.max_iter):
            prec = np.linalg.inv(cov)
            u, mu_t, sigma_t, ok = _ray_terms(xs, vs, mu, prec, self.min_speed)
            et, vt = _truncated_moments(mu_t, sigma_t)
            et = np.where(ok, et, 0.0)
            vt = np.where(ok, vt, 0.0)
            y = xs + et[:, None] * u
            mu = (w[:, None] * y).sum(axis=0) / wsum
            r = y - mu
            cov = ((w[:, None] * r).T @ r + ((w * vt)[:, None] * u).T @ u) / wsum
            cov = 0.5 * (cov + cov.T) + self.reg_covar * eye
            self.n_iter_ = it + 1
            if self.tol is None:  # a fixed number of steps: no likelihood needed
                continue
            ll = float(np.sum(w * dnd_logpdf(xs, vs, mu, cov, self.min_speed)) / wsum)
            if ll - prev < self.tol:
                break
            prev = ll
        self.mean_ = mu
        self.covariance_ = cov
        return self

    def logpdf(self, x, v) -> np.ndarray:
        """Log-density ``(n,)`` of points with velocities under the fitted DND."""
        return dnd_logpdf(x, v, self.mean_, self.covariance_, self.min_speed)

    def n_parameters(self) -> int:
        d = len(self.mean_)
        return d + d * (d + 1) // 2

    def to_dict(self) -> dict:
        return {"mean": self.mean_.tolist(), "covariance": self.covariance_.tolist(),
                "min_speed": self.min_speed}

    @classmethod
    def from_dict(cls, d: dict) -> DirectionalNormal:
        obj = cls(min_speed=float(d.get("min_speed", 1e-3)))
        obj.mean_ = np.asarray(d["mean"], float)
        obj.covariance_ = np.asarray(d["covariance"], float)
        return obj


def nearest_rotation(m: np.ndarray) -> np.ndarray:
    """The rotation matrix nearest (Frobenius) to ``m (3, 3)``: ``U diag(1, 1, det) V^T``."""
    u, _, vt = np.linalg.svd(m)
    s = np.diag([1.0, 1.0, np.sign(np.linalg.det(u @ vt))])
    return u @ s @ vt


def _log_map(r: np.ndarray) -> np.ndarray:
    """Rotation vectors (n, 3) of rotation matrices (n, 3, 3)."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(r).as_rotvec()


class DirectionalNormalRotation:
    """DND over orientations (Manschitz et al. 2020, Sec. 3.2, App. B).

    Rotations are flattened 3x3 matrices (9-vectors); angular velocities ``w`` (rad/s, world
    frame, ``dR/dt = [w]_x R``) give each point its direction in 9-space, taken at the Taylor
    point ``alpha = atan2(b, a)`` towards the current mean (see :meth:`_directions`), so that the
    ray model of :class:`DirectionalNormal` holds on the rotation group. After each M-step the
    mean 9-vector is projected back onto SO(3) with :func:`nearest_rotation`.

    Attributes
    ----------
    mean_ : (3, 3) rotation matrix.  covariance_ : (9, 9).
    """

    def __init__(self, *, max_iter: int = 50, tol: float = 1e-6, reg_covar: float = 1e-4,
                 min_speed: float = 1e-2) -> None:
        self.max_iter = max_iter
        self.tol = tol
        self.reg_covar = reg_covar
        self.min_speed = min_speed

    @staticmethod
    def _skew(k: np.ndarray) -> np.ndarray:
        kx = np.zeros((len(k), 3, 3))
        kx[:, 0, 1], kx[:, 0, 2], kx[:, 1, 2] = -k[:, 2], k[:, 1], -k[:, 0]
        kx[:, 1, 0], kx[:, 2, 0], kx[:, 2, 1] = k[:, 2], -k[:, 1], k[:, 0]
        return kx

    def _directions(self, r: np.ndarray, w: np.ndarray, mean: np.ndarray) -> np.ndarray:
        """Velocities in 9-space, linearised at the Taylor point towards ``mean``.

        A rotation ``R`` turning about the body axis ``k`` follows the geodesic
        ``R(alpha) = R exp(alpha [k]_x) = R (I + sin(alpha) [k]_x + (1 - cos(alpha)) [k]_x^2)``,
        a circle in 9-space, not a ray. Its chord to the point at the angle ``alpha`` of the
        current mean, ``alpha = atan2(b, a)`` with ``a = cos``, ``b = sin`` of the angle between
        ``R`` and the mean, is the straight direction the ray model needs:
        ``R (sin(alpha) [k]_x + (1 - cos(alpha)) [k]_x^2)``; at ``alpha = 0`` it is the
        tangent ``R [k]_x``. Its norm is set to the angular speed (rad/s) for the threshold.
        """
        speed = np.linalg.norm(w, axis=1)
        k_world = np.where(speed[:, None] > 0, w / np.maximum(speed, 1e-300)[:, None], 0.0)
        k_body = np.einsum("nji,nj->ni", r, k_world)  # R^T k
        kx = self._skew(k_body)
        rel = np.einsum("ji,njk->nik", mean, r)  # M^T R
        ang = np.linalg.norm(_log_map(rel), axis=1)
        a, b = np.cos(ang), np.sin(ang)
        alpha = np.arctan2(b, a)[:, None, None]
        chord = np.sin(alpha) * kx + (1.0 - np.cos(alpha)) * (kx @ kx)
        tangent = kx
        use = np.where(alpha > 1e-6, chord, tangent)
        d = (r @ use).reshape(len(r), 9)
        norm = np.linalg.norm(d, axis=1)
        return d * np.where(norm > 0, speed / np.maximum(norm, 1e-300), 0.0)[:, None]

    def fit(self, rotations, angular_velocities, weights=None) -> DirectionalNormalRotation:
        """Fit to rotations ``(n, 3, 3)`` (or quaternions ``(n, 4)`` w x y z) with angular
        velocities ``(n, 3)`` in rad/s."""
        r = self._as_matrices(rotations)
        w = np.asarray(angular_velocities, dtype=float).reshape(-1, 3)
        x = r.reshape(len(r), 9)
        wts = np.ones(len(x)) if weights is None else np.asarray(weights, float).ravel()
        mean = nearest_rotation(np.average(r, axis=0, weights=wts))
        inner = DirectionalNormal(max_iter=1, tol=-np.inf, reg_covar=self.reg_covar,
                                  min_speed=self.min_speed)
        cov = None
        prev = -np.inf
        self.n_iter_ = 0
        for it in range(self.max_iter):
            v = self._directions(r, w, mean)
            inner.fit(x, v, wts, init_mean=mean.ravel())
            if cov is not None:
                inner.covariance_ = 0.5 * (inner.covariance_ + cov)
            mean = nearest_rotation(inner.mean_.reshape(3, 3))
            cov = inner.covariance_
            ll = float(np.average(dnd_logpdf(x, v, mean.ravel(), cov, self.min_speed),
                                  weights=wts))
            self.n_iter_ = it + 1
            if ll - prev < self.tol:
                break
            prev = ll
        self.mean_ = mean
        self.covariance_ = cov
        return self

    @staticmethod
    def _as_matrices(rotations) -> np.ndarray:
        a = np.asarray(rotations, dtype=float)
        if a.ndim == 2 and a.shape[1] == 4:
            from scipy.spatial.transform import Rotation

            return Rotation.from_quat(a, scalar_first=True).as_matrix()
        return a.reshape(-1, 3, 3)

    def logpdf(self, rotations, angular_velocities) -> np.ndarray:
        r = self._as_matrices(rotations)
        w = np.asarray(angular_velocities, dtype=float).reshape(-1, 3)
        v = self._directions(r, w, self.mean_)
        return dnd_logpdf(r.reshape(len(r), 9), v, self.mean_.ravel(), self.covariance_,
                          self.min_speed)

    def n_parameters(self) -> int:
        return 3 + 45
