"""The sequence graph of Manschitz et al. 2020 (Sec. 4): nodes that each activate one
position/force, one orientation/torque and one hand primitive, and per node a classifier that
decides at every control step whether to stay or which successor to move to.

Building it. Each entity's segmentation labels every sample of a demo with a primitive; the
triple ``(position MP, orientation MP, hand MP)`` over time, with runs shorter than
``min_node_seconds`` absorbed into the run before them (the entities' boundaries never fall on
exactly the same sample), is the demo's node sequence. Distinct triples are nodes; consecutive
nodes are edges, so a repeated sub-task becomes a loop rather than a fixed sequence.

Transition classifiers. For node ``n`` the samples of each visit are labelled ``n`` (stay),
except its end, labelled with the node that followed (or :data:`END` when the demo ended there):
the rest after the visit's last motion, and at least its last ``switch_seconds`` -- the states
in which the teacher moved on. (Labelling only the last instants would give the same resting
state both labels: a person pauses before moving on.) A visit of a node whose position
primitive presses (has a force axis) that ends while the arm still moves ended at an event,
not at a rest: the light bulb's turn stops the moment the bulb gives. Its own samples then all
say "stay" and the evidence for its successor is the ``switch_seconds`` after the event, from
where the press's force has halved (:func:`_after_event`); the last instants before the give
look like those of a turn that did not free the bulb, and labelled "hold it, then pull it
out" they made the replay pull out bulbs that still held. The feature state (:func:`state_features`)
is the end effector's position in every frame, the tared wrist force and the hand. Each node's
classifier sees the offset from its own position primitive's goal, in that primitive's frame,
and the log of its length (so that "at the goal", a ball, is a single threshold), the wrench and
the hand, standardised. With few demonstrations, positions in unrelated frames correlate with
the labels by chance and the classifier then fires in the wrong place; and a linear classifier
on raw positions cannot say "near the goal" when demonstrations approach it from different
sides. A k-nearest-neighbour classifier is the default and a logistic regression (scikit-learn;
the paper's) the alternative; both are saved as arrays, no pickle. The paper's linear boundary
cannot draw the light bulb's loop decision: after a turn, the bulb is free when the wrist feels
almost no sideways force, a band around zero that a single hyperplane cannot cut out; with
nine demonstrations the logistic skill pulled at bulbs that still held (5 of 10 new layouts
against 10 of 10 with 5 nearest neighbours, same segmentation). The start node is chosen the
same way from the demos' first samples when they start differently (among the start nodes
that began at least two demos, when some did).

Context (beyond the paper). A node can mean two places in one task: box stacking's hand over
the green box before it picks the box up, and again after it has stacked the box on the
yellow one, where the next box is picked; or one primitive holds the places of a tower, one
above the other (the DND, which lets a segment stop short of its attractor, cannot tell apart
attractors reached along one line). Its own frame cannot tell the visits apart, so the graph
also keeps, per edge ``(predecessor, node)``: where the demonstrations' visits of the node
from that predecessor ended (``edge_goals_``, in its position primitive's frame), the
orientation primitive active longest in them (``edge_primitives_``) and the nodes they went on
to (``edge_next_``). One predecessor is not always enough to tell where to go on: in box
stacking (demo seed 2) the hand comes over the red box from over the green one both to pick
the red box up and, once the blue box is stacked on it, to end; with demo seed 3 the stages
differ only three nodes back. So the graph also keeps the successors after each *path* the
demonstrations took to a node (``history_next_``), with every loop run again collapsed to one
run (:func:`reduce_history`: a path ``... X X`` becomes ``... X``). The paths of a task's
stages differ; the paths of a loop's runs, after the first, are the same, so a light bulb
that needs more unscrew cycles than any demonstration showed still finds both of the turn's
successors (release, to turn again, or pull out), and its classifier chooses. The executor
asks with the path its run took, backing off to the longest end of it the demonstrations
took, then to one predecessor, then to none; a visit's goal likewise is where the
demonstrations' visits after the same path ended (``path_goals_``, :meth:`visit_goal`). And an
edge's orientation goal is the mean
of its visits' final hand rotations in the frame where they agree best
(``edge_orientations_``), where that is clearly better than in its orientation primitive's
frame: the orientation HMM takes one box's frame for another's where the two lay at about one
yaw in a demonstration (box stacking, demo seed 3: the green box carried onto the yellow one
labelled in the red box's frame, 50 degrees off, in two demonstrations), and the frames that
moved with the hand in a visit (the box carried) do not count for it. The executor runs a
visit with them (``execute(edge_goals=False)``: the plain graph).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation
from sklearn.linear_model import LogisticRegression
from sklearn.neighbors import KNeighborsClassifier

from lfdkit.data import transforms as tf
from lfdkit.data.demonstration import Demonstration
from lfdkit.data.taskspace import project
from lfdkit.errors import LfdkitError
from lfdkit.segment.zvc import entity_signals, tare_wrench

__all__ = ["CLASSIFIERS", "END", "START", "SequenceGraph", "reduce_history", "state_features"]

END = -1
"""The pseudo-node a transition classifier predicts when the task is done."""
START = -2
"""The pseudo-node before a demonstration's first node (as the predecessor of an edge goal)."""

