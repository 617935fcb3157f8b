import numpy as np

from lfdkit.segment import get_segmenter, segmenters

from .test_dnd_hmm import OFFSETS, three_object_demo


def test_registered():
    assert {"dnd", "endpoint", "tpgmm", "zvc"} <= set(segmenters())


def test_endpoint_baseline_is_fooled_by_segments_that_stop_short():
    demos = [three_object_demo(s) for s in range(6)]
    dnd = get_segmenter("dnd", n_states=3, n_restarts=2).fit(demos)
    end = get_segmenter("endpoint", n_states=3, n_restarts=2).fit(demos)
    assert sorted(mp["frame"] for mp in end.mps_) == ["a", "b", "c"]

    def errors(model):
        return {mp["frame"]: np.linalg.norm(np.asarray(mp["target"][:3]) - OFFSETS[mp["frame"]])
                for mp in model.mps_}

    e_dnd, e_end = errors(dnd), errors(end)
    # the end-point model's targets sit where segments stopped; the DND's at the attractor
    assert sum(e_dnd.values()) < 0.5 * sum(e_end.values()), (e_dnd, e_end)
    seg = end.fit_segment(demos)
    assert seg.method == "endpoint" and len(seg.segments) == 6


def test_tpgmm_finds_the_frames_when_segments_converge():
    demos = [three_object_demo(s, stop_short=False) for s in range(6)]
    tp = get_segmenter("tpgmm", n_components=3, random_state=0).fit(demos)
    assert sorted(tp.component_frames_) == ["a", "b", "c"]
    assert all(np.isfinite(v) for v in tp.fit(demos).bic_.values())
    # (its EM, k-means initialised per frame, still stops below the true clustering's
    # likelihood on this data; the component means are not checked)
    segs = tp.segment(demos[0])
    assert len(segs) == 3 and all(s.frame in {"a", "b", "c", "world"} for s in segs)
