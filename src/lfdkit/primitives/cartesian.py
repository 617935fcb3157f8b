r"""Cartesian DMP: a position DMP and a quaternion DMP driven by one shared phase.

A pose ``(x, y, z, qw, qx, qy, qz)`` is split into a position, learned by
:class:`lfdkit.primitives.DMP` (3 dims), and an orientation, learned by
:class:`lfdkit.primitives.QuaternionDMP`; both obey (Pastor et al. 2009; Ude et al. 2014)::

    tau dv/dt   = K (g_p - p) - D v - K (g_p - p0) s + K f_p(s),      tau dp/dt = v
    tau deta/dt = K 2log(g_q * conj(q)) - D eta - K 2log(g_q * conj(q0)) s + K f_q(s)
    tau dq/dt   = 1/2 eta * q
    tau ds/dt   = -alpha_s s                                          one phase for both

The two parts share ``tau``, ``alpha_s`` and the phase ``s`` by construction: there is one
``tau`` attribute and one phase in :meth:`CartesianDMP.step`, so changing the duration can never
desynchronise position and orientation.

>>> import numpy as np
>>> from scipy.spatial.transform import Rotation
>>> t = np.linspace(0.0, 1.0, 100)
>>> r = 3 * t**2 - 2 * t**3
>>> q = Rotation.from_rotvec(np.outer(r, [0.0, 0.0, 1.0])).as_quat(scalar_first=True)
>>> poses = np.c_[np.outer(r, [0.3, 0.0, -0.1]), q]
>>> dmp = CartesianDMP(n_basis=20).fit(t, poses)
>>> dmp.rollout(np.linspace(0.0, 2.0, 5), tau=2.0).shape
(5, 7)
"""

from __future__ import annotations

from typing import Any

import numpy as np

from lfdkit.data import transforms as tf
from lfdkit.primitives._common import SCHEMA_VERSION, check_dict, check_trajectory, check_vector
from lfdkit.primitives.dmp import DMP
from lfdkit.primitives.quaternion import QuaternionDMP

__all__ = ["CartesianDMP"]


