"""Operational-space control with a selection matrix for hybrid force/position control.

Notation (one arm, n = 7 joints): ``q`` joint angles, ``M (n, n)`` the joint-space inertia
(``mj_fullM``), ``J (6, n)`` the end-effector Jacobian (``mj_jacSite``; rows: linear, angular,
world axes), ``Lambda = (J M^-1 J^T)^+`` the task-space inertia (pseudo-inverse, rcond
10^-4), ``R`` the rotation of the command frame and ``S = diag(s)``, ``s_i`` in {0, 1}, the
selection matrix on that frame's axes (1 = position control, 0 = force control).

Manschitz et al. (2020), eq. 2, in world coordinates with ``P = R6 S R6^T``
(``R6 = diag(R, R)``)::

    F   = Lambda P (Kp e - Kd (v - v_d))  +  (I - P) (R6 f_d - D_f v)
    tau = J^T F + (I - J^T Jbar^T) M (Kn (q_0 - q) - Dn qdot),   Jbar = M^-1 J^T Lambda

``D_f`` is a viscous damping on the force axes (so a lost contact does not run away), ``e``
is the pose error (position difference; rotation vector of ``q_d q^-1``), ``f_d`` the
wrench the end effector applies along the force axes, and the last term the null-space posture
(dynamically consistent projector; the posture's first joint faces the target). Gravity is
compensated by MuJoCo's ``gravcomp`` on every robot body (:mod:`lfdkit.sim.robot`); ``tau`` is
clipped to the joint torque limits.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from lfdkit.sim.robot import HOME, TORQUE_LIMITS, RobotNames

__all__ = ["Gains", "LinearLaw", "OperationalSpaceController", "rotation_error"]

_NEG_LIMITS = -TORQUE_LIMITS



@dataclass(frozen=True)
class Gains:
    """Controller gains (accelerations per unit error: 1/s^2 and 1/s)."""

    kp_pos: float = 900.0
    kd_pos: float = 60.0
    kp_rot: float = 600.0
    kd_rot: float = 45.0
    kd_force: float = 30.0
    """Viscous damping on force-controlled axes, N s/m (N m s/rad: one fiftieth)."""
    kp_null: float = 40.0
    kd_null: float = 12.0


def rotation_error(q_des: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Rotation vector ``(3,)`` (world axes, rad) of ``q_des q^-1``: the rotation from ``q`` to
    ``q_des``; quaternions ``(4,)`` scalar-first."""
    inv = np.empty(4)
    mujoco.mju_negQuat(inv, q)
    d = np.empty(4)
    mujoco.mju_mulQuat(d, q_des, inv)
    if d[0] < 0.0:
        d = -d
    out = np.empty(3)
    mujoco.mju_quat2Vel(out, d, 1.0)
    return out


def _index(idx: np.ndarray | slice) -> np.ndarray | slice:
    """``idx`` as a slice when its addresses are contiguous (cheaper to index with)."""
    if isinstance(idx, slice):
        return idx
    idx = np.asarray(idx)
    if np.array_equal(idx, np.arange(idx[0], idx[0] + len(idx))):
        return slice(int(idx[0]), int(idx[0]) + len(idx))
    return idx


