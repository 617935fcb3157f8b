"""``push`` (Shankar et al. 2020, A.2): push a block across the table to a goal.

Layout: a 5 cm block at a random position and yaw, a goal marker (no collision) 12 to 20 cm
away in a random direction. Sparse reward: 1 when the block's centre is within 5 cm of the goal.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import mujoco
import numpy as np

from lfdkit.sim.tasks.base import Task, add_box, yaw_down

if TYPE_CHECKING:
    from lfdkit.sim.teacher import Teacher

__all__ = ["Push"]

TOLERANCE = 0.05
HALF = 0.025


class Push(Task):
    name = "push"
    description = "push a block to a goal on the table (sparse reward within 5 cm)"
    objects = ("block", "goal")

    def build(self, spec: mujoco.MjSpec, rng: np.random.Generator) -> None:
        block = np.array([rng.uniform(0.4, 0.55), rng.uniform(-0.15, 0.15), HALF])
        ang = rng.uniform(-np.pi, np.pi)
        dist = rng.uniform(0.12, 0.2)
        goal = block + dist * np.array([np.cos(ang), np.sin(ang), 0.0])
        goal[0] = np.clip(goal[0], 0.32, 0.7)
        goal[2] = 0.001
        yaw = rng.uniform(-np.pi / 4, np.pi / 4)
        self.layout = {"block": block.tolist(), "block_yaw": float(yaw), "goal": goal.tolist()}
        add_box(spec, "block", (HALF, HALF, HALF), block, yaw, (0.85, 0.45, 0.1, 1), mass=0.2,
                friction=0.5)
        g = spec.worldbody.add_body(name="goal", pos=goal)
        g.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[TOLERANCE, 0.001, 0],
                   rgba=[0.1, 0.8, 0.1, 0.35], contype=0, conaffinity=0)

    def distance(self) -> float:
        obs = self.observe()
        return float(np.linalg.norm(obs.objects["block"][:2] - obs.objects["goal"][:2]))

    def success(self) -> bool:
        return self.distance() < TOLERANCE

    def demonstrate(self, teacher: Teacher) -> None:
        """Line up behind the block, push it with the two fingers spread, retreat; push again
        from where it ended when it is still more than 2.5 cm from the goal."""
        rng = teacher.rng
        teacher.grip("set fingers", 0.6, duration=0.4)
        for attempt in range(3):
            block = self.frame_pose("block")[:3]
            goal = self.frame_pose("goal")[:3]
            d = goal[:2] - block[:2]
            if attempt and np.linalg.norm(d) < 0.025:
                break
            d /= np.linalg.norm(d)
            d3 = np.array([d[0], d[1], 0.0])
            yaw = float(np.arctan2(d[1], d[0]))
            yaw = (yaw + np.pi / 2) % np.pi - np.pi / 2     # the gripper is symmetric
            q = yaw_down(yaw)
            behind = block - d3 * (HALF + 0.03)
            teacher.move("approach block", behind + [0, 0, 0.12 + rng.uniform(-0.02, 0.03)], q,
                         frame="block")
            teacher.move("approach block", np.r_[behind[:2], 0.0375], frame="block", speed=0.6)
            overshoot = rng.uniform(0.0, 0.01)
            end = goal - d3 * (HALF + 0.012 - overshoot)
            end[2] = 0.0375
            teacher.move("push block", end, frame="goal", speed=0.5, bend=False)
            teacher.move("retreat", end - d3 * 0.04 + [0, 0, 0.12], frame="goal")
