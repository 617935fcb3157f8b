"""Segmentation metrics against brute force and hand-computed cases."""

import itertools

import numpy as np
import pytest

from lfdkit.data.segment import Segment
from lfdkit.segment import metrics


def _hamming_brute(true, pred):
    tl, pl = sorted(set(true)), sorted(set(pred))
    best = 0
    for perm in itertools.permutations(tl + [None] * len(pl), len(pl)):
        mapping = dict(zip(pl, perm, strict=True))
        best = max(best, sum(mapping[p] == t for t, p in zip(true, pred, strict=True)))
    return 1 - best / len(true)


@pytest.mark.parametrize("seed", range(4))
def test_hamming_equals_best_permutation(seed):
    rng = np.random.default_rng(seed)
    true = rng.integers(0, 3, 30).tolist()
    pred = rng.integers(0, 4, 30).tolist()
    assert metrics.hamming(true, pred) == pytest.approx(_hamming_brute(true, pred))


def test_hamming_and_ari_of_relabelled_and_per_demo_input():
    true = [np.array([0, 0, 1, 1]), np.array([2, 2, 2])]
    pred = [np.array(["x", "x", "y", "y"]), np.array(["z", "z", "z"])]
    assert metrics.hamming(true, pred) == 0.0
    assert metrics.ari(true, pred) == pytest.approx(1.0)
    assert metrics.ari([0, 0, 1, 1], [0, 1, 0, 1]) < 0.0
    with pytest.raises(ValueError, match="differ in length"):
        metrics.hamming([0, 1], [0])


def test_boundary_scores_within_tolerance():
    true = [0] * 10 + [1] * 10 + [2] * 10         # boundaries 10, 20
    pred = [0] * 12 + [1] * 5 + [3] * 3 + [2] * 10  # boundaries 12, 17, 20
    s = metrics.boundary_scores(true, pred, tol=2)
    assert s["recall"] == 1.0
    assert s["precision"] == pytest.approx(2 / 3)
    assert s["f1"] == pytest.approx(0.8)
    assert metrics.boundary_scores(true, pred, tol=1)["recall"] == 0.5


def test_label_and_frame_accuracy_and_segments():
    segs = [Segment(0, 3, "reach", "cube"), Segment(3, 5, "carry", "target")]
    lab = metrics.labels_from_segments(segs, 6)
    assert lab.tolist() == ["reach"] * 3 + ["carry"] * 2 + [-1]
    assert metrics.label_accuracy(lab, ["reach"] * 5 + ["x"]) == pytest.approx(3 / 6)
    fr = metrics.frames_from_segments(segs, 6)
    assert metrics.frame_accuracy(fr, ["cube"] * 6) == pytest.approx(3 / 5)
    assert metrics.match_labels([0, 0, 1], ["b", "b", "a"]) == {"b": 0, "a": 1}
