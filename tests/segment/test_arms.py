"""Per-arm segmentation: chunks at arm switches, one library per arm, frames per arm."""

from __future__ import annotations

import numpy as np
import pytest

from lfdkit.data.segment import Event, Segment
from lfdkit.data.synthetic import bimanual_reach
from lfdkit.errors import LfdkitError
from lfdkit.segment.arms import PerArmSegmenter, active_chunks
from lfdkit.segment.base import Segmenter, register_segmenter


@register_segmenter("test-gripper-cuts")
class GripperCuts(Segmenter):
    """Cuts where the gripper channel changes; label = gripper state (an independent oracle)."""

    def __init__(self, *, channels=None, random_state=None) -> None:
        self.channels = channels
        self.random_state = random_state

    def fit(self, demos):
        self.seen_ = [len(d) for d in demos]
        return self

    def segment(self, demo):
        g = demo.channels[self.channels[1]][:, 0] > 0.5
        cut = np.flatnonzero(g[1:] != g[:-1]) + 1
        b = np.concatenate([[0], cut, [len(g)]])
        return [Segment(int(b[i]), int(b[i + 1]), int(g[b[i]])) for i in range(len(b) - 1)]


def two_arm_demo(seed: int):
    return bimanual_reach(seed)


def test_chunks_follow_switches():
    d = two_arm_demo(0)
    chunks = active_chunks(d)
    assert [c[0] for c in chunks] == ["right", "left"]
    assert chunks[0][1] == 0 and chunks[-1][2] == len(d) and chunks[0][2] == chunks[1][1]
    assert d.t[chunks[1][1]] == pytest.approx(d.events[1].time)


def test_initial_arm_inferred_without_switch_at_start():
    d = two_arm_demo(1)
    d.events = [d.events[1]]
    assert [c[0] for c in active_chunks(d)] == ["right", "left"]


def test_unknown_arm_in_event_is_named():
    d = two_arm_demo(0)
    d.events = [Event(0.5, "arm_switch", "middle")]
    with pytest.raises(LfdkitError, match="event 0.*'middle'"):
        active_chunks(d)


def test_one_library_per_arm_breaks_at_switches_and_frames_per_arm():
    demos = [two_arm_demo(s) for s in range(4)]
    seg = PerArmSegmenter(method="test-gripper-cuts", every=1, min_seconds=0.05,
                          frame_threshold=0.03, random_state=0).fit_segment(demos)
    for d, segs in zip(demos, seg.segments, strict=True):
        assert segs[0].start == 0 and segs[-1].end == len(d)
        assert all(a.end == b.start for a, b in zip(segs, segs[1:], strict=False))
        switch = active_chunks(d)[1][1]
        assert switch in [s.start for s in segs]            # forced break
        assert [s.label for s in segs] == ["right:1", "right:0", "left:1", "left:0"]
        assert all(s.arm == s.label.split(":")[0] for s in segs)
    fr = seg.info["frames"]
    # The right arm's approach ends at the cube, the left arm's at the cup: each frame is found
    # from its own arm's end points.
    assert fr["right:1"] == "cube" and fr["left:1"] == "cup"


def test_downsampling_maps_back_to_full_rate():
    demos = [two_arm_demo(s) for s in range(3)]
    full = PerArmSegmenter(method="test-gripper-cuts", every=1, min_seconds=0.05,
                           random_state=0).fit_segment(demos)
    coarse = PerArmSegmenter(method="test-gripper-cuts", every=5, min_seconds=0.05,
                             random_state=0).fit_segment(demos)
    for a, b in zip(full.segments, coarse.segments, strict=True):
        assert [s.label for s in a] == [s.label for s in b]
        assert max(abs(x.start - y.start) for x, y in zip(a, b, strict=True)) < 5


def test_bparhmm_inner_runs_and_is_deterministic():
    demos = [two_arm_demo(s) for s in range(3)]
    kw = dict(params={"n_iter": 15}, every=5, random_state=3)
    a = PerArmSegmenter(**kw).fit_segment(demos)
    b = PerArmSegmenter(**kw).fit_segment(demos)
    assert a.to_dict() == b.to_dict()
    assert all(str(s.label).split(":")[0] in ("left", "right") for segs in a.segments
               for s in segs)