class OperationalSpaceController:
    """Hybrid force/position operational-space controller for one arm of a compiled model.

    Parameters
    ----------
    model : the compiled model.
    names : the arm's element names (:func:`lfdkit.sim.robot.robot_names`).
    gains : :class:`Gains`.
    posture : ``(7,)`` null-space posture, rad.
    """

    def __init__(self, model: mujoco.MjModel, names: RobotNames, gains: Gains | None = None,
                 posture: np.ndarray | None = None) -> None:
        self.model = model
        self.gains = gains or Gains()
        self.posture = np.array(HOME if posture is None else posture, dtype=float)
        self.site = model.site(names.ee).id
        self.base = model.body(f"{names.prefix}link0").pos.copy()   # the arm's base, world
        jids = [model.joint(j).id for j in names.joints]
        self.dofs = np.array([model.jnt_dofadr[j] for j in jids])
        self.qadr = np.array([model.jnt_qposadr[j] for j in jids])
        self.act = np.array([model.actuator(a).id for a in names.motors])
        self._jac = np.zeros((6, model.nv))
        self._M = np.zeros((model.nv, model.nv))
        # Contiguous addresses (the usual case) index as slices: views, no copies.
        self._vs, self._qs = _index(self.dofs), _index(self.qadr)
        self._eye6, self._eye7 = np.eye(6), np.eye(7)
        g = self.gains
        self._kp = np.array([g.kp_pos] * 3 + [g.kp_rot] * 3)
        self._kd = np.array([g.kd_pos] * 3 + [g.kd_rot] * 3)
        self._kdf = np.array([g.kd_force] * 3 + [g.kd_force / 50.0] * 3)

    def jacobian(self, data: mujoco.MjData) -> np.ndarray:
        """``(6, 7)`` end-effector Jacobian (linear rows first), world axes."""
        mujoco.mj_jacSite(self.model, data, self._jac[:3], self._jac[3:], self.site)
        return self._jac[:, self._vs].copy()

    def plan(self, data: mujoco.MjData, pos: np.ndarray, quat: np.ndarray, vel: np.ndarray,
             rot: np.ndarray, selection: np.ndarray, force: np.ndarray,
             full_inertia: np.ndarray | None = None) -> LinearLaw:
        """The control law of the coming control period, linearised about the current state.

        ``J``, ``M``, ``Lambda`` and the null-space projector are evaluated once per control
        period; the feedback on ``q`` and ``qdot`` then runs at every physics step through
        ``e(q) ~ e_0 - J (q - q_0)`` and ``v = J qdot``:
        ``tau(q, qdot) = tau_0 + K (q - q_0) + D qdot``.

        Parameters
        ----------
        pos, quat : target position ``(3,)`` and orientation ``(4,)``, world frame.
        vel : ``(6,)`` feed-forward twist, world axes.
        rot : ``(3, 3)`` rotation of the command frame (its axes are the columns).
        selection : ``(6,)`` diagonal of S in that frame (1 position, 0 force).
        force : ``(6,)`` wrench the end effector applies on force axes, world axes.
        full_inertia : ``(nv, nv)`` ``mj_fullM`` of ``data`` if the caller has it (two arms share
            one), else computed here.
        """
        g = self.gains
        J = self.jacobian(data)
        full = self._M if full_inertia is None else full_inertia
        if full_inertia is None:
            mujoco.mj_fullM(self.model, data, full)
        vs = self._vs
        M = full[vs, vs] if isinstance(vs, slice) else full[np.ix_(vs, vs)]
        Minv_Jt = np.linalg.solve(M, J.T)
        # Truncated pseudo-inverse (bounded near singular postures), from the eigen-
        # decomposition of the symmetric positive semi-definite J M^-1 J^T.
        w, V = np.linalg.eigh(J @ Minv_Jt)
        inv = np.where(w > 1e-4 * w[-1], 1.0 / np.where(w > 0, w, 1.0), 0.0)
        lam = (V * inv) @ V.T
        e = np.empty(6)
        e[:3] = pos - data.site_xpos[self.site]
        cur = np.empty(4)
        mujoco.mju_mat2Quat(cur, data.site_xmat[self.site])
        e[3:] = rotation_error(quat, cur)
        if np.all(selection == 1.0):             # pure position control: P = I, no force term
            lamP = lam
            F0 = lam @ (self._kp * e + self._kd * vel)
            Dx = lam * self._kd
        else:
            r6 = np.zeros((6, 6))
            r6[:3, :3] = rot
            r6[3:, 3:] = rot
            P = r6 @ np.diag(selection) @ r6.T
            Pf = self._eye6 - P
            lamP = lam @ P
            F0 = lamP @ (self._kp * e + self._kd * vel) + Pf @ force
            Dx = lamP * self._kd + Pf * self._kdf
        q0 = data.qpos[self._qs].copy()
        posture = self.posture.copy()
        posture[0] = np.arctan2(pos[1] - self.base[1], pos[0] - self.base[0])  # face the target
        NtM = (self._eye7 - J.T @ (Minv_Jt @ lam).T) @ M
        tau0 = J.T @ F0 + NtM @ (g.kp_null * (posture - q0))
        K = -J.T @ (lamP * self._kp) @ J - g.kp_null * NtM
        D = -J.T @ Dx @ J - g.kd_null * NtM
        return LinearLaw(tau0 - K @ q0, K, D, self._qs, self._vs)


@dataclass(frozen=True)
class LinearLaw:
    """``tau(q, qdot) = clip(c + K q + D qdot)`` with ``c = tau_0 - K q_0``, valid for one
    control period."""

    c: np.ndarray
    K: np.ndarray
    D: np.ndarray
    qadr: np.ndarray | slice
    dofs: np.ndarray | slice

    def __post_init__(self) -> None:
        object.__setattr__(self, "_q", _index(self.qadr))
        object.__setattr__(self, "_v", _index(self.dofs))

    def torque(self, data: mujoco.MjData) -> np.ndarray:
        """Joint torques ``(7,)`` for the current physics step."""
        tau = self.c + self.K @ data.qpos[self._q] + self.D @ data.qvel[self._v]
        return np.minimum(np.maximum(tau, _NEG_LIMITS), TORQUE_LIMITS)
