"""Checks shared by the simulation tests."""


def check_cover(demo):
    """The demo's ground-truth segments cover it without gaps or overlaps, each with a known
    frame and a three-axis control."""
    segs = sorted(demo.truth, key=lambda s: s.start)
    assert segs[0].start == 0 and segs[-1].end == len(demo)
    for s0, s1 in zip(segs[:-1], segs[1:], strict=True):
        assert s0.end == s1.start, (s0, s1)
    frames = set(demo.frame_names())
    assert all(s.frame in frames for s in segs)
    assert all(s.control is not None and len(s.control) == 3 for s in segs)
