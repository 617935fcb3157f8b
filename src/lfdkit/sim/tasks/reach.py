"""``reach`` (Shankar et al. 2020, A.2): bring the end effector to a goal in the workspace.

Layout: a goal point drawn in a box in front of the robot, shown as a translucent sphere (no
collision). Sparse reward: 1 when the end effector is within 5 cm of the goal, else 0.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import mujoco
import numpy as np

from lfdkit.sim.tasks.base import Task, yaw_down

if TYPE_CHECKING:
    from lfdkit.sim.teacher import Teacher

__all__ = ["Reach"]

TOLERANCE = 0.05


class Reach(Task):
    name = "reach"
    description = "reach a goal point with the end effector (sparse reward within 5 cm)"
    objects = ("goal",)

    def build(self, spec: mujoco.MjSpec, rng: np.random.Generator) -> None:
        goal = np.array([rng.uniform(0.35, 0.65), rng.uniform(-0.3, 0.3),
                         rng.uniform(0.08, 0.4)])
        self.layout = {"goal": goal.tolist()}
        body = spec.worldbody.add_body(name="goal", pos=goal)
        body.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.02, 0, 0],
                      rgba=[0.1, 0.8, 0.1, 0.4], contype=0, conaffinity=0)

    def distance(self) -> float:
        obs = self.observe()
        return float(np.linalg.norm(obs.ee_pose["right"][:3] - obs.objects["goal"][:3]))

    def success(self) -> bool:
        return self.distance() < TOLERANCE

    def demonstrate(self, teacher: Teacher) -> None:
        goal = self.frame_pose("goal")[:3]
        yaw = teacher.rng.uniform(-0.3, 0.3)
        teacher.move("reach goal", goal, yaw_down(yaw), frame="goal")
