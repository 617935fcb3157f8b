"""Frame assignment of segments (Niekum et al. 2012) on synthetic pick-and-place."""

import pytest

from lfdkit.data.synthetic import pick_and_place
from lfdkit.errors import LfdkitError
from lfdkit.segment.base import Segmentation
from lfdkit.segment.frames import assign_frames, endpoint_spread


@pytest.fixture(scope="module")
def demos():
    return [pick_and_place(s) for s in range(5)]


def _truth(demos):
    segs = [[s.__class__(s.start, s.end, s.label) for s in d.truth] for d in demos]
    return Segmentation("truth", [f"d{i}" for i in range(len(demos))], segs)


def test_tightest_frame_is_assigned(demos):
    out = assign_frames(demos, _truth(demos))
    assert out.info["frames"]["reach"] == "cube"
    assert out.info["frames"]["descend"] == "cube"
    for label in ("reach", "carry"):
        sp = out.info["frame_spread"][label]
        assert sp["world"] > 0.05 > min(sp.values())
    for segs in out.segments:
        assert all(s.frame in ("cube", "target", "world", "none") for s in segs)
        assert all(0.0 <= s.confidence <= 1.0 for s in segs)


def test_loose_clusters_get_none(demos):
    out = assign_frames(demos, _truth(demos), threshold=1e-9)
    assert set(out.info["frames"].values()) == {"none"}
    one = assign_frames(demos[:1], _truth(demos[:1]))
    assert set(one.info["frames"].values()) == {"none"}  # a single end point proves nothing


def test_errors_and_spread(demos):
    with pytest.raises(LfdkitError, match="2 demos"):
        assign_frames(demos[:2], _truth(demos[:1]))
    assert endpoint_spread([[0, 0, 0], [2, 0, 0]]) == pytest.approx(1.0)


def test_a_carried_object_is_not_the_frame_of_the_motion_that_carries_it():
    from lfdkit.data.synthetic import pick_and_place
    from lfdkit.segment.base import Segmentation
    from lfdkit.segment.frames import assign_frames

    demos = [pick_and_place(s) for s in range(4)]
    seg = Segmentation("truth", [f"d{s}" for s in range(4)], [d.truth for d in demos])
    kept = assign_frames(demos, seg, exclude_attached=False).info["frame_spread"]["carry"]
    assert kept["cube"] < 0.01                  # the cube rides in the hand: perfectly tight
    out = assign_frames(demos, seg)
    assert "cube" not in out.info["frame_spread"]["carry"]
    assert out.info["frames"]["carry"] == "target"
    assert out.info["frames"]["reach"] == "cube"  # heading for the cube is not carrying it


def test_a_segment_carrying_its_labels_frame_gets_none():
    from lfdkit.data.segment import Segment
    from lfdkit.data.synthetic import pick_and_place
    from lfdkit.segment.base import Segmentation
    from lfdkit.segment.frames import assign_frames

    demos = [pick_and_place(s) for s in range(4)]
    # one label for reaching the cube (3 demos) and, in the 4th, carrying it: the label's
    # frame is the cube, but the carrying segment moves the cube along
    segs = []
    for i, d in enumerate(demos):
        t = {s.label: s for s in d.truth}
        lab = "carry" if i == 3 else "reach"
        segs.append([Segment(t[lab].start, t[lab].end, "x")])
    out = assign_frames(demos, Segmentation("s", [f"d{i}" for i in range(4)], segs))
    assert out.info["frames"]["x"] == "cube"
    assert [s[0].frame for s in out.segments] == ["cube", "cube", "cube", "none"]
