"""A kinematic two-arm world and a scripted teacher for it (tests of the Niekum pipeline)."""

from __future__ import annotations

import numpy as np

from lfdkit.data import Demonstration
from lfdkit.data.segment import Event, Segment
from lfdkit.data.synthetic import minimum_jerk
from lfdkit.execute.executor import Command
from lfdkit.sim.types import Observation

DOWN = np.array([0.0, 1.0, 0.0, 0.0])


class TwoArmWorld:
    """Kinematic arms (they go where commanded); success = each gripper closed within 1.5 cm of
    its object (right: cube, left: cup)."""

    dt = 0.01

    def __init__(self, cube, cup):
        self.obj = {"cube": np.r_[cube, 1, 0, 0, 0], "cup": np.r_[cup, 1, 0, 0, 0]}
        self.ee = {"right": np.r_[0.3, -0.3, 0.4, DOWN], "left": np.r_[0.3, 0.3, 0.4, DOWN]}
        self.grip = {"right": 1.0, "left": 1.0}
        self.t = 0.0

    def observe(self):
        return Observation(self.t, {a: p.copy() for a, p in self.ee.items()}, dict(self.grip),
                           {a: np.zeros(6) for a in self.ee}, np.zeros(2),
                           {k: v.copy() for k, v in self.obj.items()})

    def step(self, cmd):
        self.ee[cmd.arm] = np.asarray(cmd.pose, float).copy()
        self.grip[cmd.arm] = float(cmd.gripper)
        self.t += self.dt
        return self.observe()

    def frame_pose(self, name):
        return self.obj[name].copy() if name in self.obj else np.r_[0, 0, 0, 1.0, 0, 0, 0]

    def held(self, arm, obj):
        return self.grip[arm] < 0.5 and np.linalg.norm(self.ee[arm][:3] - self.obj[obj][:3]) \
            < 0.015

    def success(self):
        return self.held("right", "cube") and self.held("left", "cup")


def teacher(world):
    """Takes over: moves the left arm to the cup and closes its gripper, recording."""

    def take_over():
        rows, t0 = [world.observe()], world.t
        start = world.ee["left"].copy()
        goal = world.obj["cup"][:3]
        for p in minimum_jerk(start[:3], goal, 90)[1:]:
            rows.append(world.step(Command(pose=np.r_[p, start[3:]], gripper=1.0, arm="left")))
        n_move = len(rows)
        for _ in range(30):
            rows.append(world.step(Command(pose=np.r_[goal, start[3:]], gripper=0.0,
                                           arm="left")))
        chans = [r.channels() for r in rows]
        t = np.array([r.t for r in rows]) - t0
        demo = Demonstration.from_arrays(
            t, {k: np.stack([c[k] for c in chans]) for k in chans[0]}, task="bimanual_reach",
            source="correction", events=[Event(0.0, "arm_switch", "left")],
            annotations=[Segment(0, n_move, "reach cup", "cup", arm="left"),
                         Segment(n_move, len(rows), "grasp cup", "cup", arm="left")])
        return demo, world.success()

    return take_over
