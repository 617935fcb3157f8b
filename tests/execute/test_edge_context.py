"""A node that means two places in a task: the graph goes on from it by where the visit came
from (lfdkit.structure.sequence_graph: edge goals and successors; lfdkit.execute.executor).

The task: reach a, then b, then a again (8 cm higher), then c. Node "a" is visited twice; its
own frame cannot tell the visits apart, so its successor (b the first time, c the second) and
its goal (the first height or the second; its primitive's goal is their mean) must come from
its predecessor.
"""

import numpy as np
from _point_world import DOWN, OFFSETS, PointWorld

from lfdkit.data import Demonstration, Segment
from lfdkit.data import transforms as tf
from lfdkit.data.synthetic import minimum_jerk
from lfdkit.execute import execute
from lfdkit.structure import SequenceGraph
from lfdkit.structure.learn import learn_sequence_graph
from lfdkit.structure.sequence_graph import START, reduce_history

PLAN = [("a", 0.0), ("b", 0.0), ("a", 0.08), ("c", 0.0)]
"""(object, extra height over its offset): the second visit of a ends 8 cm higher."""


class ThreeGoals(PointWorld):
    plan = PLAN
    task = "three_goals"

    def reset(self, seed):
        obs = super().reset(seed)
        rng = np.random.default_rng(seed + 7)
        self.objects["c"] = np.r_[rng.uniform(-0.4, 0.4, 2), 0.0, 1.0, 0, 0, 0]
        return self.observe() if obs is not None else None

    def goal(self, k, up=0.0):
        off = OFFSETS.get(k, np.array([0.0, 0.05, 0.03]))
        return self.objects[k][:3] + off + [0.0, 0.0, up]

    def step(self, cmd):
        frame = np.r_[0.0, 0, 0, 1, 0, 0, 0] if cmd.frame == "world" else self.objects[cmd.frame]
        target = tf.compose(frame, np.asarray(cmd.pose))[:3]
        self.x = self.x + (target - self.x) * min(1.0, 20 * self.dt)
        self.t += self.dt
        k = len(self.reached)
        if k < len(self.plan) and np.linalg.norm(self.x - self.goal(*self.plan[k])) < 0.015:
            self.reached.append(self.plan[k])
        return self.observe()

    def success(self):
        return self.reached == self.plan


def teach(seed, world=ThreeGoals):
    """A demonstration of ``world``'s plan, with its position segments."""
    w = world()
    w.reset(seed)
    w.reached = []
    rng = np.random.default_rng(seed + 100)
    pos, parts, segs, start = w.x.copy(), [], [], 0
    for k, up in w.plan:
        n = int(rng.uniform(0.8, 1.2) / w.dt)
        move = minimum_jerk(pos, w.goal(k, up), n)
        seg = np.concatenate([move, np.tile(move[-1], (int(0.4 / w.dt), 1))])
        segs.append(Segment(start, start + len(seg), f"reach {k}", k, entity="position",
                            arm="right"))
        parts.append(seg)
        start += len(seg)
        pos = move[-1]
    p = np.concatenate(parts) + rng.normal(0, 1e-4, (start, 3))
    ch = {"ee_pose/right": np.c_[p, np.tile(DOWN, (start, 1))],
          "gripper/right": np.ones(start), "wrench/right": np.zeros((start, 6))}
    for k, o in w.objects.items():
        ch[f"objects/{k}"] = np.tile(o, (start, 1))
    return Demonstration.from_arrays(np.arange(start) * w.dt, ch, seed=seed, task=w.task,
                                     source="teacher", name=f"demo_{seed}"), segs


def _skill(world=ThreeGoals, n=4):
    taught = [teach(s, world) for s in range(n)]
    demos = [d for d, _ in taught]
    hand = [[Segment(0, len(d), "open", None, entity="hand", arm="right")] for d in demos]
    ori = [[Segment(0, len(d), "down", "world", entity="orientation", arm="right")]
           for d in demos]
    return learn_sequence_graph(demos, segments={"position": [s for _, s in taught],
                                                 "orientation": ori, "hand": hand})


