"""What goes into and comes out of a simulated task: :class:`Command` and :class:`Observation`.

Neither type depends on MuJoCo, so an executor (or a real robot's adapter) can build and read them
without importing the simulator. A :class:`Command` is validated by :func:`check_command` before
anything in the simulation changes; a bad command raises :class:`CommandError`.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Iterable
from dataclasses import dataclass, field

import numpy as np

from lfdkit.data.segment import CONTROL_MODES
from lfdkit.errors import LfdkitError

__all__ = ["Command", "CommandError", "Observation", "check_command"]


_SELECTIONS: dict[tuple[str, ...], np.ndarray] = {}
"""Selection diagonals by control tuple (a command's ``selection`` is built at every step)."""


class CommandError(LfdkitError, ValueError):
    """A command a task cannot execute (not finite, wrong shape, unknown frame or arm)."""


@dataclass(frozen=True)
class Command:
    """One control step's command for one arm.

    Attributes
    ----------
    pose : ``(7,)`` target pose (x, y, z, qw, qx, qy, qz) of the end effector in ``frame``, or
        None to keep the previous target. In a cylindrical frame the pose (and ``velocity``) is
        still Cartesian, in the frame's local axes, while ``control`` and ``force`` refer to the
        cylinder's radial, tangential and axial directions at the end effector (as the task-space
        data express a cylindrical frame's forces; the frame's own axes within 1 cm of its
        axis).
    frame : the frame ``pose``, ``velocity``, ``control`` and ``force`` are expressed in.
    velocity : ``(6,)`` feed-forward twist (m/s, rad/s) in ``frame``, or None (zero).
    control : per task-space axis of ``frame``, "position" or "force": three entries (the
        translational axes; rotations are position-controlled) or six (x, y, z, rx, ry, rz).
        This is the diagonal of the selection matrix S of Manschitz et al. (2020), eq. 2.
    force : ``(3,)`` or ``(6,)`` force (N) / torque (N m) the end effector applies to the world
        along the force-controlled axes of ``frame``; ignored on position axes.
    gripper : target opening in [0, 1] (1 = open), or None to keep the previous one.
    gripper_force : the most force each finger may apply, N, or None to keep it.
    arm : which arm.
    """

    pose: np.ndarray | None = None
    frame: str = "world"
    velocity: np.ndarray | None = None
    control: tuple[str, ...] = ("position", "position", "position")
    force: np.ndarray | None = None
    gripper: float | None = None
    gripper_force: float | None = None
    arm: str = "right"

    @property
    def selection(self) -> np.ndarray:
        """``(6,)`` diagonal of S: 1.0 on position-controlled axes, 0.0 on force axes."""
        c = tuple(self.control)
        if c not in _SELECTIONS:
            full = c + ("position",) * (6 - len(c))
            _SELECTIONS[c] = np.array([1.0 if m == "position" else 0.0 for m in full])
        return _SELECTIONS[c].copy()


def _vec(value: object, sizes: tuple[int, ...], what: str) -> np.ndarray:
    # The common case, fast: a finite sum means finite entries (an overflowing sum of finite
    # entries takes the slow path, which checks every entry).
    if isinstance(value, np.ndarray) and value.dtype == np.float64 and value.ndim == 1 \
            and value.shape[0] in sizes and math.isfinite(value.sum()):
        return value
    try:
        a = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise CommandError(f"command {what} is not numeric: {value!r}") from None
    if a.shape[0] not in sizes:
        raise CommandError(f"command {what} has {a.shape[0]} values, expected "
                           f"{' or '.join(map(str, sizes))}")
    if not np.all(np.isfinite(a)):
        raise CommandError(f"command {what} is not finite: {a.tolist()}")
    return a


def check_command(cmd: Command, frames: Iterable[str], arms: Iterable[str]) -> None:
    """Raise :class:`CommandError` when ``cmd`` cannot be executed; change nothing."""
    if not isinstance(cmd, Command):
        raise CommandError(f"expected a Command, got {type(cmd).__name__}")
    if not isinstance(arms, Collection):
        arms = list(arms)
    if not isinstance(frames, Collection):
        frames = list(frames)
    if cmd.arm not in arms:
        raise CommandError(f"unknown arm {cmd.arm!r}; this task has {list(arms)}")
    if cmd.frame not in frames:
        raise CommandError(f"unknown frame {cmd.frame!r}; this task has {list(frames)}")
    if cmd.pose is not None:
        p = _vec(cmd.pose, (7,), "pose")
        if math.hypot(*p[3:].tolist()) < 1e-6:
            raise CommandError(f"command pose has a zero quaternion: {p.tolist()}")
    if cmd.velocity is not None:
        _vec(cmd.velocity, (6,), "velocity")
    if len(cmd.control) not in (3, 6) or any(c not in CONTROL_MODES for c in cmd.control):
        raise CommandError(f"command control must be 3 or 6 of {CONTROL_MODES}, got "
                           f"{cmd.control!r}")
    if cmd.force is not None:
        _vec(cmd.force, (3, 6), "force")
    if cmd.gripper is not None:
        g = float(_vec(cmd.gripper, (1,), "gripper")[0])
        if not 0.0 <= g <= 1.0:
            raise CommandError(f"command gripper opening {g} is outside [0, 1]")
    if cmd.gripper_force is not None:
        f = float(_vec(cmd.gripper_force, (1,), "gripper_force")[0])
        if f <= 0.0:
            raise CommandError(f"command gripper_force must be positive, got {f}")


@dataclass(frozen=True)
class Observation:
    """What the robot observes at one control step (every pose in the world frame).

    Attributes
    ----------
    t : simulation time, s.
    ee_pose : arm -> ``(7,)`` end-effector pose.
    gripper : arm -> opening in [0, 1].
    wrench : arm -> ``(6,)`` low-pass filtered wrist wrench (N, N m), world axes, about the
        sensor: the wrench the arm exerts on the gripper (its weight in free air; +F along the
        direction it pushes an obstacle).
    joints : ``(n,)`` joint angles of every arm, rad.
    objects : object name -> ``(7,)`` pose.
    """

    t: float
    ee_pose: dict[str, np.ndarray]
    gripper: dict[str, float]
    wrench: dict[str, np.ndarray]
    joints: np.ndarray
    objects: dict[str, np.ndarray] = field(default_factory=dict)

    def channels(self) -> dict[str, np.ndarray]:
        """The observation as Demonstration channels, each a ``(d,)`` row."""
        out: dict[str, np.ndarray] = {}
        for arm, pose in self.ee_pose.items():
            out[f"ee_pose/{arm}"] = np.asarray(pose, dtype=float)
            out[f"gripper/{arm}"] = np.array([self.gripper[arm]], dtype=float)
            out[f"wrench/{arm}"] = np.asarray(self.wrench[arm], dtype=float)
        out["joints"] = np.asarray(self.joints, dtype=float)
        for name, pose in self.objects.items():
            out[f"objects/{name}"] = np.asarray(pose, dtype=float)
        return out
