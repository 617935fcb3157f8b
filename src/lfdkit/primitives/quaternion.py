r"""Quaternion DMP: a DMP on the unit sphere of orientations (Ude et al. 2014, Pastor-style).

Quaternions are ``(w, x, y, z)``, unit norm, as everywhere in lfdkit. With the logarithmic and
exponential maps of unit quaternions (as in Ude et al. 2014)::

    log(q) = arccos(w) u/|u|,  q = (w, u)          (log(1) = 0)
    exp(r) = (cos|r|, sin|r| r/|r|)                (exp(0) = 1)

the rotation vector taking ``q`` to ``g`` is ``2 log(g * conj(q))`` (the shortest way round).
The transformation system of Ude et al. (2014) is written in the Pastor et al. (2009)
form used by :class:`lfdkit.primitives.DMP`, so position and orientation obey the same law::

    tau deta/dt = K 2log(g * conj(q)) - D eta - K 2log(g * conj(q0)) s + K f(s)
    tau dq/dt   = 1/2 eta * q                  (eta = tau omega, omega the angular velocity)
    tau ds/dt   = -alpha_s s

with ``f`` the same normalised Gaussian basis of the phase as the position DMP. Ude et al.
scale ``f`` by ``diag(2 log(g * conj(q0)))`` instead, which divides by zero when an axis does not
rotate; this form needs no such case. Learning (Ude et al.'s target, in this form)::

    f_target = (tau^2 domega/dt + D tau omega) / K - 2log(g * conj(q)) + 2log(g * conj(q0)) s

with ``omega_k = 2 log(q_{k+1} * conj(q_{k-1})) / (t_{k+1} - t_{k-1})`` (one-sided at the
ends), weights by the same trapezoid-weighted ridge regression. Integration: the explicit
midpoint rule with the quaternion advanced by exponential maps,
``q <- exp(h/(2 tau) eta) * q`` (Ude et al.'s update), renormalised every step, so ``q``
stays of unit norm.

Reference: A. Ude, B. Nemec, T. Petric, J. Morimoto, "Orientation in Cartesian space dynamic
movement primitives", ICRA 2014.

>>> import numpy as np
>>> from scipy.spatial.transform import Rotation
>>> t = np.linspace(0.0, 1.0, 100)
>>> angle = np.pi / 2 * (3 * t**2 - 2 * t**3)
>>> q = Rotation.from_rotvec(np.outer(angle, [0, 0, 1])).as_quat(scalar_first=True)
>>> dmp = QuaternionDMP(n_basis=20).fit(t, q)
>>> out = dmp.rollout()
>>> bool(np.allclose(np.linalg.norm(out, axis=1), 1.0)), bool(np.abs(out - q).max() < 1e-2)
(True, True)
"""

from __future__ import annotations

from typing import Any

import numpy as np

from lfdkit.data.transforms import quat_continuity
from lfdkit.primitives import _kernels
from lfdkit.primitives._common import (
    check_positive,
    check_trajectory,
    check_vector,
    forcing_features,
    phase,
    trapezoid_weights,
)
from lfdkit.primitives.dmp import DMP, internal_grid, ridge_fit

