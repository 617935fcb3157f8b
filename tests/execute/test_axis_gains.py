"""Per-axis attractor gains learned from the demonstrations (lfdkit.structure.learn:
attractor_gains; lfdkit.primitives.attractor: per-axis alpha).

The task: lift a held object off the table and set it down 5 cm above a tower (object "t")
standing 18 cm away. The teacher lifts first and carries over (a quadratic Bezier path with
its control point straight above the start), as box_stack's does. An attractor with one gain
on all axes runs straight at the goal and sweeps through the tower; with the gains measured on
the demonstrations, the vertical axis converges faster and the hand clears the tower.
"""

import numpy as np
from _point_world import DOWN, PointWorld

from lfdkit.data import Demonstration, Segment
from lfdkit.data import transforms as tf
from lfdkit.execute import execute
from lfdkit.structure.learn import learn_sequence_graph

TOWER = np.array([0.06, 0.06, 0.17])
"""Half-widths (x, y) and height of the tower standing at object t."""
ABOVE = np.array([0.0, 0.0, 0.22])
"""The goal, in the tower's frame."""


class Tower(PointWorld):
    def reset(self, seed):
        rng = np.random.default_rng(seed)
        yaw = rng.uniform(-np.pi, np.pi)
        start = np.r_[rng.uniform(-0.1, 0.1, 2), 0.02]
        t = start + np.r_[0.18 * np.cos(yaw), 0.18 * np.sin(yaw), -0.02]
        self.objects = {"t": np.r_[t, 1.0, 0, 0, 0]}
        self.x, self.t, self.reached = start, 0.0, []
        self.entered = False
        return self.observe()

    def step(self, cmd):
        target = tf.compose(self.objects["t"], np.asarray(cmd.pose))[:3]
        self.x = self.x + (target - self.x) * min(1.0, 20 * self.dt)
        self.t += self.dt
        d = self.x - self.objects["t"][:3]
        if np.all(np.abs(d[:2]) < TOWER[:2]) and d[2] < TOWER[2]:
            self.entered = True
        return self.observe()

    def success(self):
        return not self.entered and np.linalg.norm(
            self.x - self.objects["t"][:3] - ABOVE) < 0.01


def teach(seed):
    w = Tower()
    w.reset(seed)
    rng = np.random.default_rng(seed + 100)
    start, goal = w.x.copy(), w.objects["t"][:3] + ABOVE
    via = np.r_[start[:2], goal[2] + 0.05]
    n = int(rng.uniform(1.6, 2.0) / w.dt)
    s = np.linspace(0.0, 1.0, n)
    s = (10 * s**3 - 15 * s**4 + 6 * s**5)[:, None]
    p = (1 - s) ** 2 * start + 2 * s * (1 - s) * via + s**2 * goal
    p = np.concatenate([p, np.tile(goal, (int(0.4 / w.dt), 1))])
    m = len(p)
    ch = {"ee_pose/right": np.c_[p, np.tile(DOWN, (m, 1))], "gripper/right": np.ones(m),
          "wrench/right": np.zeros((m, 6)), "objects/t": np.tile(w.objects["t"], (m, 1))}
    demo = Demonstration.from_arrays(np.arange(m) * w.dt, ch, seed=seed, task="tower",
                                     source="teacher", name=f"demo_{seed}")
    return demo, [Segment(0, m, "carry", "t", entity="position", arm="right")]


def _skill(axis_gains):
    taught = [teach(s) for s in range(3)]
    demos = [d for d, _ in taught]
    hand = [[Segment(0, len(d), "open", None, entity="hand", arm="right")] for d in demos]
    ori = [[Segment(0, len(d), "down", "world", entity="orientation", arm="right")]
           for d in demos]
    return learn_sequence_graph(demos, axis_gains=axis_gains,
                                segments={"position": [s for _, s in taught],
                                          "orientation": ori, "hand": hand})


def test_gains_learned_per_axis_lift_before_carrying_over_the_tower():
    skill = _skill(True)
    alpha = skill.primitives["position"]["carry"]["attractor"]["params"]["alpha"]
    # the slowest axis keeps the pace (alpha = 6); the vertical one is faster
    assert min(alpha) == 6.0 and alpha[2] > 1.5 * max(alpha[:2])
    plain = _skill(False)
    assert plain.primitives["position"]["carry"]["attractor"]["params"]["alpha"] == 6.0
    for seed in range(50, 53):
        runs = {}
        for name, sk in (("axes", skill), ("plain", plain)):
            w = Tower()
            w.reset(seed)
            runs[name] = (execute(sk, w), w.entered)
        r, entered = runs["axes"]
        assert r.success and not entered, (seed, r.reason)
        # one gain on every axis cuts the corner through the tower
        assert runs["plain"][1] and not runs["plain"][0].success
