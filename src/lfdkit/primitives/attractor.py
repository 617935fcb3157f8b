r"""Linear attractor movement primitive with hybrid force/position axes (Manschitz et al. 2020).

Manschitz et al. 2020, eq. 1: a critically damped spring pulls the end effector to a goal
expressed in a coordinate frame that moves with an object::

    ddx = alpha (beta (x_g - x) - dx),        x_g = p_F + R_F g       (g: goal in frame F)

``x (n_dims,)`` is the world position, ``(p_F, R_F)`` the frame's world pose at the current
time, so the goal follows the object. Each axis *of the frame* is either position- or
force-controlled (hybrid control, their eq. 2): with ``m_i = 1`` on position axes and ``0`` on force
axes, the selection matrix in the world is ``S = R_F diag(m) R_F^T``, the position controller
acts on ``S (alpha (beta (x_g - x) - dx))`` and the force controller on the target
``F = R_F ((1 - m) * f)``, ``f`` the force target in the frame. The controller
(``lfdkit.sim.control``) combines them as ``u = J^T (Lambda S ddx + (I - S) F)``.

Learning: the goal is the demonstration's last position expressed in the frame at the
last sample; the force target is the mean force over the demonstration, expressed in the frame,
on the force axes (zero on position axes). ``beta = alpha / 4`` by default makes the attractor
critically damped.

Gains per axis (beyond the paper): ``alpha`` may be one gain per axis of the frame, so that
``ddx_F = alpha_i (beta_i (g_i - x_i) - dx_i)`` on frame axis ``i``. Each axis then converges at
its own pace while the motion still ends, at rest, at the goal: a box lifted faster than it is
carried over rises before it travels, as the teacher's did, instead of cutting the corner into
the tower beside it. :func:`axis_rates` measures each axis's pace on demonstrated segments.

Rollout integrates the attractor on all axes exactly (matrix exponential), the goal held
between samples (zero-order hold of the frame's pose): a kinematic preview of the movement.

Reference: S. Manschitz, M. Gienger, J. Kober, J. Peters, "Learning sequential force
interaction skills", Robotics 9(2):45, 2020.

>>> import numpy as np
>>> t = np.linspace(0.0, 1.0, 50)
>>> y = np.outer(1 - np.exp(-5 * t), [0.2, 0.0, 0.1])
>>> mp = AttractorMP(alpha=20.0).fit(t, y)
>>> np.round(mp.goal_world(), 3)
array([0.199, 0.   , 0.099])
>>> moved = np.array([1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0])  # the object moved 1 m along x
>>> np.round(mp.rollout(np.linspace(0, 3, 4), start=y[0], frame_poses=moved)[-1], 3)
array([1.199, 0.   , 0.099])
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.linalg import expm

from lfdkit.data import transforms as tf
from lfdkit.data.frames import Frame
from lfdkit.primitives._common import (
    SCHEMA_VERSION,
    check_dict,
    check_positive,
    check_times,
    check_trajectory,
    check_vector,
)

__all__ = ["MODES", "AttractorCommand", "AttractorMP", "axis_rates"]

MODES = ("position", "force")


@dataclass(frozen=True)
class AttractorCommand:
    """What the hybrid controller gets: world-frame arrays.

    acceleration : (n_dims,) desired acceleration, already projected by ``selection``.
    force : (n_dims,) desired contact force on the force axes (zero elsewhere).
    selection : (n_dims, n_dims) projector onto the position-controlled subspace.
    """

    acceleration: np.ndarray
    force: np.ndarray
    selection: np.ndarray


class AttractorMP:
    """Attractor MP of Manschitz et al. 2020, eq. 1; equations in the module docstring.

    Parameters
    ----------
    alpha : gain ``alpha`` (1/s), or one per axis of the frame (module docstring).
    beta : gain ``beta`` (1/s), or one per axis; default ``alpha / 4`` (critically damped).
    frame : the :class:`lfdkit.data.frames.Frame` the goal is expressed in (None: world). It
        names the frame for the pipeline; its pose is passed to the methods as ``frame_pose``.
    modes : control mode per frame axis, "position" or "force"; default all "position".

    Attributes (after :meth:`fit`)
    -------------------------------
    goal_ : (n_dims,) goal in the frame.  force_target_ : (n_dims,) force target in the frame.
    n_dims_ : dimension.  duration_ : the demonstration's duration in seconds.
    """

    _kind = "AttractorMP"

    def __init__(self, alpha: float | tuple[float, ...] = 25.0,
                 beta: float | tuple[float, ...] | None = None,
                 frame: Frame | None = None, modes: tuple[str, ...] | None = None) -> None:
        self.alpha = alpha
        self.beta = beta
        self.frame = frame
        self.modes = modes

    # -- parameters -------------------------------------------------------------------------
    @property
    def per_axis(self) -> bool:
        """Whether the gains differ per axis (given as sequences)."""
        return np.ndim(self.alpha) > 0 or np.ndim(self.beta) > 0

    @property
    def beta_(self) -> float | np.ndarray:
        if self.beta is None:
            return np.asarray(self.alpha, dtype=float) / 4.0 if self.per_axis else (
                float(self.alpha) / 4.0)
        return np.asarray(self.beta, dtype=float) if self.per_axis else float(self.beta)

    def _gains(self) -> tuple[Any, Any]:
        """``(alpha, beta)``: floats, or arrays ``(n_dims,)`` with per-axis gains."""
        if not self.per_axis:
            return float(self.alpha), self.beta_
        a = np.broadcast_to(np.asarray(self.alpha, dtype=float), (self.n_dims_,))
        return a, np.broadcast_to(self.beta_, (self.n_dims_,))

    def _check_params(self, n_dims: int) -> tuple[str, ...]:
        for name, v in (("alpha", self.alpha), ("beta", self.beta_)):
            arr = np.atleast_1d(np.asarray(v, dtype=float))
            if arr.ndim != 1 or len(arr) not in (1, n_dims) or not np.all(np.isfinite(arr)) \
                    or np.any(arr <= 0.0):
                raise ValueError(f"{name} must be a positive finite number or one per axis "
                                 f"({n_dims}), got {v!r}")
        if self.frame is not None and not isinstance(self.frame, Frame):
            raise ValueError(f"frame must be a lfdkit.data.frames.Frame or None, got "
                             f"{type(self.frame).__name__}")
        modes = ("position",) * n_dims if self.modes is None else tuple(self.modes)
        if len(modes) != n_dims:
            raise ValueError(f"modes has {len(modes)} entries for {n_dims} dimensions")
        bad = [m for m in modes if m not in MODES]
        if bad:
            raise ValueError(f"unknown control mode(s) {bad}, not in {MODES}")
        return modes

    def _check_fitted(self) -> None:
        if not hasattr(self, "goal_"):
            raise ValueError("this AttractorMP is not fitted; call fit(t, y) first")

    @property
    def mask_(self) -> np.ndarray:
        """``m (n_dims,)``: 1 on position axes, 0 on force axes (frame axes)."""
        self._check_fitted()
        return np.array([1.0 if m == "position" else 0.0 for m in self.modes_])

    # -- frames -----------------------------------------------------------------------------
    def _frame(self, frame_pose: Any, n: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Frame position ``(d,)`` and rotation ``(d, d)``; identity for None."""
        d = self.n_dims_ if n is None else n
        if frame_pose is None:
            return np.zeros(d), np.eye(d)
        pose = np.asarray(frame_pose, dtype=float)
        if d != 3:
            raise ValueError(f"frame poses need 3-D positions, this primitive has {d} dims")
        if pose.shape != (7,) or not np.all(np.isfinite(pose)):
            raise ValueError(f"frame_pose must be a finite (7,) pose, got shape {pose.shape}")
        return pose[:3], tf.to_matrix(pose)[:3, :3]

    def _frame_seq(self, frame_poses: Any, n: int, d: int):
        """Frame positions ``(n, d)`` and rotations ``(n, d, d)`` for a sequence of samples."""
        if frame_poses is None:
            return np.zeros((n, d)), np.broadcast_to(np.eye(d), (n, d, d))
        a = np.asarray(frame_poses, dtype=float)
        if a.shape == (7,):
            a = np.broadcast_to(a, (n, 7))
        if d != 3:
            raise ValueError(f"frame poses need 3-D positions, this primitive has {d} dims")
        if a.shape != (n, 7) or not np.all(np.isfinite(a)):
            raise ValueError(f"frame_poses must be finite (7,) or ({n}, 7), got {a.shape}")
        m = tf.to_matrix(a)
        return a[:, :3], m[:, :3, :3]

    def goal_world(self, frame_pose: Any = None) -> np.ndarray:
        """``x_g = p_F + R_F g``: the goal ``(n_dims,)`` in the world for the frame's pose."""
        self._check_fitted()
        p, r = self._frame(frame_pose)
        return p + r @ self.goal_

    def selection(self, frame_pose: Any = None) -> np.ndarray:
        """``S = R_F diag(m) R_F^T (n_dims, n_dims)``: projector onto the position axes."""
        self._check_fitted()
        _, r = self._frame(frame_pose)
        return (r * self.mask_) @ r.T

    # -- learning ---------------------------------------------------------------------------
    def fit(self, t: Any, y: Any, frame_poses: Any = None, forces: Any = None) -> AttractorMP:
        """Learn goal (and force target) from one segment.

        Parameters
        ----------
        t : (n_steps,) timestamps; y : (n_steps, n_dims) world positions.
        frame_poses : (n_steps, 7) or (7,) world poses of ``frame`` (None: world frame).
        forces : (n_steps, n_dims) measured contact forces in the world (N); needed when an
            axis is force-controlled, ignored otherwise.
        """
        t, y = check_trajectory(t, y)
        n, d = y.shape
        self.modes_ = self._check_params(d)
        p, r = self._frame_seq(frame_poses, n, d)
        self.n_dims_ = d
        self.goal_ = r[-1].T @ (y[-1] - p[-1])
        self.force_target_ = np.zeros(d)
        if "force" in self.modes_:
            if forces is None:
                raise ValueError("force-controlled axes need the demonstration's forces")
            _, f = check_trajectory(t, forces, width=d, name="forces")
            local = np.einsum("nji,nj->ni", r, f)  # R^T f per sample
            self.force_target_ = local.mean(axis=0) * (1.0 - self.mask_)
        self.duration_ = float(t[-1] - t[0])
        return self

    # -- execution --------------------------------------------------------------------------
    def acceleration(self, x: Any, dx: Any, frame_pose: Any = None) -> np.ndarray:
        """``alpha (beta (x_g - x) - dx)`` on all axes, ``(n_dims,)`` (per-axis gains on the
        frame's axes)."""
        self._check_fitted()
        x = check_vector(x, self.n_dims_, "x")
        dx = check_vector(dx, self.n_dims_, "dx")
        a, b = self._gains()
        if not self.per_axis:
            return a * (b * (self.goal_world(frame_pose) - x) - dx)
        _, r = self._frame(frame_pose)
        return r @ (a * (b * (r.T @ (self.goal_world(frame_pose) - x)) - r.T @ dx))

    def command(self, x: Any, dx: Any, frame_pose: Any = None) -> AttractorCommand:
        """The hybrid force/position command for the current state (world frame)."""
        sel = self.selection(frame_pose)
        _, r = self._frame(frame_pose)
        return AttractorCommand(acceleration=sel @ self.acceleration(x, dx, frame_pose),
                                force=r @ ((1.0 - self.mask_) * self.force_target_),
                                selection=sel)

    def transition(self, h: float) -> np.ndarray:
        """``Phi (2, 2)``: the exact map of ``(x - x_g, dx)`` over ``h`` seconds, per axis (the
        same on every axis, in any coordinates the goal is held in); with per-axis gains
        ``(n_dims, 2, 2)``, one per axis of the frame."""
        a, b = self._gains()
        if not self.per_axis:
            return expm(np.array([[0.0, 1.0], [-a * b, -a]]) * h)
        return np.stack([expm(np.array([[0.0, 1.0], [-ai * bi, -ai]]) * h)
                         for ai, bi in zip(a, b, strict=True)])

    def step(self, x: Any, dx: Any, dt: float, frame_pose: Any = None
             ) -> tuple[np.ndarray, np.ndarray]:
        """Exact step of ``dt`` seconds on all axes, the goal held: ``(x, dx)`` after it."""
        self._check_fitted()
        x = check_vector(x, self.n_dims_, "x")
        dx = check_vector(dx, self.n_dims_, "dx")
        phi = self.transition(check_positive(dt, "dt"))
        g = self.goal_world(frame_pose)
        if self.per_axis:   # in the frame's axes
            _, r = self._frame(frame_pose)
            e, v = r.T @ (x - g), r.T @ dx
            return (g + r @ (phi[:, 0, 0] * e + phi[:, 0, 1] * v),
                    r @ (phi[:, 1, 0] * e + phi[:, 1, 1] * v))
        e = x - g
        return g + phi[0, 0] * e + phi[0, 1] * dx, phi[1, 0] * e + phi[1, 1] * dx

    def rollout(self, t: Any = None, start: Any = None, frame_poses: Any = None,
                start_velocity: Any = None, *, return_velocity: bool = False):
        """Positions ``(n, n_dims)``, one per requested time ``t (n,)``.

        Default ``t``: 200 samples over three times the demonstration's duration. ``start``
        defaults to the goal's world position in the first frame pose (the rest position);
        ``frame_poses`` is (7,) or (n, 7), the goal held between samples.
        """
        self._check_fitted()
        d = self.n_dims_
        if t is None:
            t = np.linspace(0.0, 3.0 * max(self.duration_, 1e-3), 200)
        t = check_times(t, "t", min_len=1)
        n = len(t)
        p, r = self._frame_seq(frame_poses, n, d)
        goals = p + np.einsum("nij,j->ni", r, self.goal_)
        x = goals[0].copy() if start is None else check_vector(start, d, "start")
        v = np.zeros(d) if start_velocity is None else check_vector(start_velocity, d,
                                                                     "start_velocity")
        xs, vs = np.empty((n, d)), np.empty((n, d))
        xs[0], vs[0] = x, v
        h = np.diff(t)
        cache: dict[float, np.ndarray] = {}
        for k in range(n - 1):
            phi = cache.get(h[k])
            if phi is None:
                phi = cache[h[k]] = self.transition(h[k])
            if phi.ndim == 3:   # per-axis gains, in the frame's axes
                rk = r[k]
                e, vl = rk.T @ (x - goals[k]), rk.T @ v
                x = goals[k] + rk @ (phi[:, 0, 0] * e + phi[:, 0, 1] * vl)
                v = rk @ (phi[:, 1, 0] * e + phi[:, 1, 1] * vl)
            else:
                e = x - goals[k]
                x, v = goals[k] + phi[0, 0] * e + phi[0, 1] * v, phi[1, 0] * e + phi[1, 1] * v
            xs[k + 1], vs[k + 1] = x, v
        return (xs, vs) if return_velocity else xs

    # -- serialisation ----------------------------------------------------------------------
    def get_params(self) -> dict[str, Any]:
        def num(v):
            return [float(a) for a in np.ravel(v)] if np.ndim(v) > 0 else float(v)

        return {"alpha": num(self.alpha),
                "beta": None if self.beta is None else num(self.beta),
                "frame": None if self.frame is None else self.frame.to_dict(),
                "modes": None if self.modes is None else [str(m) for m in self.modes]}

    def to_dict(self) -> dict[str, Any]:
        """Numbers, strings and arrays only (no pickle)."""
        d: dict[str, Any] = {"type": self._kind, "version": SCHEMA_VERSION,
                             "params": self.get_params()}
        if hasattr(self, "goal_"):
            d.update(goal=self.goal_.copy(), force_target=self.force_target_.copy(),
                     modes_=list(self.modes_), duration=self.duration_)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> AttractorMP:
        """Inverse of :meth:`to_dict`; ValueError for a malformed dict."""
        check_dict(d, cls._kind)
        try:
            p = dict(d["params"])
            if p.get("frame") is not None:
                p["frame"] = Frame.from_dict(p["frame"])
            if p.get("modes") is not None:
                p["modes"] = tuple(p["modes"])
            for key in ("alpha", "beta"):
                if isinstance(p.get(key), (list, tuple)):
                    p[key] = tuple(float(a) for a in p[key])
            obj = cls(**p)
            if "goal" in d:
                goal = np.array(d["goal"], dtype=float)
                if goal.ndim != 1:
                    raise ValueError("goal must be a vector")
                n = len(goal)
                obj.modes_ = obj._check_params(n)
                if list(obj.modes_) != list(d["modes_"]):
                    raise ValueError("modes_ do not match the parameters")
                obj.n_dims_ = n
                obj.goal_ = check_vector(goal, n, "goal")
                obj.force_target_ = check_vector(d["force_target"], n, "force_target")
                obj.duration_ = float(d["duration"])
        except (KeyError, TypeError) as exc:
            raise ValueError(f"malformed serialised {cls._kind}: {exc!r}") from exc
        return obj