CLASSIFIERS = ("logistic", "knn")


def state_features(demo: Demonstration, frames: Sequence[str], arm: str, *,
                   tare: np.ndarray | None = None, torque: bool = False) -> np.ndarray:
    """The feature state ``(T, 3 * len(frames) + 4)``: position in every frame (m; cylindrical
    frames as r, theta, h), the wrist force in the world (N) relative to ``tare`` (default: the
    demo's first 0.2 s), with ``torque`` also the wrist torque (N m; then ``+ 7`` columns),
    and the gripper opening."""
    if tare is None:
        demo = tare_wrench(demo)
    else:
        demo = demo.copy()
        key = f"wrench/{arm}"
        if key in demo.channels:
            demo.channels[key] = demo.channels[key] - tare
    ts = project(demo, list(frames))
    parts = [ts.position[arm][f] for f in frames]
    w = ts.wrench.get(arm, {}).get("world")
    parts.append(np.zeros((len(demo), 3)) if w is None else w[:, :3])
    if torque:
        parts.append(np.zeros((len(demo), 3)) if w is None else w[:, 3:6])
    parts.append(ts.hand.get(arm, np.ones((len(demo), 1))))
    return np.concatenate(parts, axis=1)


def _moving(demo: Demonstration, arm: str) -> dict[str, np.ndarray]:
    """Per entity, per sample, whether it moves (the ZVC's rest thresholds)."""
    sig, _ = entity_signals(demo, arm)
    thresholds = {"position": 0.02, "orientation": 0.1, "hand": 0.2}
    return {entity: np.linalg.norm(vel[:, :3], axis=1) > thresholds[entity]
            for entity, (_, vel) in sig.items()}


def _after_event(force: np.ndarray, t: np.ndarray, b: int, end: int, seconds: float
                 ) -> tuple[int, int]:
    """The samples ``[s0, c)`` of a successor's visit ``[b, end)`` that show the event a press
    ended at: from where the force magnitude ``force (T,)`` first falls below half its value
    at the press's last sample ``b - 1`` (the segmentation's boundary comes a few samples
    before the force lets go; ``b`` where it never does), for ``seconds`` (at least one
    sample, at most to ``end``)."""
    low = np.flatnonzero(force[b:end] < 0.5 * force[b - 1])
    s0 = b + int(low[0]) if low.size else b
    until = int(np.searchsorted(t, t[s0] + seconds))
    return s0, max(min(until, end), s0 + 1)


class _Fitted:
    """A transition classifier as plain arrays (logistic regression or k-NN)."""

    def __init__(self, kind: str, classes: np.ndarray, arrays: dict[str, np.ndarray]):
        self.kind = kind
        self.classes = np.asarray(classes, dtype=int)
        self.arrays = {k: np.asarray(v, dtype=float) for k, v in arrays.items()}

    def proba(self, x: np.ndarray, among: np.ndarray | None = None) -> np.ndarray:
        """Class probabilities ``(n, n_classes)`` of standardised features ``x (n, d)``; for
        k-NN with ``among``, only training samples of those classes are neighbours."""
        x = np.atleast_2d(x)
        if len(self.classes) == 1:
            return np.ones((len(x), 1))
        if self.kind == "logistic":
            z = x @ self.arrays["coef"].T + self.arrays["intercept"]
            if z.shape[1] == 1:  # binary: sklearn keeps one row, for classes[1]
                p1 = 1.0 / (1.0 + np.exp(-z[:, 0]))
                return np.stack([1.0 - p1, p1], axis=1)
            z = z - z.max(axis=1, keepdims=True)
            e = np.exp(z)
            return e / e.sum(axis=1, keepdims=True)
        # k-NN: the share of each class among the k nearest training samples
        train, labels = self.arrays["x"], self.arrays["y"].astype(int)
        if among is not None:
            rows = np.isin(labels, np.asarray(among, dtype=int))
            train, labels = train[rows], labels[rows]
        k = min(int(self.arrays["k"][0]), len(labels))
        d2 = ((x[:, None, :] - train[None]) ** 2).sum(-1)
        nearest = np.argsort(d2, axis=1)[:, :k]
        votes = labels[nearest]
        return np.stack([(votes == c).mean(axis=1) for c in self.classes], axis=1)

    def to_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "classes": self.classes.copy(), **{
            f"array_{k}": v.copy() for k, v in self.arrays.items()}}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> _Fitted:
        arrays = {k[len("array_"):]: v for k, v in d.items() if k.startswith("array_")}
        if d["kind"] not in CLASSIFIERS:
            raise ValueError(f"unknown classifier kind {d['kind']!r}")
        return cls(d["kind"], d["classes"], arrays)


def _cartesian(rth: np.ndarray) -> np.ndarray:
    """Cylindrical ``(r, theta, h)`` rows ``(n, 3)`` as Cartesian ``(x, y, h)``."""
    r, th, h = rth[:, 0], rth[:, 1], rth[:, 2]
    return np.stack([r * np.cos(th), r * np.sin(th), h], axis=1)


