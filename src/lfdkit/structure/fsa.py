r"""The finite-state automaton of Niekum et al. (2013), Sec. IV-B, with semantic splitting.

Notation. A demonstration is a sequence of exemplars (:class:`~lfdkit.structure.exemplar.
Exemplar`: segments labelled with a motion category). The FSA has one node per motion category
holding its exemplars, plus the pseudo-nodes :data:`START` and :data:`END`; every demonstration
is the path ``START -> n(e_1) -> ... -> n(e_m) -> END``. The transition matrix counts the
demonstrations' steps, ``T[i, j] = #{consecutive (e, e') : n(e) = i, n(e') = j}``
(:meth:`FSA.transition_matrix`; row-normalised it is the empirical transition probability).

Semantic splitting. A motion category may serve different purposes at different points of the
task (the same "grasp" movement picks up the leg, then later the top of the leg). For a node
``N`` with parent set ``P`` (the nodes that precede its exemplars, START included), every split
of ``P`` into two non-empty sets ``P_in``, ``P_out`` divides its exemplars into ``E_in`` (those
preceded by a node of ``P_in``) and ``E_out``. The split is made when any of:

(a) *frames*: the coordinate frames of ``E_in`` and of ``E_out`` are disjoint sets;
(b) *successors*: the nodes that follow ``E_in`` and those that follow ``E_out`` (END
    included) are disjoint sets;
(c) *lengths*: the durations of ``E_in`` and ``E_out`` differ significantly by the two-sample
    Kolmogorov-Smirnov test: with ``D = sup_x |F_in(x) - F_out(x)|``, reject the null hypothesis
    of one distribution at level ``alpha = 0.05`` (``scipy.stats.ks_2samp`` p-value < alpha,
    i.e. ``sqrt(n m / (n + m)) D > K_alpha``). *Typo in the paper*: its inequality is the
    wrong way round (it would split when the distributions do *not* differ); the evident intent
    (split a node whose uses differ in length) is implemented.

``N`` is replaced by ``A`` (keeps ``N``'s id, holds ``E_in``) and ``B`` (a new id, holds
``E_out``); the transitions become ``T[p, A]`` for ``p in P_in``, ``T[p, B]`` for
``p in P_out``, ``T[A, d]`` for ``d in D_in`` and ``T[B, d]`` for ``d in D_out``, where
``D_in``/``D_out`` are the successors of ``E_in``/``E_out``. *Typo in the paper*: its formulas
for these four sets of transitions mix up the in/out sets; the evident intent (each half keeps
the edges of its own exemplars), written above, is implemented. The counts are
recounted from the exemplars each of ``A`` and ``B`` holds, so ``T[p, A] = T_old[p, N]`` for
``p in P_in`` and ``T[A, d] + T[B, d] = T_old[N, d]`` (a self-loop ``N -> N`` is resolved per
exemplar into ``A``/``B`` edges).

Which split wins: every candidate satisfying at least one criterion is ranked by (most criteria
satisfied, smallest KS p-value, enumeration order), and the first is made. Candidates are
enumerated with the parents sorted by id, the lowest-id parent always in ``P_in`` and the other
parents' membership of ``P_in`` read as the bits of a counter ``0, 1, ..., 2^(|P|-1) - 2``
(first: ``P_in`` = the lowest-id parent alone), so the result is deterministic. Nodes are
examined in id order and the first node with a split is split; this is repeated until no node
has a split. It terminates: every split divides a node's exemplars into two non-empty groups.
A split node is named after its parent with ``.a`` (``A``) or ``.b`` appended.

Transition classifiers. Each node with more than one successor gets a classifier (nearest
neighbour by default, :mod:`lfdkit.structure.transition`) trained on each of its exemplars'
*final* observation labelled with the node that followed it; START's is trained on the demos'
first observations labelled with their first node. A node with one successor needs none.
"""

from __future__ import annotations

import warnings
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation
from scipy.stats import ks_2samp