def test_a_node_visited_twice_goes_on_by_where_it_came_from():
    skill = _skill()
    g = SequenceGraph.from_dict(skill.structure)
    a, b, c = (next(i for i, n in enumerate(g.nodes_) if n["position"] == f"reach {k}")
               for k in "abc")
    assert g.successors(a) == sorted([b, c])
    assert g.edge_next_[(START, a)] == {b} and g.edge_next_[(b, a)] == {c}
    # a's goal by predecessor (in a's frame): 8 cm apart, the primitive's halfway
    low, high = g.edge_goals_[(START, a)], g.edge_goals_[(b, a)]
    assert abs(high[2] - low[2] - 0.08) < 0.005
    goal = skill.primitives["position"]["reach a"]["attractor"]["goal"]
    assert abs(float(np.asarray(goal)[2]) - (low[2] + high[2]) / 2) < 0.005
    for seed in range(200, 203):
        runs = {}
        for context in (True, False):
            w = ThreeGoals()
            w.reset(seed)
            w.reached = []
            runs[context] = (execute(skill, w, edge_goals=context), list(w.reached))
        r, reached = runs[True]
        assert r.success, (seed, r.reason, r.node_sequence(), reached)
        # without the context the graph cannot do the task: it reaches a's mean height
        assert not runs[False][0].success


REVISIT = [("x", 0.0), ("a", 0.0), ("b", 0.0), ("y", 0.0), ("a", 0.0), ("b", 0.08),
           ("z", 0.0)]
"""(object, extra height): b is entered from a twice; the first time it goes on to y, the
second time it ends 8 cm higher and goes on to z."""


class Revisits(ThreeGoals):
    plan = REVISIT
    task = "revisits"

    def reset(self, seed):
        rng = np.random.default_rng(seed)
        self.objects = {}
        while len(self.objects) < 5:   # goals at least 12 cm apart
            p = np.r_[rng.uniform(-0.4, 0.4, 2), 0.0]
            if all(np.linalg.norm(p - o[:3]) > 0.12 for o in self.objects.values()):
                self.objects["xabyz"[len(self.objects)]] = np.r_[p, 1.0, 0, 0, 0]
        self.x = np.r_[0.0, 0.0, 0.4] + rng.normal(0, 0.03, 3)
        self.t, self.reached = 0.0, []
        return self.observe()


def test_the_path_taken_tells_apart_visits_one_predecessor_cannot():
    """Successors and goals after the path taken: b means two things after a."""
    skill = _skill(Revisits, 3)
    g = SequenceGraph.from_dict(skill.structure)
    x, a, b, y, z = (next(i for i, n in enumerate(g.nodes_) if n["position"] == f"reach {k}")
                     for k in "xabyz")
    assert g.edge_next_[(a, b)] == {y, z}
    first, second = (START, x, a, b), (START, x, a, b, y, a, b)
    assert g.history_next_[first] == {y} and g.history_next_[second] == {z}
    # b's goal after each path; from a alone, their mean: 4 cm off either
    low, high = g.visit_goal(b, a, first), g.visit_goal(b, a, second)
    assert abs(high[2] - low[2] - 0.08) < 0.005
    assert abs(g.edge_goals_[(a, b)][2] - (low[2] + high[2]) / 2) < 0.005
    feat = np.zeros(len(g.mean_))
    assert g.choose(b, feat, a, first)[0] == y and g.choose(b, feat, a, second)[0] == z
    # a path the demonstrations never took backs off to the longest end of it they took
    assert g.choose(b, feat, a, (START, z, y, a, b))[0] == z
    assert g.choose(b, feat, a, (START, z, a, b))[0] in (y, z)
    for seed in range(300, 303):
        w = Revisits()
        w.reset(seed)
        r = execute(skill, w)
        assert r.success, (seed, r.reason, r.node_sequence(), w.reached)


def test_reduce_history_collapses_a_loop_run_again_and_nothing_else():
    # a loop (1 2 3) run once, twice, five times: the same path from the second run on
    once = reduce_history([START, 0, 1, 2, 3])
    runs = [reduce_history([START, 0, *[1, 2, 3] * n]) for n in (2, 3, 5)]
    assert once == (START, 0, 1, 2, 3) and all(r == (START, 0, 1, 2, 3) for r in runs)
    # node by node, as the executor builds it, gives the same
    p = (START,)
    for node in [0, *[1, 2, 3] * 4, 4]:
        p = reduce_history([*p, node])
    assert p == (START, 0, 1, 2, 3, 4)
    # stages that differ are kept: box stacking's hand over the green box three times
    stages = [START, 0, 1, 2, 0, 3, 4, 0, 5]
    assert reduce_history(stages) == tuple(stages)