def _rest_response(tau: np.ndarray) -> np.ndarray:
    """``1 - (1 + tau) e^-tau``: a critically damped attractor's progress from rest."""
    return 1.0 - (1.0 + tau) * np.exp(-tau)


def axis_rates(trajectories: Any, *, min_travel: float = 0.02,
               bounds: tuple[float, float] = (0.3, 30.0)) -> np.ndarray:
    """Each axis's pace on demonstrated segments: ``omega_i`` (1/s), ``(n_dims,)``.

    For axis ``i``, ``omega_i`` is the natural frequency whose critically damped step response
    from rest, ``1 - (1 + omega t) e^(-omega t)``, best fits (least squares, each segment
    weighted by its travel) the axis's progress ``(x_i(t) - x_i(0)) / (x_i(T) - x_i(0))`` over
    the segments that travel at least ``min_travel`` on it; NaN where none does.
    ``trajectories`` is a sequence of ``(t (n,), x (n, n_dims))``, in the frame's coordinates.
    An attractor with ``alpha_i = 2 omega_i`` (and ``beta = alpha / 4``) converges on each axis
    at the pace the segments did.
    """
    from scipy.optimize import minimize_scalar

    data: list[tuple[np.ndarray, np.ndarray]] = []
    for t, x in trajectories:
        t, x = check_trajectory(t, x)
        data.append((t - t[0], x))
    if not data:
        raise ValueError("axis_rates: no trajectories")
    d = data[0][1].shape[1]
    out = np.full(d, np.nan)
    for i in range(d):
        runs = []
        for t, x in data:
            if x.shape[1] != d:
                raise ValueError(f"axis_rates: trajectories of {d} and {x.shape[1]} dims")
            travel = float(x[-1, i] - x[0, i])
            if abs(travel) >= min_travel:
                runs.append((t, (x[:, i] - x[0, i]) / travel, abs(travel)))
        if not runs:
            continue

        def loss(w: float, runs=runs) -> float:
            return float(sum(wt * np.sum((u - _rest_response(w * t)) ** 2)
                             for t, u, wt in runs))

        out[i] = float(minimize_scalar(loss, bounds=bounds, method="bounded",
                                       options={"xatol": 1e-4}).x)
    return out
