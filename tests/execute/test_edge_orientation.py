"""An edge's orientation goal in the frame its visits agree in (lfdkit.structure.sequence_graph:
edge_orientations_; lfdkit.execute.executor).

The task: turn the hand to the yaw of object p while moving over it. In two of three
demonstrations the orientation segment is labelled in the frame of object q (as the
orientation DND-HMM does where q happened to lie at about p's yaw), so the orientation
primitive is learned in q's frame, where the final rotations disagree by tens of degrees. In
p's frame they agree: the edge's goal goes there, and the hand meets p on new layouts.
"""

import numpy as np
from _point_world import Obs
from scipy.spatial.transform import Rotation

from lfdkit.data import Demonstration, Segment
from lfdkit.data import transforms as tf
from lfdkit.data.synthetic import minimum_jerk
from lfdkit.execute import execute
from lfdkit.structure import SequenceGraph
from lfdkit.structure.learn import learn_sequence_graph
from lfdkit.structure.sequence_graph import START

DT = 0.02
DOWN = Rotation.from_euler("x", np.pi)


def yaw_quat(yaw):
    return Rotation.from_euler("z", yaw).as_quat(scalar_first=True)


class Turn:
    """The hand follows the commanded pose with a first-order lag, orientation included."""

    dt = DT

    def reset(self, seed):
        rng = np.random.default_rng(seed)
        self.objects = {k: np.r_[rng.uniform(-0.3, 0.3, 2), 0.0, yaw_quat(rng.uniform(-1, 1))]
                        for k in "pq"}
        self.x = np.r_[0.0, 0.0, 0.4]
        self.q = DOWN.as_quat(scalar_first=True)
        self.t = 0.0
        return self.observe()

    def observe(self):
        return Obs(self.t, {"right": np.r_[self.x, self.q]}, {"right": 1.0},
                   {"right": np.zeros(6)}, {k: v.copy() for k, v in self.objects.items()})

    def step(self, cmd):
        frame = tf.IDENTITY if cmd.frame == "world" else self.objects[cmd.frame]
        target = tf.compose(frame, np.asarray(cmd.pose))
        k = min(1.0, 20 * self.dt)
        self.x = self.x + (target[:3] - self.x) * k
        a, b = Rotation.from_quat([self.q, target[3:]], scalar_first=True)
        self.q = (a * Rotation.from_rotvec(k * (a.inv() * b).as_rotvec())).as_quat(
            scalar_first=True)
        self.t += self.dt
        return self.observe()

    def error(self):
        """The hand's yaw off p's, rad, and its distance from 10 cm over p, m."""
        p = self.objects["p"]
        rel = Rotation.from_quat(p[3:], scalar_first=True).inv() * Rotation.from_quat(
            self.q, scalar_first=True) * DOWN.inv()
        return abs(rel.as_rotvec()[2]), float(np.linalg.norm(self.x - p[:3] - [0, 0, 0.1]))

    def success(self):
        yaw, dist = self.error()
        return yaw < 0.03 and dist < 0.01


def teach(seed, frame):
    w = Turn()
    w.reset(seed)
    p = w.objects["p"]
    n = int(1.2 / DT)
    pos = minimum_jerk(w.x, p[:3] + [0, 0, 0.1], n)
    s = np.linspace(0, 1, n)[:, None]
    start, goal = DOWN, Rotation.from_quat(p[3:], scalar_first=True) * DOWN
    rot = start * Rotation.from_rotvec((10 * s**3 - 15 * s**4 + 6 * s**5)
                                       * (start.inv() * goal).as_rotvec())
    rest = int(0.4 / DT)
    pos = np.concatenate([pos, np.tile(pos[-1], (rest, 1))])
    q = rot.as_quat(scalar_first=True)
    q = np.concatenate([q, np.tile(q[-1], (rest, 1))])
    m = len(pos)
    ch = {"ee_pose/right": np.c_[pos, q], "gripper/right": np.ones(m),
          "wrench/right": np.zeros((m, 6))}
    for k, o in w.objects.items():
        ch[f"objects/{k}"] = np.tile(o, (m, 1))
    demo = Demonstration.from_arrays(np.arange(m) * DT, ch, seed=seed, task="turn",
                                     source="teacher", name=f"demo_{seed}")
    return demo, {"position": [Segment(0, m, "over p", "p", entity="position", arm="right")],
                  "orientation": [Segment(0, m, "align", frame, entity="orientation",
                                          arm="right")],
                  "hand": [Segment(0, m, "open", None, entity="hand", arm="right")]}


def test_the_edge_turns_in_the_frame_its_visits_agree_in():
    taught = [teach(s, f) for s, f in zip(range(3), "qqp", strict=True)]
    demos = [d for d, _ in taught]
    segs = {e: [t[e] for _, t in taught] for e in ("position", "orientation", "hand")}
    skill = learn_sequence_graph(demos, segments=segs, axis_gains=False)
    assert skill.primitives["orientation"]["align"]["frame"] == "q"   # by majority: wrong
    g = SequenceGraph.from_dict(skill.structure)
    frame, goal = g.edge_orientations_[(START, 0)]
    assert frame == "p"
    # hand down, turned with p: identity yaw in p's frame
    assert tf.quat_angle(goal, DOWN.as_quat(scalar_first=True)) < 1e-3
    for seed in range(100, 103):
        runs = {}
        for context in (True, False):
            w = Turn()
            w.reset(seed)
            runs[context] = (execute(skill, w, edge_goals=context, max_seconds=6.0), w.error())
        r, (yaw, _) = runs[True]
        assert r.success and yaw < 0.03, (seed, r.reason, yaw)
        # the primitive in q's frame turns the hand elsewhere
        assert runs[False][1][0] > 0.1