from lfdkit.data import transforms as tf
from lfdkit.structure.exemplar import (
    Exemplar,
    StructureError,
    check_gripper_weight,
    feature_width,
    weigh_grippers,
)
from lfdkit.structure.transition import CLASSIFIERS, TransitionClassifier, make_estimator

__all__ = ["CRITERIA", "END", "FSA", "START", "FSANode", "SplitCandidate", "split_candidates",
           "symmetric_turn"]

START = -2
"""The pseudo-node every demonstration starts from."""
END = -1
"""The pseudo-node every demonstration ends in."""
CRITERIA = ("frames", "successors", "lengths")
"""The semantic-splitting criteria (a), (b), (c) of the module docstring."""
FORMAT_VERSION = 1


@dataclass
class FSANode:
    """A node: its name (the motion category, ``.a``/``.b`` appended per split) and label."""

    name: str
    label: str


@dataclass(frozen=True)
class SplitCandidate:
    """One split of a node's parents, with what each criterion says about it."""

    node: int
    p_in: tuple[int, ...]
    p_out: tuple[int, ...]
    frames_disjoint: bool
    successors_disjoint: bool
    ks_statistic: float
    ks_pvalue: float
    alpha: float = 0.05
    enabled: tuple[str, ...] = CRITERIA

    @property
    def lengths_differ(self) -> bool:
        return bool(self.ks_pvalue < self.alpha)

    @property
    def criteria(self) -> tuple[str, ...]:
        """The enabled criteria that call for this split (empty: no split)."""
        held = {"frames": self.frames_disjoint, "successors": self.successors_disjoint,
                "lengths": self.lengths_differ}
        return tuple(c for c in CRITERIA if c in self.enabled and held[c])


def _neighbours(assignment: Sequence[Sequence[int]], i: int, k: int) -> tuple[int, int]:
    seq = assignment[i]
    return (seq[k - 1] if k > 0 else START), (seq[k + 1] if k + 1 < len(seq) else END)


