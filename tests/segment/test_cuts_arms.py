"""Gripper cuts of the per-arm segmentation: the fingers' jitter is no contact change."""

from __future__ import annotations

import numpy as np

from lfdkit.data.synthetic import bimanual_reach
from lfdkit.segment.arms import active_chunks, gripper_cuts


def _with_dip(depth: float):
    d = bimanual_reach(0)
    arm, a, b = active_chunks(d)[0]
    g = d.channels[f"gripper/{arm}"]
    closed = int(np.flatnonzero(g[a:b, 0] < 0.5)[0]) + a
    at = a + (closed - a) // 2          # halfway through the open reach
    g[at:at + 7, 0] -= depth * np.sin(np.linspace(0.0, np.pi, 7))
    return d, arm, a, b, closed, at


def test_jitter_of_open_fingers_is_not_a_cut():
    d, arm, a, b, closed, _ = _with_dip(0.06)
    assert gripper_cuts(d, arm, a, b) == [closed]


def test_a_real_partial_close_is_a_cut():
    d, arm, a, b, closed, at = _with_dip(0.4)
    cuts = gripper_cuts(d, arm, a, b)
    assert closed in cuts and len(cuts) == 2 and abs(cuts[0] - at) <= 2
