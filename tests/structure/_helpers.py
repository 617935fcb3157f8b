"""Hand-built exemplar sets: each demo a list of (label, frame, duration[, last_obs]) steps."""

from __future__ import annotations

import numpy as np

from lfdkit.structure.exemplar import Exemplar, feature_width

ARMS = ["right"]
OBJECTS = ["cup"]
WIDTH = feature_width(ARMS, OBJECTS)


def exemplar(label, frame="none", duration=1.0, *, demo=0, index=0, first=None, last=None,
             n=5):
    t = np.linspace(0.0, duration, n)
    pose = np.c_[np.outer(t, [0.1, 0.0, 0.0]), np.tile([1.0, 0, 0, 0], (n, 1))]
    first = np.zeros(WIDTH) if first is None else np.resize(np.asarray(first, float), WIDTH)
    last = np.zeros(WIDTH) if last is None else np.resize(np.asarray(last, float), WIDTH)
    return Exemplar(demo=demo, index=index, start=0, end=n, label=label, arm="right",
                    frame=frame, t=t, pose=pose, gripper=np.ones((n, 1)),
                    frame_pose=np.r_[0.0, 0, 0, 1, 0, 0, 0], first_obs=first, last_obs=last)


def sequences(spec):
    """``spec``: per demo, steps ``label`` or ``(label, frame, duration[, last[, first]])``."""
    out = []
    for i, demo in enumerate(spec):
        seq = []
        for k, step in enumerate(demo):
            step = (step,) if isinstance(step, str) else tuple(step)
            label, frame, dur, last, first = (*step, *(None,) * (5 - len(step)))
            seq.append(exemplar(label, frame or "none", 1.0 if dur is None else dur, demo=i,
                                index=k, first=first, last=last))
        out.append(seq)
    return out
