"""Task-space projection: the robot's state expressed in every candidate frame.

For each arm and each frame ``F`` with world pose ``X_F(t)``:

- ``position[arm][F]`` ``(T, 3)``: the end-effector position in ``F``, ``R_F^T (p - p_F)``; for a
  cylindrical frame, ``(r, theta, h)`` of that local point (theta unwrapped, radians);
- ``orientation[arm][F]`` ``(T, 4)``: the end-effector rotation relative to ``F``,
  ``q_F^-1 q`` (w, x, y, z), sign-continuous along the demo;
- ``wrench[arm][F]`` ``(T, 6)``: force and torque rotated into ``F`` (``R_F^T f``, ``R_F^T tau``);
  in a cylindrical frame the force is split into radial, tangential and axial parts;
- ``hand[arm]`` ``(T, 1)``: the gripper opening (the hand is its own space).

This is the input of every segmenter (Manschitz et al. 2020, Sec. 2.1; Niekum et al. 2013,
Sec. IV-A).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from lfdkit.data import transforms as tf
from lfdkit.data.demonstration import Demonstration
from lfdkit.data.frames import cartesian_to_cylindrical, vectors_to_cylindrical

__all__ = ["TaskSpaceData", "project"]


@dataclass
class TaskSpaceData:
    """One demo projected into every frame (see the module docstring for the arrays)."""

    t: np.ndarray
    frames: list[str]
    position: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    orientation: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    wrench: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    hand: dict[str, np.ndarray] = field(default_factory=dict)
    cylindrical: frozenset[str] = frozenset()
    demo_name: str | None = None

    @property
    def arms(self) -> list[str]:
        return sorted(self.position)

    def features(self, arm: str, frames: list[str] | None = None, *, wrench: bool = True,
                 hand: bool = True) -> np.ndarray:
        """Concatenated feature state ``(T, d)``: position and orientation in every frame,
        then the world wrench and the hand."""
        frames = self.frames if frames is None else frames
        parts = [self.position[arm][f] for f in frames]
        parts += [self.orientation[arm][f] for f in frames]
        if wrench and arm in self.wrench:
            parts.append(self.wrench[arm]["world"])
        if hand and arm in self.hand:
            parts.append(self.hand[arm])
        return np.concatenate(parts, axis=1)


def project(demo: Demonstration, frames: list[str] | None = None) -> TaskSpaceData:
    """Project ``demo`` into ``frames`` (default: every frame of the demo)."""
    frames = demo.frame_names() if frames is None else list(frames)
    out = TaskSpaceData(t=demo.t.copy(), frames=frames, demo_name=demo.name)
    frame_poses = {f: demo.frame(f).poses(demo) for f in frames}
    out.cylindrical = frozenset(f for f in frames if demo.frame(f).cylindrical)
    for arm in demo.arms:
        ee = tf.quat_continuity(demo.ee_pose(arm))
        wrench = demo.channels.get(f"wrench/{arm}")
        out.position[arm], out.orientation[arm] = {}, {}
        if wrench is not None:
            out.wrench[arm] = {}
        for f in frames:
            rel = tf.relative(frame_poses[f], ee)
            local = rel[:, :3]
            out.position[arm][f] = cartesian_to_cylindrical(local) if f in out.cylindrical \
                else local
            out.orientation[arm][f] = tf.quat_continuity(rel[:, 3:7])
            if wrench is not None:
                force = tf.rotate_vectors(frame_poses[f], wrench[:, :3], inverse=True)
                torque = tf.rotate_vectors(frame_poses[f], wrench[:, 3:6], inverse=True)
                if f in out.cylindrical:
                    force = vectors_to_cylindrical(local, force)
                out.wrench[arm][f] = np.concatenate([force, torque], axis=1)
        grip = demo.channels.get(f"gripper/{arm}")
        if grip is not None:
            out.hand[arm] = grip.copy()
    return out
