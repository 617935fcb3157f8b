"""Segmentation per arm with breaks at arm switches (Niekum et al. 2013, Sec. IV-A, V-A).

A bimanual demonstration records which arm is active as ``arm_switch`` events (the event's
``arm`` is the arm that becomes active). The demo is cut at every switch into *chunks*; each
chunk belongs to its active arm; chunks are cut again where the active arm's fingers start to
open or close (contact changes, :func:`gripper_cuts`). The chunks of one arm are segmented
together by one inner segmenter (BP-AR-HMM by default) on that arm's own channels
(``ee_pose/<arm>``, ``gripper/<arm>``), so each arm has its own library of motion categories,
and no segment spans an arm switch. A segment's label is ``"<arm>:<mode>"``. Each arm's labels
then get a coordinate frame by :func:`lfdkit.segment.frames.assign_frames` (the frame in which
the segments' end points cluster; ``"none"`` when none is tight).

Two documented post-processing steps make the motion categories consistent across demos (the AR
modes see *phases* of a motion, and whether a pause or the last phase is a mode of its own varies
from demo to demo; on the simulated table leg the final 2-3 cm of the insertion descent were
sometimes their own segment, sometimes part of the one before, and the replay of the split
version jams the screw on the hole's rim):

- *rests* (``rest_path``, ``rest_grip``): a segment during which the active arm's hand stays
  within 2 cm and 0.05 rad of its pose at the segment's start and its fingers' opening within
  0.2 of theirs is the rest after the motion before it, not a motion of its own, and joins that
  segment (the first of a chunk joins the next one), as :mod:`lfdkit.segment.zvc` treats rests;
- *one motion per object* (``join_same_object``, after frame assignment): consecutive segments
  of one chunk (no arm switch, no gripper change between them) whose categories' frames lie on
  the same object (a frame's parent body: ``hole`` and ``tabletop`` are both the tabletop; not
  the world, the torso or ``"none"``) are one motion relative to that object - a primitive
  whose goal is expressed in that object's frame - and are joined under the first one's label;
  frames are then assigned again, repeated until nothing joins. Segments in different frames of
  different objects, or of no object, stay apart.

An AR mode describes how the hand moves, not where to: one mode may serve several purposes
(a slow vertical motion lowers the hand onto the leg, and later onto the tabletop), and then
its end points cluster in no one frame and the label's frame is ``"none"``. Niekum et al.'s
semantic splitting criterion (a) compares the frames of a node's *exemplars*, so frames belong
to segments: each segment of such a label gets the frame in which most of the label's other
segments end near it (:func:`refine_frames`, ``refine_frames``); a carry no segment of its
own label supports (a correction's, seen once) gets the frame in which other labels' carries of
the same object end where it ends; ``"none"`` when none does.
Without it, re-segmenting demos plus corrections (where one mode took over an approach, a hold
and a retreat) replayed the approach to the leg as a displacement from wherever the hand was.

The arm active before the first switch is the arm of a switch at the demo's first instant if
there is one, else ``meta["initial_arm"]``, else (two arms) the arm the first switch is *not*
to, else the demo's only arm.

>>> from lfdkit.segment.arms import active_chunks
>>> from lfdkit.data.synthetic import pick_and_place
>>> d = pick_and_place(0)
>>> [(a, s, e == len(d)) for a, s, e in active_chunks(d)]
[('right', 0, True)]
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from lfdkit.data import transforms as tf
from lfdkit.data.demonstration import Demonstration
from lfdkit.data.segment import Segment
from lfdkit.data.taskspace import project
from lfdkit.errors import LfdkitError
from lfdkit.segment.base import Segmentation, Segmenter, get_segmenter, register_segmenter
from lfdkit.segment.frames import (
    assign_frames,
    attached_frames,
    carried_object,
    end_point,
    endpoint_spread,
)

__all__ = ["PerArmSegmenter", "active_chunks", "downsample", "gripper_cuts",
           "join_same_object", "refine_frames"]

ARM_SWITCH = "arm_switch"


def active_chunks(demo: Demonstration) -> list[tuple[str, int, int]]:
    """``(arm, start, end)`` sample ranges of ``demo`` between arm switches, in order.

    Empty chunks (two switches within one sample) are dropped; consecutive chunks of the same arm
    stay separate (a switch is a forced segment break).
    """
    arms = demo.arms
    if not arms:
        raise LfdkitError(f"demo {demo.name!r}: no ee_pose/<arm> channel")
    switches = sorted((e for e in demo.events if e.kind == ARM_SWITCH), key=lambda e: e.time)
    for i, e in enumerate(switches):
        if e.arm not in arms:
            raise LfdkitError(f"demo {demo.name!r}: event {i} ({ARM_SWITCH} at t={e.time:g}) "
                              f"names arm {e.arm!r}; the demo has {arms}")
    dt = float(np.median(np.diff(demo.t))) if len(demo) > 1 else 0.0
    if switches and switches[0].time <= demo.t[0] + 0.5 * dt:
        current = switches[0].arm
    elif demo.meta.get("initial_arm") in arms:
        current = demo.meta["initial_arm"]
    elif switches and len(arms) == 2:
        current = next(a for a in arms if a != switches[0].arm)
    else:
        current = arms[0]
    cuts: list[tuple[int, str]] = []
    for e in switches:
        i = int(np.searchsorted(demo.t, e.time - 0.5 * dt))
        cuts.append((min(max(i, 0), len(demo)), str(e.arm)))
    out: list[tuple[str, int, int]] = []
    start = 0
    for i, arm in cuts:
        if i > start:
            out.append((current, start, i))
            start = i
        current = arm
    if len(demo) > start:
        out.append((current, start, len(demo)))
    return out


def gripper_cuts(demo: Demonstration, arm: str, start: int, end: int, *,
                 rate: float = 0.5, min_gap: float = 0.2, min_change: float = 0.2) -> list[int]:
    """Sample indices in ``[start, end)`` where ``arm``'s fingers start to open or close (the
    opening changes faster than ``rate`` per second after being still, and moves at least
    ``min_change`` from where it was before it is still again), at least ``min_gap`` seconds from
    the range's ends and from each other: contact changes as forced breaks, as Manschitz et al.
    (2020) cut at contact changes. ``min_change`` keeps out the fingers' jitter (open fingers
    brushing the table bounce by 0.05-0.07 of their opening when the arm is at full stretch:
    a robot's reach for a leg out of range was cut into nine pieces)."""
    key = f"gripper/{arm}"
    if key not in demo.channels or end - start < 3:
        return []
    g = demo.channels[key][start:end, 0]
    t = demo.t[start:end]
    speed = np.r_[0.0, np.abs(np.diff(g)) / np.maximum(np.diff(t), 1e-9)]
    moving = speed > rate                  # moving[i]: sample i differs from sample i - 1
    onsets = np.flatnonzero(moving[1:] & ~moving[:-1]) + 1
    out: list[int] = []
    for i in onsets:
        if t[i] - t[0] < min_gap or t[-1] - t[i] < min_gap:
            continue
        run_end = i + int(np.argmin(moving[i:])) if not moving[i:].all() else len(g)
        if float(np.max(np.abs(g[i - 1:run_end] - g[i - 1]))) < min_change:
            continue
        if out and t[i] - demo.t[out[-1]] < min_gap:
            continue
        out.append(start + int(i))
    return out


