"""Learning a sequence-graph skill from demonstrations (Manschitz et al. 2020, Sec. 2-4).

1. Segment each entity (position/force, orientation/torque, hand) with the DND-HMM
   (:class:`lfdkit.segment.dnd_hmm.DNDHMM`), BIC choosing the number of primitives.
2. Turn each state into a primitive: its frame, its goal in that frame, per-axis force or
   position control, the force target (the DND's mean force) on force axes. The goal is where
   the state's segments ended in its frame (``goal_from="ends"``, the default) or the DND's
   mean (``goal_from="dnd"``, the paper's choice). On the simulated teacher, whose paths bend
   sideways by up to 12% of their length, the DND mean of a plain reach lay up to 10 cm from
   the goal while its segments converged onto it; the DND still chooses frames and control.
3. Build the :class:`~lfdkit.structure.sequence_graph.SequenceGraph` from the label sequences
   and train its transition classifiers. By default a node changes when the position or the
   hand primitive changes, and each node runs the orientation primitive active longest during
   its visits (``node_entities``): on the simulated teacher, orientation boundaries a few
   samples off the position ones split every node in three (box_stack: 32 nodes instead of
   12), each with too few samples to train its classifier.

The hand is a parallel-jaw gripper: a hand target below ``close_below`` of the widest opening
seen commands closing (the fingers stop on the object, under their force limit), otherwise
opening. Cylindrical frames: the goal is converted from ``(r, theta, h)`` to the frame's local
Cartesian axes; force targets there are taken along those axes.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from lfdkit.data.demonstration import Demonstration
from lfdkit.data.segment import Segment
from lfdkit.data.taskspace import project
from lfdkit.errors import LfdkitError
from lfdkit.primitives._common import SCHEMA_VERSION
from lfdkit.primitives.attractor import AttractorMP, axis_rates
from lfdkit.segment.baselines import EndpointHMM
from lfdkit.segment.dnd_hmm import DNDHMM
from lfdkit.segment.metrics import labels_from_segments
from lfdkit.segment.zvc import tare_wrench
from lfdkit.structure.sequence_graph import SequenceGraph
from lfdkit.structure.skill import Skill

__all__ = ["ENTITIES", "attractor_gains", "learn_sequence_graph", "primitives_from_segments"]

ENTITIES = ("position", "orientation", "hand")


def learn_sequence_graph(demos: Sequence[Demonstration], *, task: str | None = None,
                         arm: str | None = None, frames: Sequence[str] | None = None,
                         k_range: tuple[int, int] = (1, 15), n_states: dict[str, int] | None
                         = None, n_restarts: int = 3, classifier: str = "knn",
                         attractor_alpha: float = 6.0, orientation_rate: float = 3.0,
                         axis_gains: bool = True, max_axis_ratio: float = 4.0,
                         close_below: float = 0.9, goal_from: str = "ends",
                         node_entities: Sequence[str] | None = ("position", "hand"),
                         random_state: int = 0, method: str = "dnd",
                         progress: Any = None,
                         segments: dict[str, Sequence[Sequence[Segment]]] | None = None
                         ) -> Skill:
    """Learn a :class:`~lfdkit.structure.skill.Skill` of kind "sequence_graph" (see module).

    ``method`` "dnd" segments with the DND-HMM; "endpoint" with the paper's Fig. 10 baseline
    (:class:`~lfdkit.segment.baselines.EndpointHMM`: the same HMM with Gaussians on segment end
    points). ``progress(entity, hmm, segmentation)`` is called after each entity is segmented.
    ``segments`` (entity -> per demo, segments covering it with label and frame) replaces the
    DND-HMM for the entities it names: each label becomes a primitive in its segments' frame,
    with the goal where they ended (:func:`primitives_from_segments`); a baseline segmenter's
    or a hand annotation's skill is learned this way.

    With ``axis_gains`` (beyond the paper), each position primitive's attractor gets a gain per
    axis of its frame (:func:`attractor_gains`): ``attractor_alpha`` sets the pace of its
    slowest axis, the demonstrations the others' relative to it, so that a box the teacher
    lifted before carrying it over is lifted first by the robot too.
    """
    demos = list(demos)
    if not demos:
        raise LfdkitError("learn: no demonstrations")
    hmm_types = {"dnd": DNDHMM, "endpoint": EndpointHMM}
    if method not in hmm_types:
        raise LfdkitError(f"learn: unknown method {method!r}; use one of {sorted(hmm_types)}")
    arm = arm or demos[0].arms[0]
    frames = list(frames or demos[0].frame_names())
    task = task or demos[0].task or "unknown"
    labels = [dict() for _ in demos]
    prims: dict[str, dict[str, dict]] = {}
    goals: dict[str, dict[str, np.ndarray]] = {"position": {}}
    info: dict[str, Any] = {}
    max_open = max(float(d.channel(f"gripper/{arm}").max()) for d in demos
                   if f"gripper/{arm}" in d.channels) if any(
        f"gripper/{arm}" in d.channels for d in demos) else 1.0
    for entity in ENTITIES:
        if entity == "hand" and f"gripper/{arm}" not in demos[0].channels:
            for lab, d in zip(labels, demos, strict=True):
                lab[entity] = np.full(len(d), "hand_open")
            prims[entity] = {"hand_open": {"type": "hand", "frame": "world", "opening": 1.0}}
            continue
        if segments is not None and entity in segments:
            segs = [list(x) for x in segments[entity]]
            for lab, d, sg in zip(labels, demos, segs, strict=True):
                lab[entity] = labels_from_segments(sg, len(d)).astype(str)
            prims[entity], goal = primitives_from_segments(
                demos, segs, entity, arm, attractor_alpha=attractor_alpha,
                orientation_rate=orientation_rate, close_below=close_below, max_open=max_open)
            if entity == "position":
                goals["position"].update(goal)
                if axis_gains:
                    _set_axis_gains(prims[entity], demos, segs, arm, attractor_alpha,
                                    max_axis_ratio)
            info[entity] = {"entity": entity, "given": True,
                            "mps": [{"label": k, **{a: b for a, b in v.items()
                                                    if a in ("frame",)}}
                                    for k, v in prims[entity].items()]}
            continue
        fixed = (n_states or {}).get(entity)
        hmm = hmm_types[method](entity=entity, arm=arm, frames=frames, n_restarts=n_restarts,
                                k_range=k_range, n_states=fixed if fixed else "auto",
                                random_state=random_state)
        seg = hmm.fit_segment(demos)
        if progress is not None:
            progress(entity, hmm, seg)
        info[entity] = hmm.info()
        for lab, d, segs in zip(labels, demos, seg.segments, strict=True):
            # the HMM's segments cover every sample
            lab[entity] = labels_from_segments(segs, len(d)).astype(str)
        prims[entity] = {}
        for mp in hmm.mps_:
            target = np.asarray(mp["target"], dtype=float)
            fname = mp["frame"]
            if entity == "position":
                goal = (np.asarray(mp["end_mean"], float)[:3] if goal_from == "ends"
                        else target[:3].copy())
                goals["position"][mp["label"]] = goal.copy()  # in the features' coordinates
                if demos[0].frame(fname).cylindrical:
                    r, th, h = goal
                    goal = np.array([r * np.cos(th), r * np.sin(th), h])
                modes = tuple(mp["control"])
                force = np.where(np.array(modes) == "force",
                                 np.asarray(mp.get("force_target", target[3:6]), float), 0.0)
                att = {"type": "AttractorMP", "version": SCHEMA_VERSION,
                       "params": {"alpha": attractor_alpha, "beta": None, "frame": None,
                                  "modes": list(modes)},
                       "goal": goal, "force_target": force, "modes_": list(modes),
                       "duration": 1.0}
                AttractorMP.from_dict(att)  # validates
                prims[entity][mp["label"]] = {"type": "position", "frame": fname,
                                              "attractor": att}
            elif entity == "orientation":
                key = "end_quat" if goal_from == "ends" else "goal_quat"
                prims[entity][mp["label"]] = {"type": "orientation", "frame": fname,
                                              "goal": list(mp[key]),
                                              "rate": orientation_rate}
            else:
                opening = 0.0 if target[0] < close_below * max_open else 1.0
                prims[entity][mp["label"]] = {"type": "hand", "frame": "world",
                                              "opening": opening}
        if entity == "position" and axis_gains:
            _set_axis_gains(prims[entity], demos, seg.segments, arm, attractor_alpha,
                            max_axis_ratio)
    graph = SequenceGraph(entities=ENTITIES, node_entities=node_entities,
                          classifier=classifier, random_state=random_state)
    mp_frames = {e: {lab: d["frame"] for lab, d in m.items()} for e, m in prims.items()}
    force_mps = [lab for lab, d in prims.get("position", {}).items()
                 if "force" in d["attractor"]["modes_"]]
    graph.fit(demos, labels, frames, arm, mp_frames, goals, force_primitives=force_mps)
    frame_objs = [demos[0].frame(f) for f in frames]
    meta = {"method": method, "demos": len(demos),
            "demo_seeds": [d.meta.get("seed") for d in demos],
            "max_demo_seconds": max(d.duration for d in demos), "segmentation": info}
    skill = Skill("sequence_graph", task, arm, frame_objs, prims, graph.to_dict(), meta)
    skill.check()
    return skill


def attractor_gains(times: Sequence[np.ndarray], positions: Sequence[np.ndarray],
                    segments: Sequence[Sequence[Segment]], label: str, *, alpha: float = 6.0,
                    max_ratio: float = 4.0, min_travel: float = 0.02) -> list[float] | None:
    """Per-axis gains ``alpha_i`` for the position primitive ``label``: each axis's pace on the
    label's segments (:func:`~lfdkit.primitives.attractor.axis_rates`) relative to the slowest
    axis's, times ``alpha``, capped at ``max_ratio * alpha``. Per demo, ``times (T,)`` and the
    hand's ``positions (T, 3)`` in the primitive's frame (cylindrical ones as
    ``(r, theta, h)``). An axis no segment travels ``min_travel`` m on keeps ``alpha``. None
    when no axis travels that far."""
    runs = [(t[s.start:s.end], x[s.start:s.end])
            for t, x, segs in zip(times, positions, segments, strict=True)
            for s in segs if str(s.label) == label and s.end - s.start >= 3]
    if not runs:
        return None
    rates = axis_rates(runs, min_travel=min_travel)
    if not np.any(np.isfinite(rates)):
        return None
    ratio = np.clip(np.where(np.isfinite(rates), rates / np.nanmin(rates), 1.0), 1.0, max_ratio)
    return [float(alpha * r) for r in ratio]


def _set_axis_gains(prims: dict[str, dict], demos, segments, arm: str, alpha: float,
                    max_ratio: float) -> None:
    """Give each position primitive of ``prims`` its :func:`attractor_gains`, in place (each
    demo projected once, into every frame the primitives use)."""
    frames = sorted({p["frame"] for p in prims.values()})
    spaces = [project(d, frames).position[arm] for d in demos]
    times = [d.t for d in demos]
    for lab, p in prims.items():
        gains = attractor_gains(times, [ts[p["frame"]] for ts in spaces], segments, lab,
                                alpha=alpha, max_ratio=max_ratio)
        if gains is not None:
            p["attractor"]["params"]["alpha"] = gains
            AttractorMP.from_dict(p["attractor"])  # validates


def primitives_from_segments(demos: Sequence[Demonstration], segments: Sequence[Sequence[Segment]],
                             entity: str, arm: str, *, attractor_alpha: float = 6.0,
                             orientation_rate: float = 3.0, close_below: float = 0.9,
                             max_open: float = 1.0
                             ) -> tuple[dict[str, dict], dict[str, np.ndarray]]:
    """One primitive per label of ``segments`` (per demo, segments with ``label`` and
    ``frame``): the goal is the mean of where its segments ended in its frame (position in
    the frame's coordinates, cylindrical ones as ``(r, theta, h)``; orientation the chordal
    mean of the end rotations; the hand its mean end opening); force-controlled axes (from
    the segments' ``control``, by majority) take the mean force over the segments' last
    half as their target. Returns the primitives and the position goals in the features'
    coordinates (for the sequence graph)."""
    ends: dict[str, list] = {}
    frames: dict[str, list[str]] = {}
    forces: dict[str, list] = {}
    controls: dict[str, list] = {}
    for d, segs in zip(demos, segments, strict=True):
        names = sorted({s.frame or "world" for s in segs})
        ts = project(tare_wrench(d), names) if entity != "hand" else None
        for s in segs:
            lab, f = str(s.label), s.frame or "world"
            frames.setdefault(lab, []).append(f)
            controls.setdefault(lab, []).append(tuple(s.control or ("position",) * 3))
            e = s.end - 1
            if entity == "hand":
                ends.setdefault(lab, []).append(d.channel(f"gripper/{arm}")[e])
            elif entity == "orientation":
                ends.setdefault(lab, []).append(ts.orientation[arm][f][e])
            else:
                ends.setdefault(lab, []).append(ts.position[arm][f][e])
                w = ts.wrench.get(arm, {}).get(f)
                half = (s.start + s.end) // 2
                forces.setdefault(lab, []).append(np.zeros(3) if w is None
                                                  else w[half:s.end, :3].mean(axis=0))
    prims: dict[str, dict] = {}
    goals: dict[str, np.ndarray] = {}
    for lab, fs in frames.items():
        # the frame most of the label's segments name (a label is one primitive)
        fname = Counter(fs).most_common(1)[0][0]
        keep = [i for i, f in enumerate(fs) if f == fname]
        if entity == "hand":
            opening = float(np.mean([ends[lab][i] for i in keep]))
            prims[lab] = {"type": "hand", "frame": "world",
                          "opening": 0.0 if opening < close_below * max_open else 1.0}
        elif entity == "orientation":
            q = Rotation.from_quat(np.stack([ends[lab][i] for i in keep]),
                                   scalar_first=True).mean().as_quat(scalar_first=True)
            prims[lab] = {"type": "orientation", "frame": fname, "goal": list(map(float, q)),
                          "rate": orientation_rate}
        else:
            goal = np.mean([ends[lab][i] for i in keep], axis=0)
            goals[lab] = goal.copy()
            if demos[0].frame(fname).cylindrical:
                r, th, h = goal
                goal = np.array([r * np.cos(th), r * np.sin(th), h])
            ctl = Counter(controls[lab][i] for i in keep).most_common(1)[0][0]
            force = np.mean([forces[lab][i] for i in keep], axis=0)
            force = np.where(np.array(ctl) == "force", force, 0.0)
            att = {"type": "AttractorMP", "version": SCHEMA_VERSION,
                   "params": {"alpha": attractor_alpha, "beta": None, "frame": None,
                              "modes": list(ctl)},
                   "goal": goal, "force_target": force, "modes_": list(ctl), "duration": 1.0}
            AttractorMP.from_dict(att)  # validates
            prims[lab] = {"type": "position", "frame": fname, "attractor": att}
    return prims, goals
