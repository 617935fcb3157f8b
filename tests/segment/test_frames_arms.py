"""Frames per segment for a motion category that serves several purposes (per-arm segmenter)."""

from __future__ import annotations

from lfdkit.data.segment import Segment
from lfdkit.data.synthetic import pick_and_place
from lfdkit.segment.arms import refine_frames
from lfdkit.segment.base import Segmentation
from lfdkit.segment.frames import assign_frames

SHARED = {"reach": "X", "carry": "X"}     # one label for two purposes


def _seg(demos):
    rows = [[Segment(s.start, s.end, SHARED.get(s.label, s.label), arm="right")
             for s in d.truth] for d in demos]
    return Segmentation("test", [f"d{i}" for i in range(len(demos))], rows)


def test_a_shared_label_gets_each_segments_own_frame():
    demos = [pick_and_place(s) for s in range(4)]
    seg = assign_frames(demos, _seg(demos), arm="right")
    assert seg.info["frames"]["X"] == "none"             # no one frame fits both purposes
    out = refine_frames(demos, seg, "right", demos[0].frame_names())
    for d, segs, before in zip(demos, out.segments, seg.segments, strict=True):
        for s, t, b in zip(segs, d.truth, before, strict=True):
            if s.label == "X":                           # the truth's frame, per purpose
                assert s.frame == t.frame, (t.label, s.frame)
            elif seg.info["frames"][s.label] != "none":  # labels with a frame keep theirs
                assert s.frame == b.frame
    assert out.info["frames"] == seg.info["frames"]


def _one_off(demos):
    """The first demo's reach and carry alone get a label of their own ("Y")."""
    rows = _seg(demos).segments
    rows[0] = [Segment(**{**s.__dict__, "label": "Y"}) if s.label == "X" else s
               for s in rows[0]]
    return assign_frames(demos, Segmentation("test", [f"d{i}" for i in range(4)], rows),
                         arm="right")


def test_a_one_off_segment_takes_the_frame_of_other_labels_ending_where_it_ends():
    demos = [pick_and_place(s) for s in range(4)]
    seg = _one_off(demos)
    assert seg.info["frames"]["Y"] == "none"
    # only its own label counts: nothing supports either
    alone = refine_frames(demos, seg, "right", demos[0].frame_names(), other_labels=False)
    assert [s.frame for s in alone.segments[0] if s.label == "Y"] == ["none", "none"]
    # the other demos' carries (label X) put the cube where Y's carry puts it on the target;
    # the empty hand's reach keeps to its own label's support (none)
    out = refine_frames(demos, seg, "right", demos[0].frame_names())
    assert [s.frame for s in out.segments[0] if s.label == "Y"] == ["none", "target"]
    assert [s.frame for s in out.segments[1] if s.label == "X"] == ["cube", "target"]


def test_a_one_off_carry_ending_where_no_other_ends_stays_unframed():
    demos = [pick_and_place(s) for s in range(4)]
    rows = _seg(demos).segments
    k = [s.label for s in demos[0].truth].index("carry")
    carry = rows[0][k]
    mid = (carry.start + carry.end) // 2                 # half way there: nothing ends there
    rows[0][k:k + 1] = [Segment(carry.start, mid, "Y", arm="right"),
                        Segment(mid, carry.end, "X", arm="right")]
    seg = assign_frames(demos, Segmentation("test", [f"d{i}" for i in range(4)], rows),
                        arm="right")
    out = refine_frames(demos, seg, "right", demos[0].frame_names())
    assert out.segments[0][k].label == "Y" and out.segments[0][k].frame == "none"
    assert out.segments[0][k + 1].frame == "target"