def ks_test(a: Sequence[float], b: Sequence[float]):
    """``scipy.stats.ks_2samp(a, b)`` (two-sided, exact for small samples); scipy's notice
    that an exact p-value fell back to the asymptotic one is not a warning here."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "ks_2samp: Exact calculation unsuccessful",
                                RuntimeWarning)
        return ks_2samp(a, b)


MAX_PARENTS = 12
"""Beyond this many parents (``2^(|P|-1) - 1`` splits), only the splits of one parent against
the rest are tried (``|P|`` of them), so that a noisy segmentation cannot stall the build."""


def split_candidates(sequences: Sequence[Sequence[Exemplar]],
                     assignment: Sequence[Sequence[int]], node: int, *, alpha: float = 0.05,
                     criteria: Sequence[str] = CRITERIA) -> list[SplitCandidate]:
    """Every split of ``node``'s parents into two non-empty sets, in enumeration order (module
    docstring), each with its criteria evaluated. ``assignment[i][k]`` is the node of
    ``sequences[i][k]``. A node with fewer than two parents has none; one with more than
    :data:`MAX_PARENTS` gets the one-against-the-rest splits only."""
    members = [(i, k) for i, seq in enumerate(assignment) for k, n in enumerate(seq)
               if n == node]
    pred = {m: _neighbours(assignment, *m)[0] for m in members}
    succ = {m: _neighbours(assignment, *m)[1] for m in members}
    parents = sorted(set(pred.values()))
    out = []
    rest = parents[1:]
    if len(parents) > MAX_PARENTS:
        groups = [{p} for p in parents]
    else:  # all ones would leave P_out empty
        groups = [{parents[0], *(p for b, p in enumerate(rest) if mask >> b & 1)}
                  for mask in range(2 ** len(rest) - 1)]
    for chosen in groups:
        p_in = tuple(p for p in parents if p in chosen)
        p_out = tuple(p for p in parents if p not in chosen)
        e_in = [m for m in members if pred[m] in chosen]
        e_out = [m for m in members if pred[m] not in chosen]
        frames_in = {sequences[i][k].frame for i, k in e_in}
        frames_out = {sequences[i][k].frame for i, k in e_out}
        succ_in = {succ[m] for m in e_in}
        succ_out = {succ[m] for m in e_out}
        res = ks_test([sequences[i][k].duration for i, k in e_in],
                      [sequences[i][k].duration for i, k in e_out])
        out.append(SplitCandidate(node, p_in, p_out, not (frames_in & frames_out),
                                  not (succ_in & succ_out), float(res.statistic),
                                  float(res.pvalue), alpha, tuple(criteria)))
    return out


def _best(cands: Sequence[SplitCandidate]) -> SplitCandidate | None:
    ranked = [(-len(c.criteria), c.ks_pvalue, n, c) for n, c in enumerate(cands) if c.criteria]
    return min(ranked, key=lambda r: r[:3])[3] if ranked else None


class FSA:
    """Finite-state automaton with semantic splitting and transition classifiers (module
    docstring).

    Parameters
    ----------
    split : apply semantic splitting ("fsa-split"; False: "fsa-basic").
    classifier : "knn" (default), "logistic" or a scikit-learn classifier instance.
    n_neighbors : k of "knn" (1: the paper's nearest neighbour).
    alpha : the KS test's level.
    criteria : the splitting criteria used, a subset of :data:`CRITERIA`.
    random_state : seed of stochastic classifiers.
    gripper_weight : factor on the gripper openings' features (:data:`GRIPPER_SCALE`) in the
        transition classifiers and the choice of exemplar (1: as the features are; needs
        ``arms``/``objects`` otherwise). A larger one makes "the hand closed on something or
        on nothing" count more against the poses.

    Attributes (after :meth:`fit`)
    ------------------------------
    sequences_ : per demo, its exemplars.  assignment_ : per demo, each exemplar's node id.
    nodes_ : :class:`FSANode` per id ``0..n-1``.  edges_ : ``{(i, j): count}``, ids or
    :data:`START` / :data:`END`.  splits_ : the splits made, in order.
    classifiers_ : node id (or START) -> :class:`TransitionClassifier`, for nodes with more than
    one successor.  arms_, objects_ : the observation features' layout (None when not given).
    """

    def __init__(self, *, split: bool = True, classifier: Any = "knn", n_neighbors: int = 1,
                 alpha: float = 0.05, criteria: Sequence[str] = CRITERIA,
                 random_state: int | None = 0, gripper_weight: float = 1.0) -> None:
        self.split = split
        self.classifier = classifier
        self.n_neighbors = n_neighbors
        self.alpha = alpha
        self.criteria = tuple(criteria)
        self.random_state = random_state
        self.gripper_weight = check_gripper_weight(gripper_weight, "params.gripper_weight")

    # ----------------------------------------------------------------- build
    @classmethod
    def build(cls, exemplar_sequences: Sequence[Sequence[Exemplar]], split: bool = True,
              classifier: Any = "knn", random_state: int | None = 0, *,
              arms: Sequence[str] | None = None, objects: Sequence[str] | None = None,
              **params: Any) -> FSA:
        """``FSA(split=..., classifier=..., random_state=..., **params).fit(...)``."""
        return cls(split=split, classifier=classifier, random_state=random_state,
                   **params).fit(exemplar_sequences, arms=arms, objects=objects)

    def fit(self, exemplar_sequences: Sequence[Sequence[Exemplar]], *,
            arms: Sequence[str] | None = None, objects: Sequence[str] | None = None) -> FSA:
        """Build nodes, split them (when ``split``), count transitions, train classifiers.

        ``exemplar_sequences``: per demo, its exemplars in order
        (:func:`~lfdkit.structure.exemplar.exemplars_from_demos`); ``arms``/``objects``: the
        layout of their observation features (needed by replay).
        """
        seqs = [list(s) for s in exemplar_sequences]
        if not seqs or any(not s for s in seqs):
            raise StructureError("exemplars", "need at least one demo, each with exemplars")
        unknown = set(self.criteria) - set(CRITERIA)
        if unknown:
            raise StructureError("params.criteria", f"unknown {sorted(unknown)}; use "
                                 f"{CRITERIA}")
        width = {len(e.first_obs) for s in seqs for e in s} | {
            len(e.last_obs) for s in seqs for e in s}
        if len(width) != 1:
            raise StructureError("exemplars", f"observation features of lengths "
                                 f"{sorted(width)}")
        self._layout(arms, objects, width.pop())
        self.sequences_ = seqs
        labels: list[str] = []
        for s in seqs:
            for e in s:
                if e.label not in labels:
                    labels.append(e.label)
        self.nodes_ = [FSANode(lab, lab) for lab in labels]
        index = {lab: n for n, lab in enumerate(labels)}
        self.assignment_ = [[index[e.label] for e in s] for s in seqs]
        self.splits_: list[dict[str, Any]] = []
        while self.split:
            for n in range(len(self.nodes_)):
                best = _best(split_candidates(self.sequences_, self.assignment_, n,
                                              alpha=self.alpha, criteria=self.criteria))
                if best is not None:
                    self._apply(best)
                    break
            else:
                break
        self._count()
        self._train()
        return self

    def _layout(self, arms, objects, width: int) -> None:
        self.arms_ = None if arms is None else [str(a) for a in arms]
        self.objects_ = None if objects is None else [str(o) for o in objects]
        if arms is not None and objects is not None:
            want = feature_width(self.arms_, self.objects_)
            if want != width:
                raise StructureError("arms", f"{len(self.arms_)} arms and "
                                     f"{len(self.objects_)} objects make {want} features, "
                                     f"the exemplars have {width}")

    def _apply(self, c: SplitCandidate) -> None:
        n, b = c.node, len(self.nodes_)
        old = self.nodes_[n]
        preds = {(i, k): _neighbours(self.assignment_, i, k)[0]
                 for i, seq in enumerate(self.assignment_) for k, m in enumerate(seq) if m == n}
        for (i, k), p in preds.items():
            if p in c.p_out:
                self.assignment_[i][k] = b
        self.nodes_[n] = FSANode(f"{old.name}.a", old.label)
        self.nodes_.append(FSANode(f"{old.name}.b", old.label))
        self.splits_.append({"node": n, "new": b, "name": old.name, "p_in": list(c.p_in),
                             "p_out": list(c.p_out), "criteria": list(c.criteria),
                             "ks_pvalue": c.ks_pvalue})

    def _count(self) -> None:
        edges: Counter = Counter()
        for seq in self.assignment_:
            path = [START, *seq, END]
            edges.update(zip(path[:-1], path[1:], strict=True))
        self.edges_ = dict(sorted(edges.items()))

    def _train(self) -> None:
        est = make_estimator(self.classifier, n_neighbors=self.n_neighbors,
                             random_state=self.random_state)
        data: dict[int, tuple[list, list]] = {}
        for i, seq in enumerate(self.assignment_):
            first = self.sequences_[i][0]
            data.setdefault(START, ([], []))
            data[START][0].append(first.first_obs)
            data[START][1].append(seq[0])
            for k, node in enumerate(seq):
                nxt = _neighbours(self.assignment_, i, k)[1]
                data.setdefault(node, ([], []))
                data[node][0].append(self.sequences_[i][k].last_obs)
                data[node][1].append(nxt)
        self.classifiers_ = {}
        for node in sorted(data):
            x, y = data[node]
            if len(set(y)) > 1:
                self.classifiers_[node] = TransitionClassifier(est).fit(self._weigh(np.stack(x)),
                                                                        np.array(y))

    def _weigh(self, x: np.ndarray) -> np.ndarray:
        return weigh_grippers(np.asarray(x, dtype=float), self.arms_, self.gripper_weight)

    # ---------------------------------------------------------------- query
    def successors(self, node: int) -> list[int]:
        """Ids that follow ``node`` in some demonstration (END = -1 first)."""
        return sorted({j for (i, j) in self.edges_ if i == node})

    def predecessors(self, node: int) -> list[int]:
        """Ids that precede ``node`` in some demonstration (START = -2 first)."""
        return sorted({i for (i, j) in self.edges_ if j == node})

    def node_name(self, node: int) -> str:
        return {START: "START", END: "END"}.get(node) or self.nodes_[node].name

    def exemplars(self, node: int) -> list[Exemplar]:
        """The node's exemplars, in (demo, position) order."""
        return [self.sequences_[i][k] for i, seq in enumerate(self.assignment_)
                for k, n in enumerate(seq) if n == node]

    def frames(self, node: int) -> list[str]:
        """The sorted coordinate frames of the node's exemplars."""
        return sorted({e.frame for e in self.exemplars(node)})

    def order(self) -> list[int]:
        """``[START, 0, ..., n-1, END]``: the rows and columns of :meth:`transition_matrix`."""
        return [START, *range(len(self.nodes_)), END]

    def transition_matrix(self, normalise: bool = False) -> np.ndarray:
        """``T (n + 2, n + 2)`` in the order of :meth:`order`: counts, or rows normalised to
        probabilities (END's row stays zero)."""
        ids = {n: k for k, n in enumerate(self.order())}
        t = np.zeros((len(ids), len(ids)))
        for (i, j), c in self.edges_.items():
            t[ids[i], ids[j]] = c
        if normalise:
            rows = t.sum(axis=1, keepdims=True)
            t = np.divide(t, rows, out=np.zeros_like(t), where=rows > 0)
        return t

    def max_visits(self) -> int:
        """The most visits of any one node within one demonstration."""
        return max(max(Counter(seq).values()) for seq in self.assignment_)

    def start(self, x: np.ndarray) -> int:
        """The first node for the first observation's features ``x (d,)``."""
        return self.next_node(START, x)

    def next_node(self, node: int, x: np.ndarray) -> int:
        """The node after ``node`` for the current features ``x (d,)`` (maybe END)."""
        if node in self.classifiers_:
            return self.classifiers_[node].predict(self._weigh(x))
        succ = self.successors(node)
        return succ[0] if succ else END

    def choose_exemplar(self, node: int, x: np.ndarray) -> Exemplar:
        """The node's exemplar whose first observation is nearest (Euclidean) to ``x (d,)``;
        ties go to the earliest (demo, position)."""
        ex = self.exemplars(node)
        x = self._weigh(x)
        d = [float(np.linalg.norm(self._weigh(e.first_obs) - x)) for e in ex]
        return ex[int(np.argmin(d))]

    def summary(self) -> str:
        """One line per node: name, frames, exemplar count, successors with counts."""
        lines = []
        for n in [START, *range(len(self.nodes_))]:
            succ = ", ".join(f"{self.node_name(j)} ({self.edges_[(n, j)]})"
                             for j in self.successors(n))
            head = "START" if n == START else (
                f"{n:>2} {self.node_name(n)} [{', '.join(self.frames(n))}] "
                f"x{len(self.exemplars(n))}")
            lines.append(f"{head} -> {succ}")
        for sp in self.splits_:
            lines.append(f"split {sp['name']} by {'+'.join(sp['criteria'])}: parents "
                         f"{[self.node_name(p) for p in sp['p_in']]} | "
                         f"{[self.node_name(p) for p in sp['p_out']]}")
        return "\n".join(lines)

    def unsplit(self) -> FSA:
        """The same exemplars as an FSA without splitting (for "before" drawings)."""
        return FSA(split=False, classifier=self.classifier, n_neighbors=self.n_neighbors,
                   alpha=self.alpha, criteria=self.criteria,
                   random_state=self.random_state, gripper_weight=self.gripper_weight
                   ).fit(self.sequences_, arms=self.arms_, objects=self.objects_)

    # ------------------------------------------------------------ serialise
    def to_dict(self) -> dict[str, Any]:
        """JSON values and arrays only (``Skill.structure``); :meth:`from_dict` inverts it."""
        clf = self.classifier if isinstance(self.classifier, str) else type(
            self.classifier).__name__
        return {
            "format": "fsa", "version": FORMAT_VERSION,
            "params": {"split": bool(self.split), "classifier": clf,
                       "n_neighbors": int(self.n_neighbors), "alpha": float(self.alpha),
                       "criteria": list(self.criteria), "random_state": self.random_state,
                       "gripper_weight": self.gripper_weight},
            "arms": self.arms_, "objects": self.objects_,
            "exemplars": [[e.to_dict() for e in s] for s in self.sequences_],
            "nodes": [{"name": n.name, "label": n.label} for n in self.nodes_],
            "assignment": [list(map(int, s)) for s in self.assignment_],
            "edges": [[int(i), int(j), int(c)] for (i, j), c in self.edges_.items()],
            "splits": [dict(s) for s in self.splits_],
            "classifiers": {str(k): c.to_dict(f"classifiers.{k}")
                            for k, c in self.classifiers_.items()},
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> FSA:
        """Rebuild from :meth:`to_dict`; :class:`StructureError` names the first bad field."""
        if not isinstance(d, Mapping) or d.get("format") != "fsa":
            raise StructureError("format", "not an FSA structure (format != 'fsa')")
        obj = cls(**_params(d.get("params")))
        obj.sequences_ = _exemplars(d.get("exemplars"))
        width = len(obj.sequences_[0][0].first_obs)
        obj._layout(_names(d, "arms"), _names(d, "objects"), width)
        nodes = d.get("nodes")
        if not isinstance(nodes, list) or not nodes:
            raise StructureError("nodes", "expected a non-empty list")
        obj.nodes_ = []
        for n, nd in enumerate(nodes):
            if not (isinstance(nd, Mapping) and isinstance(nd.get("name"), str)
                    and isinstance(nd.get("label"), str)):
                raise StructureError(f"nodes[{n}]", "expected {'name': str, 'label': str}")
            obj.nodes_.append(FSANode(nd["name"], nd["label"]))
        asg = d.get("assignment")
        if not isinstance(asg, list) or len(asg) != len(obj.sequences_):
            raise StructureError("assignment", "expected one list per demo")
        obj.assignment_ = []
        for i, (seq, ex) in enumerate(zip(asg, obj.sequences_, strict=True)):
            if not isinstance(seq, list) or len(seq) != len(ex):
                raise StructureError(f"assignment[{i}]", f"expected {len(ex)} node ids")
            for k, n in enumerate(seq):
                if isinstance(n, bool) or not isinstance(n, int) or not 0 <= n < len(nodes):
                    raise StructureError(f"assignment[{i}][{k}]", f"{n!r} is not a node id")
                if obj.nodes_[n].label != ex[k].label:
                    raise StructureError(f"assignment[{i}][{k}]", f"node {n} is "
                                         f"{obj.nodes_[n].label!r}, the exemplar "
                                         f"{ex[k].label!r}")
            obj.assignment_.append(list(seq))
        obj._count()
        edges = d.get("edges")
        try:
            stored = {(int(i), int(j)): int(c) for i, j, c in edges}
        except (TypeError, ValueError):
            raise StructureError("edges", "expected [[from, to, count], ...]") from None
        if stored != obj.edges_:
            raise StructureError("edges", "do not match the transitions of 'assignment'")
        splits = d.get("splits", [])
        if not isinstance(splits, list) or not all(isinstance(s, Mapping) for s in splits):
            raise StructureError("splits", "expected a list of objects")
        obj.splits_ = [dict(s) for s in splits]
        clfs = d.get("classifiers")
        if not isinstance(clfs, Mapping):
            raise StructureError("classifiers", "expected an object")
        obj.classifiers_ = {}
        for key, c in clfs.items():
            try:
                node = int(key)
            except ValueError:
                raise StructureError(f"classifiers.{key}", "key is not a node id") from None
            where = f"classifiers.{key}"
            clf = TransitionClassifier.from_dict(c, where)
            succ = set(obj.successors(node))
            if len(succ) < 2 or not set(clf.classes_.tolist()) <= succ:
                raise StructureError(f"{where}.y", f"classes {clf.classes_.tolist()} are not "
                                     f"successors {sorted(succ)} of node {node}")
            if clf.x_.shape[1] != width:
                raise StructureError(f"{where}.x", f"has {clf.x_.shape[1]} features, "
                                     f"expected {width}")
            obj.classifiers_[node] = clf
        if obj.classifier not in CLASSIFIERS and obj.classifiers_:
            # a plugged-in estimator is stored by class name; its classifiers carry it
            obj.classifier = next(iter(obj.classifiers_.values())).estimator
        for node in [START, *range(len(obj.nodes_))]:
            if len(obj.successors(node)) > 1 and node not in obj.classifiers_:
                raise StructureError("classifiers", f"node {node} has several successors "
                                     "but no classifier")
        return obj


def _params(p: Any) -> dict[str, Any]:
    if not isinstance(p, Mapping):
        raise StructureError("params", "expected an object")
    out = {}
    for key, typ in (("split", bool), ("classifier", str), ("n_neighbors", int),
                     ("alpha", float), ("criteria", list)):
        v = p.get(key)
        if typ is float and isinstance(v, int) and not isinstance(v, bool):
            v = float(v)
        if not isinstance(v, typ) or (typ is int and isinstance(v, bool)):
            raise StructureError(f"params.{key}", f"expected a {typ.__name__}, got {v!r}")
        out[key] = v
    if not 0.0 < out["alpha"] < 1.0:
        raise StructureError("params.alpha", f"{out['alpha']} is not in (0, 1)")
    if out["n_neighbors"] < 1:
        raise StructureError("params.n_neighbors", "must be at least 1")
    if not set(out["criteria"]) <= set(CRITERIA):
        raise StructureError("params.criteria", f"{out['criteria']} not a subset of "
                             f"{CRITERIA}")
    out["criteria"] = tuple(out["criteria"])
    rs = p.get("random_state")
    if rs is not None and (isinstance(rs, bool) or not isinstance(rs, int)):
        raise StructureError("params.random_state", f"expected an integer or null, got {rs!r}")
    # absent in skills saved before it existed
    out["gripper_weight"] = check_gripper_weight(p.get("gripper_weight", 1.0),
                                                 "params.gripper_weight")
    out["random_state"] = rs
    return out


def _names(d: Mapping[str, Any], key: str) -> list[str] | None:
    v = d.get(key)
    if v is None:
        return None
    if not isinstance(v, list) or not all(isinstance(s, str) for s in v):
        raise StructureError(key, "expected a list of strings or null")
    return v


def _exemplars(seqs: Any) -> list[list[Exemplar]]:
    """Exemplar sequences from their dicts, all with observation features of one width."""
    if not isinstance(seqs, list) or not seqs:
        raise StructureError("exemplars", "expected a non-empty list of lists")
    out = []
    for i, s in enumerate(seqs):
        if not isinstance(s, list) or not s:
            raise StructureError(f"exemplars[{i}]", "expected a non-empty list")
        out.append([Exemplar.from_dict(e, f"exemplars[{i}][{k}]") for k, e in enumerate(s)])
    width = len(out[0][0].first_obs)
    for i, s in enumerate(out):
        for k, e in enumerate(s):
            if len(e.first_obs) != width:
                raise StructureError(f"exemplars[{i}][{k}].first_obs",
                                     f"has {len(e.first_obs)} features, expected {width}")
    return out


def shifted_goal(ex: Exemplar, frame_now: np.ndarray | None,
                 start: np.ndarray | None = None,
                 carried_now: np.ndarray | None = None, *,
                 axisymmetric: bool = False, at_end: bool = False) -> np.ndarray:
    """The exemplar's final pose carried along with its frame: ``F_now * F_end^-1 * pose[-1]``
    ``(7,)`` (Sec. IV-C); "torso"/"world", or ``frame_now`` None, give ``pose[-1]``.

    Frame "none" (no frame in which the segment's end points cluster) with the arm's current
    pose ``start`` given: the demonstrated displacement from the segment's start is repeated
    from ``start`` (position ``start + (x_end - x_0)``, rotation ``R_end R_0^-1 R_start``, world
    axes), so that a motion tied to nothing -- a pause, a wrist turn -- is made relative to
    where the arm is rather than towards where it once ended.

    An exemplar that carries an object (``ex.carried``), with the hand's pose ``start`` and the
    object's ``carried_now (7,)`` given, holds it as the hand holds it now: with ``G_0`` the
    grip (hand in object) at the exemplar's start and ``G`` the grip now, the goal above is
    followed by the grip's change, ``g * G_0^-1 G``, so that the object ends where and as it
    ended in the demonstration (the grip changing along the way as it did there). With the
    demonstrated grip this is the goal above; a leg re-grasped 8 cm further along it still ends
    with its screw in the hole.

    ``at_end``: ``G_0`` is the grip where the carry ends (``ex.carried_grip_end``, as the hand
    comes to rest), the goal ``g * G_end^-1 G``, so that the object ends where it ended in the
    demonstration with the grip ``G``, however the grip changed on the way. Right for a goal
    recomputed with the grip the hand has at every step up to the carry's end, as replay
    does; the default (the grip at the start) for a goal planned once, at the start. Replay
    re-aimed against the start's grip put the table leg's screw 12 mm beside the hole's axis,
    on its rim: the demonstrated leg had slid 3-4 mm and turned 1.1 degrees in the fingers on
    its way to the hole.

    ``axisymmetric`` (the task is indifferent to how the carried object is turned about its
    frame's z axis, a screw): it may end turned about that axis by any angle ``phi``, and the
    one is taken whose hand is turned least from the demonstrated one,
    ``g * G_0^-1 Rz(phi) G`` (:func:`symmetric_turn`). A leg re-grasped on its neighbouring
    face, a quarter turn about its axis from the demonstrated grip, would otherwise have the
    wrist turn a quarter turn too, beyond what the arm reaches with the leg upright over the
    hole."""
    if ex.frame == "none" and start is not None:
        start = np.asarray(start, dtype=float)
        d_rot = tf.as_rotation(ex.pose[-1]) * tf.as_rotation(ex.pose[0]).inv()
        q = (d_rot * tf.as_rotation(start)).as_quat(scalar_first=True)
        return np.r_[start[:3] + ex.pose[-1, :3] - ex.pose[0, :3], q]
    if not ex.shifted or frame_now is None:
        return np.array(ex.pose[-1], dtype=float)
    goal = tf.compose(np.asarray(frame_now, dtype=float), ex.goal_offset)
    if ex.carried and start is not None and carried_now is not None:
        grip = tf.relative(np.asarray(carried_now, dtype=float), np.asarray(start, dtype=float))
        grip0 = ex.carried_grip_end if at_end else ex.carried_grip
        if axisymmetric:
            turn = Rotation.from_euler("z", symmetric_turn(grip0, grip))
            grip = tf.compose(np.r_[0.0, 0.0, 0.0, turn.as_quat(scalar_first=True)], grip)
        goal = tf.compose(goal, tf.relative(grip0, grip))
    return goal


def symmetric_turn(grip0: np.ndarray, grip: np.ndarray) -> float:
    """The angle ``phi`` (rad) about the object's z axis that makes the hand's rotation
    ``G_0^-1 Rz(phi) G`` smallest, for grips ``G_0, G (7,)`` (hand in object): with
    ``M = R_G R_G0^T``, ``trace(R_G0^T Rz(phi) R_G) = (M_00 + M_11) cos phi + (M_01 - M_10) sin phi
    + M_22``, largest at ``phi = atan2(M_01 - M_10, M_00 + M_11)``."""
    m = tf.as_rotation(grip).as_matrix() @ tf.as_rotation(grip0).as_matrix().T
    return float(np.arctan2(m[0, 1] - m[1, 0], m[0, 0] + m[1, 1]))