def downsample(demo: Demonstration, every: int) -> Demonstration:
    """Every ``every``-th sample of ``demo`` (channels and times only; for segmenting)."""
    if every <= 1:
        return demo
    return Demonstration(t=demo.t[::every].copy(),
                         channels={k: v[::every].copy() for k, v in demo.channels.items()},
                         events=[], annotations={}, frames=dict(demo.frames),
                         meta=dict(demo.meta), name=demo.name)


def _still(demo: Demonstration, s: Segment, path: tuple[float, float], grip: float) -> bool:
    """Whether ``s``'s arm rests during it: its hand stays within ``path = (m, rad)`` of its pose
    at the segment's start and its fingers' opening within ``grip`` of theirs."""
    ee = demo.ee_pose(s.arm)[s.start:s.end]
    if len(ee) < 2:
        return True
    lin = float(np.max(np.linalg.norm(ee[:, :3] - ee[0, :3], axis=1)))
    rot = tf.as_rotation(ee[:, 3:])
    ang = float(np.max((rot[0].inv() * rot).magnitude()))
    key = f"gripper/{s.arm}"
    g = demo.channels[key][s.start:s.end, 0] if key in demo.channels else np.zeros(len(ee))
    return lin < path[0] and ang < path[1] and float(np.max(np.abs(g - g[0]))) < grip


