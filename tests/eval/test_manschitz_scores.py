"""Scores of evaluate manschitz against an independent count on tiny hand-made cases."""

import numpy as np

from lfdkit.data import Demonstration, Segment
from lfdkit.eval.manschitz import node_scores


def _demo(n, truth):
    ch = {"ee_pose/right": np.tile([0.0, 0, 0, 1, 0, 0, 0], (n, 1))}
    return Demonstration.from_arrays(np.arange(n) / 100.0, ch, annotations=truth)


def test_node_scores_perfect_and_one_merge():
    truth = [Segment(0, 100, "approach"), Segment(100, 150, "grasp"), Segment(150, 300, "lift")]
    d = _demo(300, truth)
    perfect = node_scores([d], [[(3, 0, 100), (5, 100, 150), (3 + 4, 150, 300)]])
    assert perfect == {"label_accuracy": 1.0, "boundary_f1": 1.0}
    # the grasp merged into the approach: 50 of 300 samples wrong, one of two boundaries found
    merged = node_scores([d], [[(0, 0, 150), (1, 150, 300)]])
    assert merged["label_accuracy"] == round(1 - 50 / 300, 4)
    assert merged["boundary_f1"] == round(2 * 1.0 * 0.5 / 1.5, 4)
    # a boundary 0.3 s late is outside the 0.2 s tolerance
    late = node_scores([d], [[(0, 0, 130), (1, 130, 150), (2, 150, 300)]])
    assert late["boundary_f1"] == 0.5