class CartesianDMP:
    """Position + orientation DMP on one phase; equations in the module docstring.

    Parameters are those of :class:`lfdkit.primitives.DMP`, used by both parts.

    Attributes (after :meth:`fit`)
    -------------------------------
    position_ : the position :class:`DMP`.
    orientation_ : the :class:`QuaternionDMP`.
    start_, goal_ : the demonstration's first and last pose ``(7,)``; tau_ its duration.
    start, goal : poses ``(7,)``, settable any time; ``tau`` the shared duration.
    """

    _kind = "CartesianDMP"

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

    def get_params(self) -> dict[str, Any]:
        return DMP(**self._params()).get_params()

    def _params(self) -> dict[str, Any]:
        return {k: getattr(self, k) for k in ("n_basis", "stiffness", "alpha_s", "overlap",
                                              "ridge", "max_step", "backend")}

    def _check_fitted(self) -> None:
        if not hasattr(self, "position_"):
            raise ValueError("this CartesianDMP is not fitted; call fit(t, poses) first")

    def fit(self, t: Any, poses: Any) -> CartesianDMP:
        """Learn from poses ``(n_steps, 7)`` at times ``t (n_steps,)``; returns ``self``."""
        t, poses = check_trajectory(t, poses, width=7, name="poses")
        self.position_ = DMP(**self._params()).fit(t, poses[:, :3])
        self.orientation_ = QuaternionDMP(**self._params()).fit(t, poses[:, 3:])
        return self

    # -- shared state -----------------------------------------------------------------------
    @property
    def tau_(self) -> float:
        """The demonstration's duration in seconds."""
        self._check_fitted()
        return self.position_.tau_

    @property
    def start_(self) -> np.ndarray:
        """The demonstration's first pose ``(7,)``."""
        self._check_fitted()
        return np.concatenate([self.position_.start_, self.orientation_.start_])

    @property
    def goal_(self) -> np.ndarray:
        """The demonstration's last pose ``(7,)``."""
        self._check_fitted()
        return np.concatenate([self.position_.goal_, self.orientation_.goal_])

    @property
    def tau(self) -> float:
        self._check_fitted()
        return self.position_.tau

    @tau.setter
    def tau(self, value: Any) -> None:
        self._check_fitted()
        self.position_.tau = value
        self.orientation_.tau = value

    @property
    def start(self) -> np.ndarray:
        self._check_fitted()
        return np.concatenate([self.position_.start, self.orientation_.start])

    @start.setter
    def start(self, value: Any) -> None:
        self._check_fitted()
        p = check_vector(value, 7, "start")
        self.position_.start, self.orientation_.start = p[:3], p[3:]

    @property
    def goal(self) -> np.ndarray:
        self._check_fitted()
        return np.concatenate([self.position_.goal, self.orientation_.goal])

    @goal.setter
    def goal(self, value: Any) -> None:
        self._check_fitted()
        p = check_vector(value, 7, "goal")
        self.position_.goal, self.orientation_.goal = p[:3], p[3:]

    def goal_in_frame(self, frame_then: Any, frame_now: Any) -> np.ndarray:
        """The demonstrated goal carried along with a frame that moved: ``(7,)``.

        ``frame_then`` and ``frame_now`` are the frame's world poses ``(7,)`` at the
        demonstration and now; the goal keeps its pose relative to the frame,
        ``g = F_now * F_then^-1 * goal_`` (Niekum et al. 2013: replay with the goal shifted into
        the segment's coordinate frame). Assign it to ``goal`` to replay there.
        """
        self._check_fitted()
        then = check_vector(frame_then, 7, "frame_then")
        now = check_vector(frame_now, 7, "frame_now")
        return tf.compose(now, tf.relative(then, self.goal_))

    def reset(self) -> CartesianDMP:
        """Restore start, goal and tau to the demonstration's."""
        self._check_fitted()
        self.position_.reset()
        self.orientation_.reset()
        return self

    # -- execution --------------------------------------------------------------------------
    def rollout(self, t: Any = None, start: Any = None, goal: Any = None, tau: Any = None, *,
                return_velocity: bool = False, backend: str | None = None):
        """Poses ``(n, 7)``, one per requested time (arguments as :meth:`DMP.rollout`).

        With ``return_velocity`` also ``(n, 6)``: linear then angular velocity.
        """
        self._check_fitted()
        sp = None if start is None else check_vector(start, 7, "start")
        gp = None if goal is None else check_vector(goal, 7, "goal")
        kw = {"return_velocity": True, "backend": backend}
        p, dp = self.position_.rollout(t, None if sp is None else sp[:3],
                                       None if gp is None else gp[:3], tau, **kw)
        q, w = self.orientation_.rollout(t, None if sp is None else sp[3:],
                                         None if gp is None else gp[3:], tau, **kw)
        poses = np.concatenate([p, q], axis=1)
        return (poses, np.concatenate([dp, w], axis=1)) if return_velocity else poses

    def step(self, pose: Any, velocity: Any, s: float, dt: float, external: Any = None
             ) -> tuple[np.ndarray, np.ndarray, float]:
        """Advance both parts by ``dt`` from the measured pose ``(7,)`` on the shared phase.

        ``velocity (6,)`` is the scaled velocity ``tau (dp/dt, omega)``; ``external (6,)`` is
        added to both transformation systems. Returns ``(pose, velocity, s)``.
        """
        self._check_fitted()
        pose = check_vector(pose, 7, "pose")
        vel = check_vector(velocity, 6, "velocity")
        ext = None if external is None else check_vector(external, 6, "external")
        p, v, s1 = self.position_.step(pose[:3], vel[:3], s, dt,
                                       None if ext is None else ext[:3])
        q, eta, _ = self.orientation_.step(pose[3:], vel[3:], s, dt,
                                           None if ext is None else ext[3:])
        return np.concatenate([p, q]), np.concatenate([v, eta]), s1

    # -- serialisation ----------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """Numbers, strings and arrays only (no pickle)."""
        d: dict[str, Any] = {"type": self._kind, "version": SCHEMA_VERSION,
                             "params": self.get_params()}
        if hasattr(self, "position_"):
            d["position"] = self.position_.to_dict()
            d["orientation"] = self.orientation_.to_dict()
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> CartesianDMP:
        """Inverse of :meth:`to_dict`; ValueError for a malformed dict."""
        check_dict(d, cls._kind)
        try:
            obj = cls(**d["params"])
            if "position" in d:
                obj.position_ = DMP.from_dict(d["position"])
                obj.orientation_ = QuaternionDMP.from_dict(d["orientation"])
                if obj.position_.tau != obj.orientation_.tau:
                    raise ValueError("position and orientation parts have different tau")
        except (KeyError, TypeError) as exc:
            raise ValueError(f"malformed serialised {cls._kind}: {exc!r}") from exc
        return obj