def _merge_still(demo: Demonstration, segs: list[Segment], path: tuple[float, float],
                 grip: float) -> list[Segment]:
    """Segments (of one chunk) during which the arm rests (:func:`_still`) join the segment
    before them (the first one the segment after it): a rest is the end of the motion before
    it, not a motion of its own (as :mod:`lfdkit.segment.zvc` treats rests)."""
    if len(segs) < 2:
        return segs
    still = [_still(demo, s, path, grip) for s in segs]
    if all(still):
        return segs
    out: list[Segment] = []
    pending_start: int | None = None
    for s, st in zip(segs, still, strict=True):
        if st and out:
            p = out[-1]
            out[-1] = Segment(**{**p.__dict__, "end": s.end})
        elif st:
            pending_start = s.start if pending_start is None else pending_start
        else:
            if pending_start is not None:
                s = Segment(**{**s.__dict__, "start": pending_start})
                pending_start = None
            if out and out[-1].label == s.label:
                out[-1] = Segment(**{**out[-1].__dict__, "end": s.end})
            else:
                out.append(s)
    return out


def _object_of(demo: Demonstration, frame: str | None) -> str | None:
    """The body a frame is attached to (``"hole"`` -> ``"tabletop"``), or None for ``"none"``,
    the world and the frames that never move (``"torso"``)."""
    if not frame or frame == "none" or frame not in demo.frame_names():
        return None
    f = demo.frame(frame)
    return None if f.kind == "world" or f.parent is None else str(f.parent)


def join_same_object(demo: Demonstration, segs: Sequence[Segment], starts: set[int],
                     frames: dict[str, str]) -> list[Segment]:
    """``segs`` with each segment that continues a motion relative to the same object joined to
    the segment before it (module docstring): both of one arm, the second not starting a chunk
    (``starts``: no arm switch or gripper change between them), and their labels' ``frames`` on
    one object (a label whose frame is ``"none"``: the segment's own frame, from
    :func:`refine_frames`). The joined segment keeps the first one's label; frames are to be
    assigned again."""
    def frame_of(x: Segment) -> str | None:
        f = frames.get(str(x.label))
        return x.frame if f in (None, "none") else f

    out: list[Segment] = []
    prev: str | None = None
    for x in segs:
        f = frame_of(x)
        x = Segment(**{**x.__dict__, "frame": None, "confidence": None})
        if out and x.start not in starts and x.arm == out[-1].arm:
            a = _object_of(demo, prev)
            if a is not None and a == _object_of(demo, f):
                out[-1] = Segment(**{**out[-1].__dict__, "end": x.end})
                continue
        out.append(x)
        prev = f
    return out


