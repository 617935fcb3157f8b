"""``box_flip`` (Manschitz et al. 2020, Sec. 5.1): push a box against an obstacle, then flip it
about the obstacle's edge.

Layout: a low, thin obstacle (2 cm high) fixed on the table and a flat box (12 x 6 x 5 cm) lying
some centimetres in front of it, position and yaw drawn per seed. The teacher grasps the box's
back end (friction only), pushes it against the obstacle (force control along the push: the
wrist feels the obstacle), then turns it about the obstacle's top edge along a minimum-jerk arc
(100 degrees) while pressing it towards the obstacle (force control along the edge frame's x),
and releases it. The obstacle is too thin to stand on, so the box comes to rest on its front
face behind the obstacle or, past its balance point, falls over it onto its top face. Success:
the box rests, released, on another face (its up axis more than 60 degrees from the world's
up). Frames: the world, ``box``, ``obstacle`` and ``edge``, a cylindrical frame
on the obstacle's top edge (its axis along the edge).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import mujoco
import numpy as np

from lfdkit.data.frames import Frame
from lfdkit.sim import _pose
from lfdkit.sim.tasks.base import Task, add_box, yaw_down

if TYPE_CHECKING:
    from lfdkit.sim.teacher import Teacher

__all__ = ["BoxFlip"]

BOX = (0.06, 0.03, 0.025)
"""Half-sizes of the box (along the push, across, up), m."""
OBSTACLE = (0.01, 0.1, 0.01)
"""Half-sizes of the obstacle, m."""
FLIP_TO = np.deg2rad(100.0)
"""Planned rotation of the box about the edge, rad (past its balance point)."""
EDGE_Q = (np.sqrt(0.5), -np.sqrt(0.5), 0.0, 0.0)
"""Rotation of the edge frame in the obstacle frame: local z along the obstacle's y axis."""


class BoxFlip(Task):
    name = "box_flip"
    description = "push a box against an obstacle, then flip it over the obstacle's edge"
    objects = ("box", "obstacle")

    def build(self, spec: mujoco.MjSpec, rng: np.random.Generator) -> None:
        obst = np.array([rng.uniform(0.6, 0.66), rng.uniform(-0.12, 0.12), OBSTACLE[2]])
        gap = rng.uniform(0.04, 0.09)
        box = np.array([obst[0] - OBSTACLE[0] - gap - BOX[0],
                        obst[1] + rng.uniform(-0.02, 0.02), BOX[2]])
        yaw = float(rng.uniform(-0.12, 0.12))
        self.layout = {"obstacle": obst.tolist(), "box": box.tolist(), "box_yaw": yaw,
                       "gap": float(gap)}
        add_box(spec, "obstacle", OBSTACLE, obst, 0.0, (0.3, 0.3, 0.35, 1), mass=None,
                friction=0.8, free=False)
        add_box(spec, "box", BOX, box, yaw, (0.2, 0.5, 0.85, 1), mass=0.05, friction=0.6)

    def extra_frames(self) -> dict[str, Frame]:
        return {"edge": Frame("edge", "cylindrical", "obstacle",
                              (-OBSTACLE[0], 0.0, OBSTACLE[2], *EDGE_Q))}

    def flip_angle(self) -> float:
        """Angle (rad) between the box's up axis and the world's up axis."""
        R = _pose.quat_to_mat(self.frame_pose("box")[3:])
        return float(np.arccos(np.clip(R[2, 2], -1.0, 1.0)))

    def success(self) -> bool:
        box = self.frame_pose("box")
        b = self.model.body("box").id
        at_rest = np.linalg.norm(self._d.cvel[b]) < 0.05
        return bool(self.flip_angle() > np.deg2rad(60) and box[2] < BOX[0] + 0.015
                    and at_rest and not self.grasping("box"))

    def demonstrate(self, teacher: Teacher) -> None:
        """Grasp the box's back end, push it against the obstacle (force along the push), then
        turn it about the obstacle's edge while pressing it against the edge, release it past
        its balance point so that it falls onto its other face, retreat."""
        from lfdkit.sim.teacher import min_jerk

        rng = teacher.rng
        push = ("force", "position", "position")
        box = self.frame_pose("box")
        R = _pose.quat_to_mat(box[3:])
        yaw = float(np.arctan2(R[1, 0], R[0, 0]))
        q = yaw_down(yaw + np.pi)          # fingers across the box, wrist turned half a turn
        grip_local = np.array([-BOX[0] + 0.03, 0.0, 0.008])
        grip = _pose.compose(box, np.r_[grip_local, 1.0, 0.0, 0.0, 0.0])[:3]
        high = 0.13 + rng.uniform(0, 0.04)
        # Turn the wrist the way its joint allows (positive yaw), through a quarter turn.
        teacher.move("approach box", np.r_[(teacher.pose[:2] + grip[:2]) / 2, high + 0.05],
                     yaw_down(yaw + np.pi / 2), frame="box", pause=False, stop=False)
        teacher.move("approach box", np.r_[grip[:2], high], q, frame="box")
        teacher.move("approach box", grip, frame="box", speed=0.6)
        teacher.grip("grasp box", 0.0, frame="box", force=20.0, duration=0.45)
        f_push = np.array([3.5 + rng.uniform(0.0, 1.0), 0.0, 0.0])
        front = self.frame_pose("obstacle")[0] - OBSTACLE[0]
        for _ in range(60):
            teacher.wait(0.1, "push box against obstacle", frame="obstacle", control=push,
                         force=f_push)
            if self.frame_pose("box")[0] + BOX[0] > front - 0.004:
                break
        teacher.wait(0.3 + rng.uniform(0.0, 0.3), "push box against obstacle",
                     frame="obstacle", control=push, force=f_push)
        # Turn the box about the edge (minimum jerk): height and orientation follow the arc,
        # the edge frame's x (towards the obstacle) is force-controlled, pressing into the edge.
        teacher.segment("flip box", "edge", push)
        ee0 = teacher.task.observe().ee_pose[teacher.arm].copy()
        edge = self.frame_pose("edge")
        hand_in_edge = _pose.relative(edge, ee0)
        T = 2.0 / teacher.style.speed * rng.uniform(0.9, 1.1)
        n = round(T / self.dt)
        f_flip = np.array([2.0 + rng.uniform(0.0, 1.0), 0.0, 0.0])
        for k in range(1, n + 1):
            phi = FLIP_TO * float(min_jerk(np.array([k / n]))[0][0])
            turn = np.r_[0.0, 0.0, 0.0, np.cos(phi / 2), 0.0, 0.0, np.sin(phi / 2)]
            world = _pose.compose(_pose.compose(edge, turn), hand_in_edge)
            # pressed along the obstacle's x, which is the edge frame's local x: a command in
            # the (cylindrical) edge frame would press along its radius instead
            teacher.step_command(world, frame="obstacle", control=push, force=f_flip)
        teacher.pose = teacher.task.observe().ee_pose[teacher.arm].copy()
        teacher.grip("release box", 1.0, frame="edge", duration=0.4)
        R = _pose.quat_to_mat(teacher.pose[3:])
        back = teacher.pose[:3] - 0.06 * R[:, 2] + [0, 0, 0.06]
        teacher.move("retreat", back, frame="obstacle", speed=0.6)
        teacher.wait(0.5)
