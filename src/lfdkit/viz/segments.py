"""A segmentation timeline like Manschitz et al. 2020, Fig. 12: position, wrench, orientation
and hand over time, each entity's primitives as coloured bands, zero-velocity crossings dashed.
"""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np
from scipy.spatial.transform import Rotation

from lfdkit.data import transforms as tf
from lfdkit.data.demonstration import Demonstration
from lfdkit.data.segment import Segment
from lfdkit.segment.zvc import ZVC, tare_wrench

__all__ = ["plot_segmentation"]

ROWS = (("position", "position (m)"), ("wrench", "force (N)"),
        ("orientation", "orientation (rotvec, rad)"), ("hand", "hand opening"))


def plot_segmentation(demo: Demonstration, segments: Sequence[Segment],
                      out: str | os.PathLike, *, arm: str | None = None,
                      title: str | None = None) -> None:
    """Write the timeline of ``demo`` with ``segments`` (any entities) to ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    arm = arm or demo.arms[0]
    t = demo.t - demo.t[0]
    pose = demo.ee_pose(arm)
    tared = tare_wrench(demo)
    rot = Rotation.from_quat(tf.quat_continuity(pose[:, 3:]), scalar_first=True)
    ref = rot.mean()
    series = {"position": pose[:, :3],
              "wrench": tared.channels.get(f"wrench/{arm}", np.zeros((len(t), 6)))[:, :3],
              "orientation": (ref.inv() * rot).as_rotvec(),
              "hand": demo.channels.get(f"gripper/{arm}", np.ones((len(t), 1)))}
    bands = {"position": "position", "wrench": "position", "orientation": "orientation",
             "hand": "hand"}
    zvc = ZVC().fit([demo]).boundaries(demo, arm)
    labels = sorted({str(s.label) for s in segments})
    cmap = plt.get_cmap("tab20")
    colour = {lab: cmap(i % 20) for i, lab in enumerate(labels)}
    fig, axes = plt.subplots(len(ROWS), 1, figsize=(11, 8), sharex=True)
    for ax, (key, ylabel) in zip(axes, ROWS, strict=True):
        ent = bands[key]
        for s in segments:
            if (s.entity or "position") != ent or (s.arm not in (None, arm)):
                continue
            ax.axvspan(t[s.start], t[min(s.end, len(t)) - 1], color=colour[str(s.label)],
                       alpha=0.35, lw=0)
            mid = 0.5 * (t[s.start] + t[min(s.end, len(t)) - 1])
            ax.text(mid, 1.0, str(s.label), transform=ax.get_xaxis_transform(), ha="center",
                    va="bottom", fontsize=6)
        for b in zvc.get(ent, []):
            ax.axvline(t[b], color="k", ls="--", lw=0.6)
        ax.plot(t, series[key], lw=1.0)
        ax.set_ylabel(ylabel, fontsize=8)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(title or f"{demo.name or 'demo'}: segmentation (bands: primitives; dashed: "
                 "zero-velocity crossings)", fontsize=9)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