def refine_frames(demos: Sequence[Demonstration], seg: Segmentation, arm: str,
                  frames: Sequence[str], *, radius: float = 0.05, attached_tol: float = 0.01,
                  attached_motion: float = 0.005, other_labels: bool = True) -> Segmentation:
    """Frames per segment for the labels whose end points cluster in no frame (module
    docstring): each of their segments gets the frame in which the most of the label's other
    segments end within ``radius`` of its end point (ties: the tighter such cluster by
    :func:`~lfdkit.segment.frames.endpoint_spread`, then the order of ``frames``), skipping
    frames it carries along (:mod:`lfdkit.segment.frames`; a segment that carries an object
    ends where the object ends, :func:`~lfdkit.segment.frames.end_point`). With
    ``other_labels``, a segment that carries an object and that no segment of its own label
    supports gets the frame ``f`` in which the most segments of the arm's *other* labels that
    carry the same object and whose frame is ``f`` (after the first pass) end within
    ``radius`` of it (ties as above): a carry seen once - a correction's insertion after a
    re-grasp, cut into a category of its own - that puts the leg where the demos' insertions
    put it relative to the hole is a motion relative to the hole (beyond Niekum et al., who
    assign frames per category; replayed as a displacement, the re-grasped leg missed the hole
    by 3 cm). A motion of the empty hand keeps to its own label's support: with seed 0's
    corrections, framing their pull-ins and re-grasps by where other categories' approaches
    end lost 4 of 20 far layouts. ``"none"`` when no other segment ends near it in any frame.
    ``seg`` holds ``arm``'s segments with frames assigned per label (``info["frames"]``); other
    labels' segments are kept."""
    loose = {lab for lab, f in seg.info.get("frames", {}).items() if f == "none"}
    where = [(i, k) for i, segs in enumerate(seg.segments) for k, s in enumerate(segs)
             if str(s.label) in loose]
    if not where:
        return seg
    ends: dict[tuple[int, int], dict[str, np.ndarray]] = {}
    carried: dict[tuple[int, int], set[str]] = {}
    objs: dict[tuple[int, int], str | None] = {}
    rows = sorted({i for i, _ in where}) if not other_labels else range(len(seg.segments))
    for i in rows:
        ts = project(demos[i], list(frames))
        for k, s in enumerate(seg.segments[i]):
            if str(s.label) in loose or other_labels:
                carried[(i, k)] = attached_frames(demos[i], ts, arm, frames, s,
                                                  attached_tol, attached_motion)
                obj = objs[(i, k)] = carried_object(demos[i], s, carried[(i, k)])
                ends[(i, k)] = {f: end_point(demos[i], ts, arm, f, s, obj) for f in frames}

    out = [list(segs) for segs in seg.segments]

    def same_label(me: tuple[int, int], key: tuple[int, int], f: str) -> bool:
        return str(seg.segments[key[0]][key[1]].label) == str(seg.segments[me[0]][me[1]].label)

    def other_carry(me: tuple[int, int], key: tuple[int, int], f: str) -> bool:
        """Another label's segment that carries the same object and has frame ``f``."""
        return (not same_label(me, key, f) and objs[key] == objs[me]
                and out[key[0]][key[1]].frame == f)

    def support(me: tuple[int, int], peer, least: int) -> str:
        """The frame in which the most ``peer`` segments (at least ``least``, ``me``
        included when it is one) end within ``radius`` of ``me``'s end; "none" if none."""
        best: tuple[int, float, int] | None = None
        choice = "none"
        for order, f in enumerate(frames):
            if f in carried[me]:
                continue
            near = [ends[key][f] for key in ends
                    if f not in carried[key] and peer(me, key, f)
                    and float(np.linalg.norm(ends[key][f] - ends[me][f])) <= radius]
            if len(near) < least:
                continue
            rank = (-len(near), endpoint_spread(np.array(near)), order)
            if best is None or rank < best:
                best, choice = rank, f
        return choice

    for i, k in where:
        out[i][k] = Segment(**{**out[i][k].__dict__, "frame": support((i, k), same_label, 2),
                               "confidence": 0.0})
    if other_labels:            # against the frames the first pass gave
        lone = {(i, k): support((i, k), other_carry, 1) for i, k in where
                if out[i][k].frame == "none" and objs[(i, k)] is not None}
        for (i, k), choice in lone.items():
            out[i][k] = Segment(**{**out[i][k].__dict__, "frame": choice})
    return Segmentation(seg.method, list(seg.demos), out, dict(seg.info))


def _merge_short(segs: list[Segment], min_len: int) -> list[Segment]:
    """Absorb segments shorter than ``min_len`` samples into their predecessor (the first one
    into its successor); segments of one label that become adjacent are joined."""
    out: list[Segment] = []
    for s in segs:
        if out and (s.length < min_len or s.label == out[-1].label):
            p = out[-1]
            out[-1] = Segment(**{**p.__dict__, "end": s.end})
        else:
            out.append(s)
    if len(out) > 1 and out[0].length < min_len:
        first, second = out[0], out[1]
        out[:2] = [Segment(**{**second.__dict__, "start": first.start})]
    return out


