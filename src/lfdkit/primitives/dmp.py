r"""Discrete dynamical movement primitive (DMP), the formulation of Pastor et al. (2009).

Equations (Pastor et al. 2009, as restated by Niekum et al. 2013, their eq. 1-4)::

    tau dv/dt = K (g - x) - D v - K (g - x0) s + K f(s)          transformation system
    tau dx/dt = v
    tau ds/dt = -alpha_s s                                       canonical system, s(0) = 1
    f(s)      = sum_i w_i psi_i(s) s / sum_i psi_i(s),  psi_i(s) = exp(-h_i (s - c_i)^2)

``x`` is the position ``(n_dims,)``, ``v = tau dx/dt`` the *scaled* velocity, ``x0`` the start,
``g`` the goal, ``tau`` the duration in seconds (temporal scaling) and ``s`` the phase. The DMP is
critically damped, ``D = 2 sqrt(K)``. Unlike Ijspeert's original, ``f`` is not multiplied by
``g - x0``: ``g == x0`` on a dimension needs no special case and nothing is divided by it, and a
new goal does not mirror or blow up the learned shape.

Learning (Niekum et al. eq. 4): from a demonstration ``y(t)`` with ``tau = t[-1] - t[0]``,
``x0 = y(0)``, ``g = y(T)``, the target forcing term is::

    f_target(s) = (tau^2 y'' + D tau y') / K - (g - y) + (g - x0) s

and the weights ``w (n_basis, n_dims)`` minimise the ridge regression
``sum_t q_t ||Phi_t w - f_target,t||^2 + ridge ||w||^2`` with trapezoid weights ``q_t`` (so
non-uniform timestamps are handled as a time integral); derivatives come from second-order
finite differences on the demonstration's own timestamps.

Rollout: with ``s(t) = exp(-alpha_s t/tau)`` and ``f`` precomputed, the open-loop system is
linear time-invariant, ``tau dv = -K x - D v + u(t)``, ``u = K (g - (g - x0) s + f(s))``; it is
discretised exactly for an input linear between samples (first-order hold, closed-form matrix
exponential of the critically damped system, see :func:`lfdkit.primitives._kernels.
foh_coefficients`) and run as a linear recurrence over all dimensions at once, compiled by numba
(``backend="numba"``) or in plain NumPy/Python (``backend="numpy"``, the reference). Steps longer
than ``max_step * tau`` are subdivided internally; one sample per requested time comes back.

References: P. Pastor, H. Hoffmann, T. Asfour, S. Schaal, "Learning and generalization of motor
skills by learning from demonstration", ICRA 2009. S. Niekum, S. Osentoski, G. Konidaris,
A. G. Barto, "Learning and generalization of complex tasks from unstructured demonstrations",
IROS 2012 / "Incremental semantically grounded learning from demonstration", RSS 2013.

>>> import numpy as np
>>> t = np.linspace(0.0, 1.0, 200)
>>> y = np.c_[np.sin(np.pi * t) ** 2, 3 * t ** 2 - 2 * t ** 3]  # at rest at both ends
>>> dmp = DMP(n_basis=30).fit(t, y)
>>> x = dmp.rollout()
>>> x.shape, bool(np.abs(x - y).max() < 1e-2)
((200, 2), True)
>>> dmp.rollout(np.linspace(0.0, 2.0, 7), goal=[3.0, 0.0], tau=2.0).shape
(7, 2)
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.linalg import solve

from lfdkit.primitives import _kernels
from lfdkit.primitives._common import (
    SCHEMA_VERSION,
    basis_centers,
    check_dict,
    check_positive,
    check_times,
    check_trajectory,
    check_vector,
    forcing_features,
    phase,
    trapezoid_weights,
)

__all__ = ["DMP", "internal_grid", "ridge_fit"]


def ridge_fit(feats: np.ndarray, target: np.ndarray, q: np.ndarray, ridge: float) -> np.ndarray:
    """``argmin_w sum_t q_t ||feats_t w - target_t||^2 + ridge ||w||^2``: ``(n_basis, n_dims)``.

    ``feats (n, n_basis)``, ``target (n, n_dims)``, sample weights ``q (n,)``; one Cholesky
    solve for all dimensions.
    """
    qf = feats * q[:, None]
    gram = feats.T @ qf
    gram[np.diag_indices_from(gram)] += ridge
    return solve(gram, qf.T @ target, assume_a="pos")


def internal_grid(t_rel: np.ndarray, max_h: float) -> tuple[np.ndarray, np.ndarray]:
    """Subdivide the intervals of ``t_rel (n,)`` into equal pieces no longer than ``max_h``.

    Returns the fine grid ``(m,)`` and the indices ``(n,)`` of the requested times in it.
    """
    h = np.diff(t_rel)
    pieces = np.maximum(1, np.ceil(h / max_h - 1e-9).astype(int))
    if np.all(pieces == 1):
        return t_rel, np.arange(len(t_rel))
    idx = np.concatenate([[0], np.cumsum(pieces)])
    start = np.repeat(t_rel[:-1], pieces)
    step = np.repeat(h / pieces, pieces)
    k = np.arange(idx[-1]) - np.repeat(idx[:-1], pieces)
    fine = np.append(start + k * step, t_rel[-1])
    return fine, idx


def _discretisation(h: np.ndarray, tau: float, k: float):
    """FOH matrices for steps ``h``; computed once when the grid is uniform."""
    if len(h) > 1 and np.ptp(h) <= 1e-12 * h[0]:
        phi, g0, g1 = _kernels.foh_coefficients(h[:1], tau, k)
        m = len(h)
        return np.repeat(phi, m, axis=0), np.repeat(g0, m, axis=0), np.repeat(g1, m, axis=0)
    return _kernels.foh_coefficients(h, tau, k)


class DMP:
    """Discrete DMP of Pastor et al. (2009); the equations are in the module docstring.

    Parameters
    ----------
    n_basis : number of Gaussian basis functions per dimension.
    stiffness : ``K``; the damping is ``D = 2 sqrt(K)`` (critically damped).
    alpha_s : decay of the phase, ``s(tau) = exp(-alpha_s)`` at the end of the movement.
    overlap : width of a basis in units of the spacing of the centres.
    ridge : Tikhonov regularisation of the weight regression.
    max_step : longest internal integration step, as a fraction of ``tau``.
    backend : "auto" (numba where available), "numba" or "numpy".

    Attributes (after :meth:`fit`)
    -------------------------------
    weights_ : (n_basis, n_dims) forcing-term weights.
    t_ : (n_steps,) the demonstration's timestamps.
    start_, goal_ : (n_dims,) the demonstration's first and last sample.
    tau_ : the demonstration's duration in seconds.
    start, goal, tau : the current start, goal and duration, used by :meth:`rollout` and
        :meth:`step` unless overridden; they may be changed at any time (a goal shifted into a
        new object frame, a slower execution).
    """

    _kind = "DMP"

    def __init__(self, n_basis: int = 50, stiffness: float = 1000.0, alpha_s: float = 3.0,
                 overlap: float = 1.0, ridge: float = 1e-10, max_step: float = 2e-3,
                 backend: str = "auto") -> None:
        self.n_basis = n_basis
        self.stiffness = stiffness
        self.alpha_s = alpha_s
        self.overlap = overlap
        self.ridge = ridge
        self.max_step = max_step
        self.backend = backend

    # -- parameters -------------------------------------------------------------------------
    def _check_params(self) -> None:
        if int(self.n_basis) != self.n_basis or self.n_basis < 1:
            raise ValueError(f"n_basis must be a positive integer, got {self.n_basis!r}")
        for name in ("stiffness", "alpha_s", "overlap", "max_step"):
            check_positive(getattr(self, name), name)
        if not np.isfinite(self.ridge) or self.ridge < 0:
            raise ValueError(f"ridge must be >= 0, got {self.ridge!r}")

    @property
    def damping(self) -> float:
        """``D = 2 sqrt(K)``."""
        return 2.0 * math.sqrt(self.stiffness)

    def _basis(self) -> tuple[np.ndarray, np.ndarray]:
        return basis_centers(int(self.n_basis), float(self.alpha_s), float(self.overlap))

    def _check_fitted(self) -> None:
        if not hasattr(self, "weights_"):
            raise ValueError(f"this {type(self).__name__} is not fitted; call fit(t, y) first")

    @property
    def n_dims_(self) -> int:
        self._check_fitted()
        return self.weights_.shape[1]

    def _check_state(self, value: Any, name: str) -> np.ndarray:
        """A position ``(n_dims,)`` given by a user, validated."""
        return check_vector(value, self.n_dims_, name)

    @property
    def start(self) -> np.ndarray:
        self._check_fitted()
        return self._start

    @start.setter
    def start(self, value: Any) -> None:
        self._start = self._check_state(value, "start")

    @property
    def goal(self) -> np.ndarray:
        self._check_fitted()
        return self._goal

    @goal.setter
    def goal(self, value: Any) -> None:
        self._goal = self._check_state(value, "goal")

    @property
    def tau(self) -> float:
        self._check_fitted()
        return self._tau

    @tau.setter
    def tau(self, value: Any) -> None:
        self._tau = check_positive(value, "tau")

    # -- learning ---------------------------------------------------------------------------
    def forcing_target(self, t: Any, y: Any) -> np.ndarray:
        """``f_target (n_steps, n_dims)`` of a demonstration (Niekum et al. 2013, eq. 4)."""
        t, y = check_trajectory(t, y)
        tau = t[-1] - t[0]
        k, d = float(self.stiffness), self.damping
        yd = np.gradient(y, t, axis=0, edge_order=2)
        ydd = np.gradient(yd, t, axis=0, edge_order=2)
        s = phase(t - t[0], tau, float(self.alpha_s))
        g, x0 = y[-1], y[0]
        return (tau * tau * ydd + d * tau * yd) / k - (g - y) + np.outer(s, g - x0)

    def fit(self, t: Any, y: Any) -> DMP:
        """Learn the weights from one demonstration ``t (n_steps,)``, ``y (n_steps, n_dims)``.

        ``t`` may be non-uniform; it must be strictly increasing with at least 3 samples.
        Returns ``self``.
        """
        self._check_params()
        t, y = check_trajectory(t, y)
        f_target = self.forcing_target(t, y)
        tau = t[-1] - t[0]
        s = phase(t - t[0], tau, float(self.alpha_s))
        feats = forcing_features(s, *self._basis(), backend=self.backend)
        self.weights_ = ridge_fit(feats, f_target, trapezoid_weights(t), float(self.ridge))
        self.t_ = t.copy()
        self.start_, self.goal_, self.tau_ = y[0].copy(), y[-1].copy(), float(tau)
        self.reset()
        return self

    def reset(self) -> DMP:
        """Restore ``start``, ``goal`` and ``tau`` to the demonstration's."""
        self._check_fitted()
        self._start, self._goal, self._tau = self.start_.copy(), self.goal_.copy(), self.tau_
        return self

    def forcing(self, s: Any, backend: str | None = None) -> np.ndarray:
        """The learned forcing term ``f(s)``: ``(n, n_dims)`` for phases ``s (n,)``."""
        self._check_fitted()
        s = np.atleast_1d(np.asarray(s, dtype=float))
        return forcing_features(s, *self._basis(), backend=backend or self.backend) \
            @ self.weights_

    # -- execution --------------------------------------------------------------------------
    def _resolve(self, t, start, goal, tau):
        self._check_fitted()
        tau = self.tau if tau is None else check_positive(tau, "tau")
        if t is None:
            t = self.t_[0] + (self.t_ - self.t_[0]) * (tau / self.tau_)
        t = check_times(t, "t", min_len=1)
        x0 = self.start if start is None else self._check_state(start, "start")
        g = self.goal if goal is None else self._check_state(goal, "goal")
        return t, x0, g, tau

    def _input(self, s: np.ndarray, x0: np.ndarray, g: np.ndarray,
               backend: str | None = None) -> np.ndarray:
        """``u (n, n_dims) = K (g - (g - x0) s + f(s))``."""
        f = self.forcing(s, backend)
        return float(self.stiffness) * (g - np.outer(s, g - x0) + f)

    def rollout(self, t: Any = None, start: Any = None, goal: Any = None, tau: Any = None, *,
                return_velocity: bool = False, backend: str | None = None):
        """Open-loop rollout: one sample per requested time.

        Parameters
        ----------
        t : (n,) strictly increasing times in seconds; the movement starts at ``t[0]`` with zero
            velocity. Default: the demonstration's timestamps, stretched by ``tau / tau_``.
        start, goal : (n_dims,) overrides of ``self.start`` / ``self.goal`` for this call.
        tau : duration in seconds; default ``self.tau``.
        return_velocity : also return ``dx/dt (n, n_dims)``.
        backend : "numba" or "numpy" (the plain reference); default ``self.backend``.

        Returns
        -------
        x : (n, n_dims) positions, or ``(x, dx/dt)``.
        """
        t, x0, g, tau = self._resolve(t, start, goal, tau)
        t_rel = t - t[0]
        fine, idx = internal_grid(t_rel, float(self.max_step) * tau)
        s = phase(fine, tau, float(self.alpha_s))
        u = self._input(s, x0, g, backend)
        v0 = np.zeros_like(x0)
        if len(fine) == 1:
            x, v = x0[None, :], v0[None, :]
        else:
            phi, g0, g1 = _discretisation(np.diff(fine), tau, float(self.stiffness))
            x, v = _kernels.lti_recurrence(phi, g0, g1, u, x0, v0,
                                           backend=backend or self.backend)
        if len(idx) != len(fine):
            x, v = x[idx], v[idx]
        return (x, v / tau) if return_velocity else x

    def derivatives(self, x: np.ndarray, v: np.ndarray, s: float,
                    external: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, float]:
        """Right-hand side ``(dx/dt, dv/dt, ds/dt)`` with the current start, goal and tau.

        ``external`` (n_dims,) is added to the transformation system,
        ``tau dv = ... + external`` (a coupling term: obstacle avoidance, a perturbation).
        """
        k, d, tau = float(self.stiffness), self.damping, self.tau
        g, x0 = self.goal, self.start
        f = self.forcing([s])[0]
        acc = k * (g - x) - d * v - k * (g - x0) * s + k * f
        if external is not None:
            acc = acc + external
        return v / tau, acc / tau, -float(self.alpha_s) * s / tau

    def step(self, x: Any, v: Any, s: float, dt: float, external: Any = None
             ) -> tuple[np.ndarray, np.ndarray, float]:
        """Advance the closed-loop DMP by ``dt`` seconds from the *measured* state.

        ``x (n_dims,)`` is the position, ``v (n_dims,)`` the scaled velocity ``tau dx/dt``,
        ``s`` the phase (1 at the start). Pass the robot's measured state to get feedback: a held
        arm stays where it is held, and once released the attractor pulls it back onto the
        movement and to the goal. ``external`` is held constant over the step (see
        :meth:`derivatives`). Integration: classical Runge-Kutta, with substeps no longer than
        ``max_step * tau``. Returns ``(x, v, s)`` after the step.
        """
        self._check_fitted()
        n = self.n_dims_
        x = check_vector(x, n, "x")
        v = check_vector(v, n, "v")
        s = float(s)
        if not np.isfinite(s) or s < 0:
            raise ValueError(f"phase s must be finite and >= 0, got {s!r}")
        dt = check_positive(dt, "dt")
        ext = None if external is None else check_vector(external, n, "external")
        m = max(1, math.ceil(dt / (float(self.max_step) * self.tau) - 1e-9))
        h = dt / m
        for _ in range(m):
            a1 = self.derivatives(x, v, s, ext)
            a2 = self.derivatives(x + h / 2 * a1[0], v + h / 2 * a1[1], s + h / 2 * a1[2], ext)
            a3 = self.derivatives(x + h / 2 * a2[0], v + h / 2 * a2[1], s + h / 2 * a2[2], ext)
            a4 = self.derivatives(x + h * a3[0], v + h * a3[1], s + h * a3[2], ext)
            x = x + h / 6 * (a1[0] + 2 * a2[0] + 2 * a3[0] + a4[0])
            v = v + h / 6 * (a1[1] + 2 * a2[1] + 2 * a3[1] + a4[1])
            s = s * math.exp(-float(self.alpha_s) * h / self.tau)  # the exact phase
        return x, v, s

    # -- serialisation ----------------------------------------------------------------------
    def get_params(self) -> dict[str, Any]:
        return {"n_basis": int(self.n_basis), "stiffness": float(self.stiffness),
                "alpha_s": float(self.alpha_s), "overlap": float(self.overlap),
                "ridge": float(self.ridge), "max_step": float(self.max_step),
                "backend": str(self.backend)}

    def to_dict(self) -> dict[str, Any]:
        """Numbers, strings and arrays only (no pickle): JSON + ``.npz`` friendly."""
        d: dict[str, Any] = {"type": self._kind, "version": SCHEMA_VERSION,
                             "params": self.get_params()}
        if hasattr(self, "weights_"):
            d.update(weights=self.weights_.copy(), t=self.t_.copy(), start_=self.start_.copy(),
                     goal_=self.goal_.copy(), tau_=self.tau_, start=self.start.copy(),
                     goal=self.goal.copy(), tau=self.tau)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> DMP:
        """Inverse of :meth:`to_dict`; ValueError for a malformed dict."""
        check_dict(d, cls._kind)
        try:
            obj = cls(**d["params"])
            obj._check_params()
            if "weights" in d:
                w = np.array(d["weights"], dtype=float)
                if w.ndim != 2 or w.shape[0] != obj.n_basis or not np.all(np.isfinite(w)):
                    raise ValueError(f"weights must be finite ({obj.n_basis}, n_dims)")
                obj.weights_ = w
                obj.t_ = check_times(d["t"], "t", min_len=3)
                obj.start_ = obj._check_state(d["start_"], "start_")
                obj.goal_ = obj._check_state(d["goal_"], "goal_")
                obj.tau_ = check_positive(d["tau_"], "tau_")
                obj.start, obj.goal, obj.tau = d["start"], d["goal"], d["tau"]
        except (KeyError, TypeError) as exc:
            raise ValueError(f"malformed serialised {cls._kind}: {exc!r}") from exc
        return obj