def reduce_history(path: Sequence[int]) -> tuple[int, ...]:
    """``path`` with its end's repeats collapsed: while the path ends with a run of nodes
    ``X`` repeated (``... X X``), the second ``X`` goes. Applied after each node added, the
    path never holds a repeat: a loop run ``n`` times reads as if it had run once (module
    docstring).

    >>> reduce_history([0, 1, 2, 3, 1, 2, 3])
    (0, 1, 2, 3)
    """
    p = list(path)
    changed = True
    while changed:
        changed = False
        for n in range(1, len(p) // 2 + 1):
            if p[-2 * n:-n] == p[-n:]:
                del p[-n:]
                changed = True
                break
    return tuple(p)


def _contexts(runs: Sequence[tuple[int, int, int]]) -> list[tuple[tuple[int, int],
                                                                tuple[int, ...]]]:
    """Per visit ``(node, start, end)`` of a demonstration, its edge ``(predecessor, node)``
    and the path that led to it (:func:`reduce_history`, from ``START``)."""
    out, path = [], (START,)
    for k, (node, _, _) in enumerate(runs):
        path = reduce_history([*path, node])
        out.append(((runs[k - 1][0] if k else START, node), path))
    return out


class SequenceGraph:
    """Nodes of primitive triples with per-node transition classifiers (module docstring).

    Parameters
    ----------
    entities : the entities whose primitives a node activates, in order.
    node_entities : those whose primitive changes make a new node (default: all); each of the
        others takes, per node, the primitive active longest during its visits.
    classifier : "knn" (default, ``n_neighbors``) or "logistic" (the paper's, C = ``C``).
    min_node_seconds : runs of a triple shorter than this are absorbed.
    switch_seconds : the end of each visit labelled with its successor.
    torque : the wrist torque among the features (the paper's feature state has the whole
        wrench): a bulb's thread still holds the wrist at the end of a turn that did not free
        it, and lets go of it after one that did.
    orientation_margin, orientation_gain : an edge's orientation goal moves to another frame
        where its visits' final rotations spread ``orientation_margin`` times less, and by
        ``orientation_gain`` rad less, than in its primitive's frame (``edge_orientations_``).
    random_state : seed of the classifiers' solvers.

    Attributes
    ----------
    nodes_ : list of dicts entity -> primitive label.  edges_ : {(i, j): count}.
    start_nodes_ : the demos' first nodes.  visits_ : per demo, ``(node, start, end)`` runs.
    classifiers_ : node -> transition classifier.  mean_, scale_ : feature standardisation.
    max_visit_ : node -> longest visit in the demos, s.
    """

    def __init__(self, *, entities: Sequence[str] = ("position", "orientation", "hand"),
                 node_entities: Sequence[str] | None = None, classifier: str = "knn",
                 C: float = 1.0, n_neighbors: int = 5,
                 min_node_seconds: float = 0.15, switch_seconds: float = 0.2,
                 torque: bool = True, orientation_margin: float = 2.0,
                 orientation_gain: float = 0.035, random_state: int | None = 0) -> None:
        self.entities = entities
        self.node_entities = node_entities
        self.classifier = classifier
        self.C = C
        self.n_neighbors = n_neighbors
        self.min_node_seconds = min_node_seconds
        self.switch_seconds = switch_seconds
        self.torque = torque
        self.orientation_margin = orientation_margin
        self.orientation_gain = orientation_gain
        self.random_state = random_state

    # ----------------------------------------------------------------- build
    def _runs(self, labels: dict[str, np.ndarray], t: np.ndarray) -> list[tuple[tuple, int, int]]:
        n = len(t)
        keys = [e for e in self.entities if e in self.node_entities_]
        triples = list(zip(*(labels[e] for e in keys), strict=True))
        runs: list[list] = []
        for i, tr in enumerate(triples):
            if runs and runs[-1][0] == tr:
                runs[-1][2] = i + 1
            else:
                runs.append([tr, i, i + 1])
        merged: list[list] = []
        for r in runs:
            short = t[r[2] - 1] - t[r[1]] < self.min_node_seconds
            if merged and short:
                merged[-1][2] = r[2]
            elif merged and merged[-1][0] == r[0]:
                merged[-1][2] = r[2]
            else:
                merged.append(r)
        if len(merged) > 1 and t[merged[0][2] - 1] - t[0] < self.min_node_seconds:
            merged[1][1] = 0
            merged.pop(0)
        assert merged[-1][2] == n
        return [(tuple(r[0]), r[1], r[2]) for r in merged]

    def fit(self, demos: Sequence[Demonstration], labels: Sequence[dict[str, np.ndarray]],
            frames: Sequence[str], arm: str,
            mp_frames: dict[str, dict[str, str]] | None = None,
            mp_goals: dict[str, dict[str, np.ndarray]] | None = None,
            force_primitives: Sequence[str] = ()) -> SequenceGraph:
        """Build from demos and, per demo, each entity's per-sample primitive labels ``(T,)``.

        ``mp_frames`` (entity -> label -> frame) restricts each node's classifier to the
        position in its own position primitive's frame (plus wrench and hand; default: every
        frame), and ``mp_goals`` (entity -> label -> goal in that frame's coordinates) centres
        it on the primitive's goal (default: the origin). ``force_primitives``: the position
        primitives with a force axis; a visit of their nodes that ends in mid-motion is
        labelled from its successor's first instants (module docstring).
        """
        if self.classifier not in CLASSIFIERS:
            raise LfdkitError(f"unknown classifier {self.classifier!r}; use one of "
                              f"{CLASSIFIERS}")
        if len(demos) != len(labels) or not demos:
            raise LfdkitError(f"{len(demos)} demos but {len(labels)} label sets")
        self.frames_ = list(frames)
        self.arm_ = arm
        index: dict[tuple, int] = {}
        self.nodes_: list[dict[str, str]] = []
        self.node_entities_ = tuple(self.node_entities or self.entities)
        votes: list[dict[str, Counter]] = []
        self.visits_ = []
        feats = []
        for demo, lab in zip(demos, labels, strict=True):
            for e in self.entities:
                if len(lab[e]) != len(demo):
                    raise LfdkitError(f"demo {demo.name}: {len(lab[e])} {e} labels for "
                                      f"{len(demo)} samples")
            runs = []
            keys = [e for e in self.entities if e in self.node_entities_]
            for triple, a, b in self._runs(lab, demo.t):
                if triple not in index:
                    index[triple] = len(self.nodes_)
                    self.nodes_.append(dict(zip(keys, map(str, triple), strict=True)))
                    votes.append({e: Counter() for e in self.entities if e not in keys})
                for e, c in votes[index[triple]].items():
                    c.update(lab[e][a:b].tolist())
                runs.append((index[triple], a, b))
            self.visits_.append(runs)
            feats.append(state_features(demo, self.frames_, arm, torque=self.torque))
        # entities that do not define nodes take the primitive active longest in each node
        for node, v in zip(self.nodes_, votes, strict=True):
            for e, c in v.items():
                node[e] = str(c.most_common(1)[0][0])
        allx = np.concatenate(feats)
        self.mean_ = allx.mean(axis=0)
        self.scale_ = np.where(allx.std(axis=0) > 1e-9, allx.std(axis=0), 1.0)
        self.edges_: dict[tuple[int, int], int] = {}
        self.edge_next_: dict[tuple[int, int], set[int]] = {}
        self.history_next_: dict[tuple[int, ...], set[int]] = {}
        self.start_nodes_ = [runs[0][0] for runs in self.visits_]
        self.max_visit_: dict[int, float] = {}
        samples: dict[int, tuple[list, list]] = {i: ([], []) for i in range(len(self.nodes_))}
        nf = len(self.frames_)
        for demo, runs, x in zip(demos, self.visits_, feats, strict=True):
            xs = x
            per_entity = _moving(demo, arm)
            none = np.zeros(len(demo), dtype=bool)
            arm_moving = per_entity.get("position", none) | per_entity.get("orientation", none)
            moving = arm_moving | per_entity.get("hand", none)
            force = np.linalg.norm(xs[:, 3 * nf:3 * nf + 3], axis=1)
            for k, ((node, a, b), (edge, path)) in enumerate(zip(runs, _contexts(runs),
                                                                  strict=True)):
                nxt = runs[k + 1][0] if k + 1 < len(runs) else END
                self.edges_[(node, nxt)] = self.edges_.get((node, nxt), 0) + 1
                self.edge_next_.setdefault(edge, set()).add(nxt)
                self.history_next_.setdefault(path, set()).add(nxt)
                dur = float(demo.t[b - 1] - demo.t[a])
                self.max_visit_[node] = max(self.max_visit_.get(node, 0.0), dur)
                # the teacher moved on once at rest: label the final rest (and at least the
                # last switch_seconds) with the successor
                last = int(np.searchsorted(demo.t, demo.t[b - 1] - self.switch_seconds))
                moving_idx = np.flatnonzero(moving[a:b])
                settled = a + int(moving_idx[-1]) + 1 if moving_idx.size else a
                cut = min(settled, last)
                cut = min(max(cut, a + 1), b - 1) if b - a > 1 else a
                if nxt != END and arm_moving[b - 1] and self.nodes_[node].get(
                        "position") in force_primitives:
                    # a press that ended in mid-motion ended at an event (the bulb gave):
                    # the state the teacher moved on from lies just after it
                    s0, c = _after_event(force, demo.t, b, runs[k + 1][2],
                                         self.switch_seconds)
                    samples[node][0].extend([xs[a:b], xs[s0:c]])
                    samples[node][1].extend([np.full(b - a, node), np.full(c - s0, nxt)])
                    continue
                samples[node][0].append(xs[a:b])
                samples[node][1].append(np.r_[np.full(cut - a, node), np.full(b - cut, nxt)])
        self.columns_ = {}
        self.goals_ = {}
        self.cylindrical_nodes_ = set()
        cylindrical = {f for f in self.frames_ if demos[0].frame(f).cylindrical}
        for i, node in enumerate(self.nodes_):
            if mp_frames is None or "position" not in node:
                used = list(range(nf))
            else:
                own = mp_frames.get("position", {}).get(node["position"])
                used = [k for k, f in enumerate(self.frames_) if f == own] or list(range(nf))
            self.columns_[i] = np.array([3 * k + c for k in used for c in range(3)], dtype=int)
            if len(used) == 1 and self.frames_[used[0]] in cylindrical:
                self.cylindrical_nodes_.add(i)
            goal = None
            if mp_goals is not None and "position" in node and len(used) == 1:
                goal = mp_goals.get("position", {}).get(node["position"])
            self.goals_[i] = (np.zeros(len(self.columns_[i])) if goal is None
                              else np.asarray(goal, dtype=float)[:3])
        # by predecessor: where the node's visits ended, in its position primitive's frame,
        # and the primitives of the entities that do not define nodes active longest in them
        ends: dict[tuple[int, int], list[np.ndarray]] = {}
        path_ends: dict[tuple[int, ...], list[np.ndarray]] = {}
        others: dict[tuple[int, int], dict[str, Counter]] = {}
        for runs, x, lab in zip(self.visits_, feats, labels, strict=True):
            for (node, a, b), (edge, path) in zip(runs, _contexts(runs), strict=True):
                for e in self.entities:
                    if e not in self.node_entities_:
                        others.setdefault(edge, {}).setdefault(e, Counter()).update(
                            lab[e][a:b].tolist())
                if len(self.columns_[node]) != 3:
                    continue
                p = x[b - 1, self.columns_[node]]
                if node in self.cylindrical_nodes_:
                    p = _cartesian(p[None])[0]
                ends.setdefault(edge, []).append(p)
                path_ends.setdefault(path, []).append(p)
        self.edge_goals_ = {e: np.mean(v, axis=0) for e, v in ends.items()}
        self.path_goals_ = {p: (len(v), np.mean(v, axis=0)) for p, v in path_ends.items()}
        self.edge_primitives_ = {edge: {e: str(c.most_common(1)[0][0]) for e, c in v.items()}
                                 for edge, v in others.items()}
        self.edge_orientations_ = self._edge_orientations(demos, arm, mp_frames)
        self.node_scaling_ = {}
        self.node_range_ = {}
        self.classifiers_ = {}
        for i, (xs_list, ys_list) in samples.items():
            z = self._expand(i, np.concatenate(xs_list))
            mu, sd = z.mean(axis=0), z.std(axis=0)
            # scale floors: 1 cm, a factor e in distance, 1 N, 10% of the hand's range; a
            # feature that barely varied in the demos (the wrench in free air) must not
            # dominate the decision when it varies a little more in a new situation
            d = len(self.columns_[i])
            floor = np.r_[np.full(d, 0.01), 1.0, np.full(3, 1.0),
                          np.full(3 if self.torque else 0, 0.01), 0.1]
            self.node_scaling_[i] = (mu, np.maximum(sd, floor))
            zs = (z - mu) / self.node_scaling_[i][1]
            self.node_range_[i] = (zs.min(axis=0), zs.max(axis=0))
            self.classifiers_[i] = self._train(zs, np.concatenate(ys_list))
        # a start seen in a single demo (while others recur) is a segmentation accident
        counts = Counter(self.start_nodes_)
        starts = sorted(n for n, c in counts.items() if c >= 2) or sorted(counts)
        if len(starts) > 1:
            keep = [i for i, n in enumerate(self.start_nodes_) if n in starts]
            x0 = np.stack([(feats[i][0] - self.mean_) / self.scale_ for i in keep])
            self.start_classifier_ = self._train(x0, np.array(self.start_nodes_)[keep])
        else:
            self.start_classifier_ = _Fitted("logistic", np.array(starts), {})
        return self

    def _edge_orientations(self, demos: Sequence[Demonstration], arm: str,
                           mp_frames: dict[str, dict[str, str]] | None
                           ) -> dict[tuple[int, int], tuple[str, np.ndarray]]:
        """Per edge, the frame in which the visits' final hand rotations agree best, and their
        mean rotation in it, where that frame is not the edge's orientation primitive's and
        the rotations agree in it at least twice as well (by ``orientation_margin``) and by
        ``orientation_gain`` rad more (module docstring). Frames that moved with the hand during
        a visit (a box carried, a bulb turned) do not count for it."""
        out: dict[tuple[int, int], tuple[str, np.ndarray]] = {}
        if ("orientation" in self.node_entities_ or "orientation" not in self.entities
                or mp_frames is None or "orientation" not in mp_frames):
            return out
        ends: dict[tuple[int, int], list[dict[str, np.ndarray]]] = {}
        for demo, runs in zip(demos, self.visits_, strict=True):
            if f"ee_pose/{arm}" not in demo.channels:
                return out
            ee = demo.ee_pose(arm)
            poses = {f: demo.frame(f).poses(demo) for f in self.frames_}
            for (_, a, b), (edge, _) in zip(runs, _contexts(runs), strict=True):
                rel = {}
                for f, fp in poses.items():
                    r0, r1 = tf.relative(fp[[a, b - 1]], ee[[a, b - 1]])
                    moved = (np.linalg.norm(fp[b - 1, :3] - fp[a, :3]) > 0.01
                             or tf.quat_angle(fp[b - 1, 3:], fp[a, 3:]) > 0.1)
                    held = (np.linalg.norm(r1[:3] - r0[:3]) < 0.01
                            and tf.quat_angle(r1[3:], r0[3:]) < 0.05)
                    if not (moved and held):
                        rel[f] = r1[3:]
                ends.setdefault(edge, []).append(rel)
        for edge, visits in ends.items():
            own = mp_frames["orientation"].get(
                self.edge_primitives_.get(edge, {}).get("orientation", ""))
            if len(visits) < 2 or own is None:
                continue
            spread = {}
            for f in self.frames_:
                # a frame counts where it held still in most visits (and two at least)
                qs = [v[f] for v in visits if f in v]
                if len(qs) < max(2, (len(visits) + 1) // 2):
                    continue
                rot = Rotation.from_quat(np.stack(qs), scalar_first=True)
                mean = rot.mean()
                spread[f] = (float(np.mean((mean.inv() * rot).magnitude())),
                             mean.as_quat(scalar_first=True))
            if not spread:
                continue
            best = min(spread, key=lambda f: (spread[f][0], f))
            mine = spread[own][0] if own in spread else np.inf
            if best != own and spread[best][0] * self.orientation_margin < mine \
                    and mine - spread[best][0] > self.orientation_gain:
                out[edge] = (best, spread[best][1])
        return out

    def _expand(self, node: int, x: np.ndarray) -> np.ndarray:
        """Node ``node``'s classifier input from raw feature states ``x (n, d)``: the offset
        ``e`` from its primitive's goal in its own frame and ``log(|e| + 1 mm)`` (so that "at
        the goal", a ball, is one threshold, resolved to millimetres), then wrench and hand."""
        x = np.atleast_2d(x)
        cols = self.columns_[node]
        goal = np.resize(self.goals_[node], len(cols))
        if node in self.cylindrical_nodes_:
            # near a cylinder's axis (a hand turning a bulb) the angle is noise: compare
            # Cartesian positions in the frame
            d = _cartesian(x[:, cols]) - _cartesian(goal[None])
        else:
            d = x[:, cols] - goal
        dist = np.log(np.linalg.norm(d, axis=1, keepdims=True) + 1e-3)
        return np.concatenate([d, dist, x[:, -(7 if self.torque else 4):]], axis=1)

    def _train(self, x: np.ndarray, y: np.ndarray) -> _Fitted:
        classes = np.unique(y)
        if len(classes) == 1:
            return _Fitted(self.classifier, classes, {})
        if self.classifier == "knn":
            k = min(self.n_neighbors, len(y))
            KNeighborsClassifier(n_neighbors=k).fit(x, y)  # validates the input
            return _Fitted("knn", classes, {"x": x, "y": y.astype(float), "k": np.array([k])})
        clf = LogisticRegression(C=self.C, max_iter=2000, class_weight="balanced",
                                 random_state=self.random_state)
        clf.fit(x, y)
        return _Fitted("logistic", clf.classes_, {"coef": clf.coef_, "intercept": clf.intercept_})

    # --------------------------------------------------------------- decide
    def successors(self, node: int) -> list[int]:
        return sorted({j for (i, j) in self.edges_ if i == node})

    def standardise(self, x: np.ndarray) -> np.ndarray:
        return (np.asarray(x, dtype=float) - self.mean_) / self.scale_

    def start(self, x: np.ndarray) -> int:
        """The start node for the feature state ``x (d,)`` of the first observation."""
        clf = self.start_classifier_
        return int(clf.classes[int(np.argmax(clf.proba(self.standardise(x))[0]))])

    def _node_input(self, node: int, x: np.ndarray) -> np.ndarray:
        """Node ``node``'s standardised classifier input for the feature state ``x (d,)``,
        clipped to the demonstrated range: a linear classifier must not extrapolate, and closer
        to the goal than any demonstration came (the replay converges onto the mean goal; each
        demo ended a few centimetres from it) reads as the closest demonstrated state."""
        mu, sd = self.node_scaling_[node]
        z = (self._expand(node, x) - mu) / sd
        if node in self.node_range_:
            lo, hi = self.node_range_[node]
            z = np.clip(z, lo, hi)
        return z

    def decide(self, node: int, x: np.ndarray) -> tuple[int, float]:
        """The node to be in next (``node`` itself, a successor or :data:`END`) and its
        probability, for the feature state ``x (d,)``."""
        clf = self.classifiers_[node]
        p = clf.proba(self._node_input(node, x))[0]
        stay = np.flatnonzero(clf.classes == node)
        if stay.size == 0 or len(clf.classes) < 3:
            j = int(np.argmax(p))
            return int(clf.classes[j]), float(p[j])
        # first stay or go, then which successor: with several successors the mass of "go"
        # is split between them, and stay could win the argmax with a minority
        p_stay = float(p[stay[0]])
        if p_stay >= 0.5:
            return node, p_stay
        q = p.copy()
        q[stay[0]] = -1.0
        j = int(np.argmax(q))
        return int(clf.classes[j]), 1.0 - p_stay

    @staticmethod
    def _by_path(table: dict[tuple[int, ...], Any], path: tuple[int, ...]) -> list:
        """The entries of ``table`` (keyed by the demonstrations' paths) whose paths end with
        the longest end of ``path`` (at least its last two nodes) any of them ends with; the
        exact path's entry alone where there is one; empty when none matches."""
        if path in table:
            return [table[path]]
        for n in range(len(path) - 1, 1, -1):
            end = path[-n:]
            found = [v for p, v in table.items() if p[-n:] == end]
            if found:
                return found
        return []

    def _after_path(self, path: tuple[int, ...]) -> set[int] | None:
        """The successors after the demonstrations' paths that end as ``path`` does
        (:meth:`_by_path`); None when none does."""
        found = self._by_path(self.history_next_, path)
        return set().union(*found) if found else None

    def visit_goal(self, node: int, prev: int, path: Sequence[int] | None = None
                   ) -> np.ndarray | None:
        """Where the demonstrations' visits of ``node`` ended (in its position primitive's
        frame), after the same ``path`` (:meth:`_by_path`, the visits' mean) or else from the
        same predecessor ``prev``; None when neither was demonstrated. The predecessor alone
        pools visits that mean different things: with demo seed 4 one demonstration's grasp of
        the red box was labelled as the green box's grasp, and the green box's goal came out
        3 cm off."""
        found = self._by_path(self.path_goals_, tuple(path)) if path else []
        if found:
            n = np.array([c for c, _ in found], dtype=float)
            return (n[:, None] * np.stack([g for _, g in found])).sum(axis=0) / n.sum()
        g = self.edge_goals_.get((prev, node))
        return None if g is None else np.asarray(g, dtype=float)

    def choose(self, node: int, x: np.ndarray, prev: int | None = None,
               path: Sequence[int] | None = None) -> tuple[int, float]:
        """The successor of ``node`` (a node or :data:`END`, never ``node`` itself) for the
        feature state ``x (d,)`` and its probability among the successors: what the executor
        asks once a node's primitives have run their course (see
        :func:`lfdkit.execute.executor.execute`). A single successor is certain. Given the
        node ``prev`` the visit came from, the successors are those the demonstrations went
        on to after that same pair, when they did: a node can mean two places in a task (the
        hand over the green box before it picks it, and again after it has stacked it on the
        yellow one), and its own frame cannot tell them apart. Given the ``path`` the run took
        (:func:`reduce_history` of ``START`` and the nodes visited, ``node`` last), those after
        the longest end of it the demonstrations' paths ended with (module docstring)."""
        succ = [j for j in self.successors(node) if j != node]
        seen = self._after_path(tuple(path)) if path else None
        if not seen and prev is not None:
            seen = self.edge_next_.get((prev, node))
        if seen:
            succ = [j for j in succ if j in seen] or succ
        if not succ:
            return node, 1.0
        if len(succ) == 1:
            return succ[0], 1.0
        clf = self.classifiers_[node]
        z = self._node_input(node, x)
        keep = [k for k, c in enumerate(clf.classes) if int(c) in succ]
        if not keep:
            return succ[0], 1.0 / len(succ)
        if clf.kind == "knn":
            # the nearest samples labelled with a successor vote: the nearest ones overall
            # may all be "stay" samples, which say nothing about where to go
            p = clf.proba(z, among=clf.classes[keep])[0]
            q = p[keep]
        else:
            p = clf.proba(z)[0]
            q = p[keep] / max(float(p[keep].sum()), 1e-12)
        j = int(np.argmax(q))
        return int(clf.classes[keep[j]]), float(q[j])

    # ------------------------------------------------------------ serialise
    def to_dict(self) -> dict[str, Any]:
        return {
            "params": {"entities": list(self.entities),
                       "node_entities": None if self.node_entities is None
                       else list(self.node_entities), "classifier": self.classifier,
                       "C": self.C, "n_neighbors": self.n_neighbors,
                       "min_node_seconds": self.min_node_seconds,
                       "switch_seconds": self.switch_seconds, "torque": self.torque,
                       "orientation_margin": self.orientation_margin,
                       "orientation_gain": self.orientation_gain,
                       "random_state": self.random_state},
            "frames": list(self.frames_), "arm": self.arm_, "nodes": self.nodes_,
            "edges": [[i, j, c] for (i, j), c in sorted(self.edges_.items())],
            "start_nodes": list(self.start_nodes_),
            "visits": [[list(v) for v in runs] for runs in self.visits_],
            "max_visit": {str(k): v for k, v in self.max_visit_.items()},
            "mean": self.mean_.copy(), "scale": self.scale_.copy(),
            "classifiers": {str(k): c.to_dict() for k, c in self.classifiers_.items()},
            "columns": {str(k): c.copy() for k, c in self.columns_.items()},
            "goals": {str(k): g.copy() for k, g in self.goals_.items()},
            "edge_goals": [[i, j, g.tolist()] for (i, j), g in sorted(self.edge_goals_.items())],
            "path_goals": [[list(p), int(c), g.tolist()]
                           for p, (c, g) in sorted(self.path_goals_.items())],
            "edge_primitives": [[i, j, m] for (i, j), m in
                                sorted(self.edge_primitives_.items())],
            "edge_next": [[i, j, sorted(v)] for (i, j), v in sorted(self.edge_next_.items())],
            "history_next": [[list(p), sorted(v)]
                             for p, v in sorted(self.history_next_.items())],
            "edge_orientations": [[i, j, f, [float(c) for c in q]] for (i, j), (f, q) in
                                  sorted(self.edge_orientations_.items())],
            "cylindrical_nodes": sorted(self.cylindrical_nodes_),
            "node_scaling": {str(k): [m.copy(), v.copy()] for k, (m, v) in
                             self.node_scaling_.items()},
            "node_range": {str(k): [lo.copy(), hi.copy()] for k, (lo, hi) in
                           self.node_range_.items()},
            "start_classifier": self.start_classifier_.to_dict(),
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> SequenceGraph:
        g = cls(**{"torque": False, **d["params"]})  # skills saved before torque: without
        g.node_entities_ = tuple(g.node_entities or g.entities)
        g.frames_ = [str(f) for f in d["frames"]]
        g.arm_ = str(d["arm"])
        g.nodes_ = [{str(k): str(v) for k, v in n.items()} for n in d["nodes"]]
        g.edges_ = {(int(i), int(j)): int(c) for i, j, c in d["edges"]}
        g.start_nodes_ = [int(s) for s in d["start_nodes"]]
        g.visits_ = [[tuple(int(x) for x in v) for v in runs] for runs in d["visits"]]
        g.max_visit_ = {int(k): float(v) for k, v in d["max_visit"].items()}
        g.mean_ = np.asarray(d["mean"], dtype=float)
        g.scale_ = np.asarray(d["scale"], dtype=float)
        g.classifiers_ = {int(k): _Fitted.from_dict(c) for k, c in d["classifiers"].items()}
        g.start_classifier_ = _Fitted.from_dict(d["start_classifier"])
        g.columns_ = {int(k): np.asarray(c, dtype=int) for k, c in d["columns"].items()}
        g.goals_ = {int(k): np.asarray(v, dtype=float) for k, v in d["goals"].items()}
        g.edge_goals_ = {(int(i), int(j)): np.asarray(v, dtype=float)
                         for i, j, v in d.get("edge_goals", [])}
        g.path_goals_ = {tuple(int(k) for k in p): (int(c), np.asarray(v, dtype=float))
                         for p, c, v in d.get("path_goals", [])}
        g.edge_primitives_ = {(int(i), int(j)): {str(k): str(v) for k, v in m.items()}
                              for i, j, m in d.get("edge_primitives", [])}
        g.edge_next_ = {(int(i), int(j)): {int(x) for x in v}
                        for i, j, v in d.get("edge_next", [])}
        g.history_next_ = {tuple(int(n) for n in p): {int(x) for x in v}
                           for p, v in d.get("history_next", [])}
        g.edge_orientations_ = {(int(i), int(j)): (str(f), np.asarray(q, dtype=float))
                                for i, j, f, q in d.get("edge_orientations", [])}
        g.cylindrical_nodes_ = {int(k) for k in d.get("cylindrical_nodes", [])}
        g.node_scaling_ = {int(k): (np.asarray(m, dtype=float), np.asarray(v, dtype=float))
                           for k, (m, v) in d["node_scaling"].items()}
        g.node_range_ = {int(k): (np.asarray(lo, dtype=float), np.asarray(hi, dtype=float))
                         for k, (lo, hi) in d.get("node_range", {}).items()}
        width = len(g.mean_)
        for k, c in g.columns_.items():
            if c.size == 0 or c.min() < 0 or c.max() >= width:
                raise ValueError(f"columns of node {k} fall outside the {width} features")
        n = len(g.nodes_)
        for (i, j) in g.edges_:
            if not (0 <= i < n and (j == END or 0 <= j < n)):
                raise ValueError(f"edge ({i}, {j}) names a node outside 0..{n - 1}")
        for (i, j), v in g.edge_goals_.items():
            if not ((i == START or 0 <= i < n) and 0 <= j < n) or v.shape != (3,) or not (
                    np.all(np.isfinite(v))):
                raise ValueError(f"edge goal ({i}, {j}) names a node outside 0..{n - 1} or is "
                                 "not three finite numbers")
        for p, (c, v) in g.path_goals_.items():
            if not all(k == START or 0 <= k < n for k in p) or c < 1 or v.shape != (3,) or not (
                    np.all(np.isfinite(v))):
                raise ValueError(f"path goal {list(p)} names a node outside 0..{n - 1}, counts "
                                 "no visit or is not three finite numbers")
        for (i, j), (f, q) in g.edge_orientations_.items():
            if not ((i == START or 0 <= i < n) and 0 <= j < n):
                raise ValueError(f"edge_orientations ({i}, {j}) names a node outside "
                                 f"0..{n - 1}")
            if q.shape != (4,) or not np.all(np.isfinite(q)) or abs(np.linalg.norm(q) - 1) > 1e-6:
                raise ValueError(f"edge_orientations ({i}, {j}): not a unit quaternion")
            if f not in g.frames_:
                raise ValueError(f"edge_orientations ({i}, {j}): unknown frame {f!r}")
        if set(g.classifiers_) != set(range(n)):
            raise ValueError(f"classifiers for nodes {sorted(g.classifiers_)}, expected 0..{n-1}")
        if g.mean_.shape != g.scale_.shape:
            raise ValueError("mean and scale differ in shape")
        return g