__all__ = ["QuaternionDMP", "exp_map", "log_map", "quat_conj", "quat_mul"]


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` of quaternions ``(..., 4)`` (w, x, y, z)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def quat_conj(q: np.ndarray) -> np.ndarray:
    """Conjugate ``(w, -x, -y, -z)`` of quaternions ``(..., 4)``; the inverse of a unit one."""
    q = np.asarray(q, dtype=float)
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def log_map(q: np.ndarray) -> np.ndarray:
    """``2 log(q)``: the rotation vector ``(..., 3)`` (radians) of unit quaternions ``(..., 4)``.

    ``q`` and ``-q`` give the same vector (the shortest rotation, angle <= pi).
    """
    q = np.asarray(q, dtype=float)
    q = np.where(q[..., :1] < 0.0, -q, q)
    u = q[..., 1:]
    n = np.linalg.norm(u, axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(n, q[..., :1])
    safe = np.where(n < 1e-12, 1.0, n)
    return np.where(n < 1e-12, 2.0 * u, angle * u / safe)


def exp_map(r: np.ndarray) -> np.ndarray:
    """``exp(r/2)``: unit quaternions ``(..., 4)`` of rotation vectors ``r (..., 3)``."""
    r = np.asarray(r, dtype=float)
    n = np.linalg.norm(r, axis=-1, keepdims=True)
    safe = np.where(n < 1e-12, 1.0, n)
    u = np.where(n < 1e-12, 0.5 * r, np.sin(0.5 * n) * r / safe)
    return np.concatenate([np.cos(0.5 * n), u], axis=-1)


def _unit(value: Any, name: str) -> np.ndarray:
    q = check_vector(value, 4, name)
    n = np.linalg.norm(q)
    if abs(n - 1.0) > 1e-3:
        raise ValueError(f"{name} must be a unit quaternion (w, x, y, z), its norm is {n:.6g}")
    return q / n


def angular_velocity(t: np.ndarray, q: np.ndarray) -> np.ndarray:
    """World-frame angular velocity ``(n, 3)`` in rad/s of a continuous quaternion path."""
    omega = np.empty((len(t), 3))
    omega[1:-1] = log_map(quat_mul(q[2:], quat_conj(q[:-2]))) / (t[2:] - t[:-2])[:, None]
    omega[0] = log_map(quat_mul(q[1], quat_conj(q[0]))) / (t[1] - t[0])
    omega[-1] = log_map(quat_mul(q[-1], quat_conj(q[-2]))) / (t[-1] - t[-2])
    return omega


class QuaternionDMP(DMP):
    """DMP of orientations; equations in the module docstring.

    Same parameters and attributes as :class:`lfdkit.primitives.DMP`; ``start``, ``goal``,
    ``start_`` and ``goal_`` are unit quaternions ``(4,)``, ``weights_`` is ``(n_basis, 3)``.
    Velocities are the scaled angular velocity ``eta = tau omega (3,)`` in :meth:`step`.
    """

    _kind = "QuaternionDMP"

    def _check_state(self, value: Any, name: str) -> np.ndarray:
        return _unit(value, name)

    def _check_quats(self, t: Any, q: Any) -> tuple[np.ndarray, np.ndarray]:
        t, q = check_trajectory(t, q, width=4, name="q")
        norms = np.linalg.norm(q, axis=1)
        bad = np.flatnonzero(np.abs(norms - 1.0) > 1e-3)
        if bad.size:
            i = int(bad[0])
            raise ValueError(f"q[{i}] is not a unit quaternion (norm {norms[i]:.6g})")
        return t, quat_continuity(q / norms[:, None])

    def forcing_target(self, t: Any, q: Any) -> np.ndarray:
        """``f_target (n_steps, 3)`` of an orientation demonstration ``q (n_steps, 4)``."""
        t, q = self._check_quats(t, q)
        tau = t[-1] - t[0]
        k, d = float(self.stiffness), self.damping
        omega = angular_velocity(t, q)
        domega = np.gradient(omega, t, axis=0, edge_order=2)
        s = phase(t - t[0], tau, float(self.alpha_s))
        g = q[-1]
        e = log_map(quat_mul(g, quat_conj(q)))
        return (tau * tau * domega + d * tau * omega) / k - e + np.outer(s, e[0])

    def fit(self, t: Any, q: Any) -> QuaternionDMP:
        """Learn from orientations ``q (n_steps, 4)`` at times ``t (n_steps,)``; returns self."""
        self._check_params()
        t, q = self._check_quats(t, q)
        f_target = self.forcing_target(t, q)
        tau = t[-1] - t[0]
        s = phase(t - t[0], tau, float(self.alpha_s))
        feats = forcing_features(s, *self._basis(), backend=self.backend)
        self.weights_ = ridge_fit(feats, f_target, trapezoid_weights(t), float(self.ridge))
        self.t_ = t.copy()
        self.start_, self.goal_, self.tau_ = q[0].copy(), q[-1].copy(), float(tau)
        self.reset()
        return self

    @property
    def n_dims_(self) -> int:
        self._check_fitted()
        return 3

    def _integrate(self, t_rel, q0, eta0, g, x0, tau, extra=None, backend=None):
        """Midpoint-rule integration on the grid ``t_rel``; ``q, eta`` at every grid point."""
        h = np.diff(t_rel)
        a = float(self.alpha_s)
        s_k = phase(t_rel[:-1], tau, a)
        s_m = phase(t_rel[:-1] + h / 2, tau, a)
        f_k = self.forcing(s_k, backend)
        f_m = self.forcing(s_m, backend)
        if extra is not None:
            f_k = f_k + extra
            f_m = f_m + extra
        e0 = log_map(quat_mul(g, quat_conj(x0)))
        return _kernels.quat_rollout(h, s_k, s_m, f_k, f_m, q0, eta0, g, e0, tau,
                                     float(self.stiffness), self.damping,
                                     backend=backend or self.backend)

    def rollout(self, t: Any = None, start: Any = None, goal: Any = None, tau: Any = None, *,
                return_velocity: bool = False, backend: str | None = None):
        """Open-loop rollout: unit quaternions ``(n, 4)``, one per requested time.

        Arguments as :meth:`lfdkit.primitives.DMP.rollout`; ``start`` and ``goal`` are unit
        quaternions. With ``return_velocity`` also the angular velocity ``omega (n, 3)``.
        """
        t, x0, g, tau = self._resolve(t, start, goal, tau)
        t_rel = t - t[0]
        if len(t_rel) == 1:
            q, eta = x0[None, :], np.zeros((1, 3))
        else:
            fine, idx = internal_grid(t_rel, float(self.max_step) * tau)
            q, eta = self._integrate(fine, x0, np.zeros(3), g, x0, tau, backend=backend)
            q, eta = q[idx], eta[idx]
        return (q, eta / tau) if return_velocity else q

    def step(self, q: Any, eta: Any, s: float, dt: float, external: Any = None
             ) -> tuple[np.ndarray, np.ndarray, float]:
        """Advance from the measured orientation ``q (4,)`` and ``eta = tau omega (3,)``.

        ``external (3,)`` is added to ``tau deta/dt`` and held over the step. Returns
        ``(q, eta, s)`` after ``dt`` seconds (midpoint rule, substeps of ``max_step * tau``).
        """
        self._check_fitted()
        q = _unit(q, "q")
        eta = check_vector(eta, 3, "eta")
        s = float(s)
        if not np.isfinite(s) or s < 0:
            raise ValueError(f"phase s must be finite and >= 0, got {s!r}")
        dt = check_positive(dt, "dt")
        tau = self.tau
        extra = None
        if external is not None:
            extra = check_vector(external, 3, "external") / float(self.stiffness)
        # the phase is s0 exp(-alpha t/tau): shift the time origin so that it starts at s
        t0 = -np.log(max(s, 1e-300)) * tau / float(self.alpha_s) if s > 0 else 1e6 * tau
        fine, _ = internal_grid(np.array([0.0, dt]), float(self.max_step) * tau)
        qs, etas = self._integrate(t0 + fine, q, eta, self.goal, self.start, tau, extra)
        return qs[-1], etas[-1], s * float(np.exp(-float(self.alpha_s) * dt / tau))