@register_segmenter("per-arm")
class PerArmSegmenter(Segmenter):
    """One inner segmenter per arm on the chunks between arm switches (module docstring).

    Parameters
    ----------
    method : name of the inner segmenter (:func:`lfdkit.segment.base.get_segmenter`).
    params : its parameters (``channels`` is set per arm unless given; ``random_state`` is
        set from ``random_state`` unless given).
    every : segment every ``every``-th sample (the result is mapped back to full rate).
    min_seconds : shortest segment kept; shorter ones join their neighbour.
    frames : candidate frames for frame assignment (default: every frame all demos have).
    frame_threshold : spread (m) above which a label's frame is ``"none"``.
    gripper_breaks : also break where the active arm's fingers start to open or close
        (:func:`gripper_cuts`).
    rest_path : ``(m, rad)``: a segment whose hand stays this close to its start pose (and
        fingers within ``rest_grip``) is a rest and joins its predecessor (module docstring);
        None keeps rests.
    rest_grip : the finger-opening change below which a segment is a rest.
    join_same_object : join consecutive segments of one chunk whose frames lie on one object
        (module docstring, :func:`join_same_object`).
    refine_frames : give the segments of labels without a frame frames of their own
        (module docstring, :func:`refine_frames`).
    random_state : seed (one child seed per arm).

    Attributes
    ----------
    segmenters_ : arm -> the fitted inner segmenter.  arms_ : the arms seen active.
    segmentation_ : the training demos' :class:`Segmentation` (labels ``"<arm>:<mode>"``, frames
        assigned).
    """

    name = "per-arm"

    def __init__(self, *, method: str = "bparhmm", params: dict[str, Any] | None = None,
                 every: int = 5, min_seconds: float = 0.3,
                 frames: Sequence[str] | None = None, frame_threshold: float = 0.05,
                 gripper_breaks: bool = True, rest_path: tuple[float, float] | None = (0.02, 0.05),
                 rest_grip: float = 0.2, join_same_object: bool = True,
                 refine_frames: bool = True, random_state: int | None = None) -> None:
        self.method = method
        self.params = params
        self.every = every
        self.min_seconds = min_seconds
        self.frames = frames
        self.frame_threshold = frame_threshold
        self.gripper_breaks = gripper_breaks
        self.rest_path = rest_path
        self.rest_grip = rest_grip
        self.join_same_object = join_same_object
        self.refine_frames = refine_frames
        self.random_state = random_state

    def _inner(self, arm: str, seed: np.random.SeedSequence) -> Segmenter:
        p = dict(self.params or {})
        p.setdefault("channels", [f"ee_pose/{arm}", f"gripper/{arm}"])
        if "random_state" not in p:
            p["random_state"] = int(seed.generate_state(1)[0])
        return get_segmenter(self.method, **p)

    def _chunk_segments(self, demo: Demonstration, chunks: list[tuple[str, int, int]],
                        labels: list[list[Segment]]) -> list[Segment]:
        """The inner segmenters' segments of each chunk (at every ``every``-th sample), mapped
        back onto ``demo``'s samples, labelled ``"<arm>:<mode>"``, short ones merged."""
        min_len = 1
        if len(demo) > 1:
            min_len = max(1, round(self.min_seconds / float(np.median(np.diff(demo.t)))))
        out: list[Segment] = []
        for (arm, start, end), segs in zip(chunks, labels, strict=True):
            mapped = []
            for s in segs:
                a, b = start + s.start * self.every, min(end, start + s.end * self.every)
                if b > a:
                    mapped.append(Segment(a, b, f"{arm}:{s.label}", arm=arm))
            if mapped:
                mapped[0] = Segment(**{**mapped[0].__dict__, "start": start})
                mapped[-1] = Segment(**{**mapped[-1].__dict__, "end": end})
            if self.rest_path is not None:
                mapped = _merge_still(demo, mapped, tuple(self.rest_path), self.rest_grip)
            out.extend(_merge_short(mapped, min_len))
        if out and out[-1].end != len(demo):
            raise LfdkitError("internal: per-arm segments do not cover the demo")
        return out

    def _chunks(self, demo: Demonstration) -> list[tuple[str, int, int]]:
        """Arm-switch chunks, cut further where the active arm's fingers start to move."""
        out = []
        for arm, a, b in active_chunks(demo):
            cuts = gripper_cuts(demo, arm, a, b) if self.gripper_breaks else []
            edges = [a, *cuts, b]
            out += [(arm, x, y) for x, y in zip(edges[:-1], edges[1:], strict=True) if y > x]
        return out

    def fit(self, demos: Sequence[Demonstration]) -> PerArmSegmenter:
        demos = list(demos)
        if not demos:
            raise LfdkitError("per-arm segmentation needs at least one demo")
        per_arm: dict[str, list[tuple[int, int, int]]] = {}
        plan = []
        for i, d in enumerate(demos):
            chunks = self._chunks(d)
            plan.append(chunks)
            for arm, s, e in chunks:
                per_arm.setdefault(arm, []).append((i, s, e))
        self.arms_ = sorted(per_arm)
        seeds = np.random.SeedSequence(self.random_state).spawn(len(self.arms_))
        self.segmenters_: dict[str, Segmenter] = {}
        chunk_labels: dict[tuple[int, int], list[Segment]] = {}
        for arm, seed in zip(self.arms_, seeds, strict=True):
            parts = [downsample(demos[i].slice(s, e), self.every) for i, s, e in per_arm[arm]]
            inner = self._inner(arm, seed)
            seg = inner.fit_segment(parts)
            self.segmenters_[arm] = inner
            for (i, s, _), segs in zip(per_arm[arm], seg.segments, strict=True):
                chunk_labels[(i, s)] = list(segs)
        segments = []
        for i, (d, chunks) in enumerate(zip(demos, plan, strict=True)):
            segments.append(self._chunk_segments(
                d, chunks, [chunk_labels[(i, s)] for _, s, _ in chunks]))
        seg = Segmentation(self.name, [d.name or f"demo_{i}" for i, d in enumerate(demos)],
                           segments,
                           {"arms": self.arms_, "method": self.method})
        seg = self._assign(demos, seg)
        while self.join_same_object:
            rows = [join_same_object(d, segs, {s for _, s, _ in chunks}, seg.info["frames"])
                    for d, segs, chunks in zip(demos, seg.segments, plan, strict=True)]
            if sum(map(len, rows)) == sum(map(len, seg.segments)):
                break
            info = {k: v for k, v in seg.info.items() if k not in ("frames", "frame_spread")}
            seg = self._assign(demos, Segmentation(seg.method, list(seg.demos), rows, info))
        self.segmentation_ = seg
        return self

    def _candidates(self, demos: Sequence[Demonstration]) -> list[str]:
        """The candidate frames: ``frames``, else every frame all demos have."""
        if self.frames is not None:
            return list(self.frames)
        common = set(demos[0].frame_names())
        for d in demos[1:]:
            common &= set(d.frame_names())
        return [f for f in demos[0].frame_names() if f in common]

    def _assign(self, demos: list[Demonstration], seg: Segmentation) -> Segmentation:
        """Frames per arm: each arm's labels from that arm's end points."""
        frames: dict[str, str] = {}
        final = [list(s) for s in seg.segments]
        for arm in sorted({s.arm for segs in seg.segments for s in segs}):
            idx = [[j for j, s in enumerate(segs) if s.arm == arm] for segs in seg.segments]
            keep = [(i, d) for i, d in enumerate(demos) if idx[i]]
            sub = Segmentation(seg.method, [seg.demos[i] for i, _ in keep],
                               [[seg.segments[i][j] for j in idx[i]] for i, _ in keep])
            kept = [d for _, d in keep]
            out = assign_frames(kept, sub, arm=arm, frames=self.frames,
                                threshold=self.frame_threshold)
            if self.refine_frames:
                out = refine_frames(kept, out, arm, self._candidates(kept),
                                    radius=self.frame_threshold)
            frames.update(out.info["frames"])
            for (i, _), segs in zip(keep, out.segments, strict=True):
                for j, s in zip(idx[i], segs, strict=True):
                    final[i][j] = s
        info = dict(seg.info)
        info["frames"] = frames
        return Segmentation(seg.method, list(seg.demos), final, info)

    def segment(self, demo: Demonstration) -> list[Segment]:
        """Segments of a demo: the training result if it was one, else the inner segmenters'
        labels of its chunks (frames from the training labels)."""
        seg = getattr(self, "segmentation_", None)
        if seg is None:
            raise LfdkitError("per-arm segmenter: call fit first")
        if demo.name in seg.demos and len(seg[demo.name]) and seg[demo.name][-1].end == len(demo):
            return list(seg[demo.name])
        chunks = self._chunks(demo)
        labels = []
        for arm, s, e in chunks:
            if arm not in self.segmenters_:
                raise LfdkitError(f"demo {demo.name!r}: arm {arm!r} was never active in "
                                  "training")
            labels.append(self.segmenters_[arm].segment(downsample(demo.slice(s, e),
                                                                   self.every)))
        segs = self._chunk_segments(demo, chunks, labels)
        fr = seg.info.get("frames", {})
        if self.join_same_object:
            segs = join_same_object(demo, segs, {s for _, s, _ in chunks}, fr)
        return [Segment(**{**x.__dict__, "frame": fr.get(str(x.label), "none")}) for x in segs]

    def fit_segment(self, demos: Sequence[Demonstration]) -> Segmentation:
        return self.fit(demos).segmentation_