def test_gripper_changes_are_forced_breaks():
    from lfdkit.segment.arms import gripper_cuts

    d = two_arm_demo(0)
    (arm, a, b), (arm2, c, e) = active_chunks(d)
    g = d.channels["gripper/right"][:, 0]
    first_closed = int(np.flatnonzero(g < 0.5)[0])
    assert gripper_cuts(d, "right", a, b) == [first_closed]
    assert gripper_cuts(d, "left", c, e) == [int(np.flatnonzero(
        d.channels["gripper/left"][:, 0] < 0.5)[0])]
    seg = PerArmSegmenter(method="test-gripper-cuts", every=1, min_seconds=0.05,
                          random_state=0).fit_segment([d])
    assert first_closed in [s.start for s in seg.segments[0]]


def _reach_parts(d):
    """The right arm's reach to the cube (samples [0, n1)) and ``n1``."""
    n1 = next(s for s in d.truth if s.label == "reach cube").end
    return n1


def test_a_rest_joins_the_motion_before_it_and_a_motion_stays():
    from lfdkit.segment.arms import _merge_still

    d = two_arm_demo(0)
    n1 = _reach_parts(d)
    path = (0.02, 0.05)
    # The last 5 samples of a minimum-jerk reach barely move: the rest after the reach.
    tail = [Segment(0, n1 - 5, "right:0", arm="right"), Segment(n1 - 5, n1, "right:1",
                                                                arm="right")]
    assert [(s.start, s.end, s.label) for s in _merge_still(d, tail, path, 0.2)] == \
        [(0, n1, "right:0")]
    # Split in the middle, both halves travel more than 2 cm: two motions.
    half = [Segment(0, n1 // 2, "right:0", arm="right"),
            Segment(n1 // 2, n1, "right:1", arm="right")]
    assert _merge_still(d, half, path, 0.2) == half
    # A rest that opens a chunk joins the motion after it (the left arm waits, then reaches).
    switch = active_chunks(d)[1][1]
    left = [Segment(n1, switch, "left:0", arm="left"),
            Segment(switch, switch + 60, "left:1", arm="left")]
    assert [(s.start, s.end, s.label) for s in _merge_still(d, left, path, 0.2)] == \
        [(n1, switch + 60, "left:1")]
    # The fingers closing while the hand rests is not a rest (a grasp).
    grasp = [Segment(0, n1 - 5, "right:0", arm="right"),
             Segment(n1 - 5, n1 + 10, "right:1", arm="right")]
    assert _merge_still(d, grasp, path, 0.2) == grasp


def test_segments_in_frames_of_one_object_join_others_stay():
    from lfdkit.segment.arms import join_same_object

    d = two_arm_demo(0)
    n1 = _reach_parts(d)
    segs = [Segment(0, n1 // 2, "right:0", arm="right"),
            Segment(n1 // 2, n1, "right:1", arm="right")]

    def joined(frames, starts=frozenset({0})):
        return [(s.start, s.end, s.label) for s in join_same_object(d, segs, set(starts),
                                                                   frames)]

    assert joined({"right:0": "cube", "right:1": "cube"}) == [(0, n1, "right:0")]
    for other in ("cup", "world", "none"):
        assert joined({"right:0": other, "right:1": "cube"}) == \
            [(0, n1 // 2, "right:0"), (n1 // 2, n1, "right:1")]
    # A chunk boundary (arm switch, gripper change) between them keeps them apart.
    assert len(joined({"right:0": "cube", "right:1": "cube"}, {0, n1 // 2})) == 2
    # A declared frame on the cube (its parent is the cube) is the same object.
    from lfdkit.data.frames import Frame

    d.frames["cube_top"] = Frame("cube_top", "object", "cube", (0.0, 0.0, 0.02, 1.0, 0.0,
                                                                 0.0, 0.0))
    assert joined({"right:0": "cube_top", "right:1": "cube"}) == [(0, n1, "right:0")]
