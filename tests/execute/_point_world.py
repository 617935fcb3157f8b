"""A kinematic two-goal world for executor tests (no physics): the hand tracks the commanded
pose with a first-order lag; success = reached a's goal, then b's."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from lfdkit.data import Demonstration, Segment
from lfdkit.data import transforms as tf
from lfdkit.data.synthetic import minimum_jerk

OFFSETS = {"a": np.array([0.0, 0.0, 0.05]), "b": np.array([0.05, 0.0, 0.02])}
DOWN = np.array([1.0, 0.0, 0.0, 0.0])


@dataclass
class Obs:
    t: float
    ee_pose: dict
    gripper: dict
    wrench: dict
    objects: dict
    joints: np.ndarray = field(default_factory=lambda: np.zeros(1))

    def channels(self):
        out = {"ee_pose/right": self.ee_pose["right"],
               "gripper/right": np.array([self.gripper["right"]]),
               "wrench/right": self.wrench["right"]}
        out.update({f"objects/{k}": v for k, v in self.objects.items()})
        return out


class PointWorld:
    dt = 0.02

    def reset(self, seed):
        rng = np.random.default_rng(seed)
        self.objects = {k: np.r_[rng.uniform(-0.4, 0.4, 2), 0.0, 1.0, 0, 0, 0] for k in "ab"}
        self.x = np.r_[0.0, 0.0, 0.4] + rng.normal(0, 0.03, 3)
        self.t = 0.0
        self.reached = []
        return self.observe()

    def goal(self, k):
        return self.objects[k][:3] + OFFSETS[k]

    def observe(self):
        return Obs(self.t, {"right": np.r_[self.x, DOWN]}, {"right": 1.0},
                   {"right": np.zeros(6)}, {k: v.copy() for k, v in self.objects.items()})

    def step(self, cmd):
        frame = np.r_[0.0, 0, 0, 1, 0, 0, 0] if cmd.frame == "world" else self.objects[cmd.frame]
        target = tf.compose(frame, np.asarray(cmd.pose))[:3]
        self.x = self.x + (target - self.x) * min(1.0, 20 * self.dt)
        self.t += self.dt
        for k in "ab":
            if np.linalg.norm(self.x - self.goal(k)) < 0.015 and (not self.reached or
                                                                    self.reached[-1] != k):
                self.reached.append(k)
        return self.observe()

    def success(self):
        return self.reached[-2:] == ["a", "b"]


def teach(seed):
    w = PointWorld()
    w.reset(seed)
    rng = np.random.default_rng(seed + 100)
    pos, truth, start = [w.x.copy()], [], 0
    for k in "ab":
        n = int(rng.uniform(0.8, 1.2) / w.dt)
        move = minimum_jerk(pos[-1], w.goal(k), n)
        rest = np.tile(move[-1], (int(0.4 / w.dt), 1))
        seg = np.concatenate([move, rest])
        truth.append(Segment(start, start + len(seg), f"reach {k}", k))
        start += len(seg)
        pos.append(move[-1])
        if k == "a":
            a_part = seg
        else:
            b_part = seg
    p = np.concatenate([a_part, b_part]) + rng.normal(0, 1e-4, (start, 3))
    n = len(p)
    ch = {"ee_pose/right": np.c_[p, np.tile(DOWN, (n, 1))], "gripper/right": np.ones(n),
          "wrench/right": np.zeros((n, 6))}
    for k, o in w.objects.items():
        ch[f"objects/{k}"] = np.tile(o, (n, 1))
    return Demonstration.from_arrays(np.arange(n) * w.dt, ch, annotations=truth, seed=seed,
                                     task="two_goals", source="teacher", name=f"demo_{seed}")
