"""The Mocap6 benchmark: six CMU motion-capture exercise sequences (Fox et al. 2009).

The data are not shipped with lfdkit; :func:`load_mocap6` reads them from a directory holding
``<subject>_<trial>.dat`` (one 10 Hz frame per line, 12 joint angles) and ``zTrue_seqK.dat``
(the per-frame ground-truth behaviour ids of the K-th file in name order), as distributed with
the NPBayesHMM toolbox. Each sequence becomes a :class:`Demonstration` with channel ``joints``
``(T, 12)`` and ground-truth annotations (label = behaviour id) under ``"truth"``.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from lfdkit.data.demonstration import TRUTH, Demonstration
from lfdkit.data.segment import Segment
from lfdkit.errors import LfdkitError

__all__ = ["DEFAULT_DIR", "HZ", "labels_to_segments", "load_mocap6", "truth_labels"]

HZ = 10.0
DEFAULT_DIR = "../shared/data/mocap6"
"""Where tests and benchmarks look for the data, relative to the repository root."""


def labels_to_segments(labels: np.ndarray) -> list[Segment]:
    """Maximal runs of one label in a per-frame sequence ``(T,)``, as segments."""
    labels = np.asarray(labels)
    if labels.size == 0:
        return []
    cut = np.flatnonzero(labels[1:] != labels[:-1]) + 1
    starts = np.concatenate([[0], cut])
    ends = np.concatenate([cut, [labels.size]])
    return [Segment(int(s), int(e), _plain(labels[s])) for s, e in zip(starts, ends, strict=True)]


def _plain(v: object) -> str | int:
    if isinstance(v, np.integer):
        return int(v)
    return v if isinstance(v, int | str) else str(v)


def truth_labels(demo: Demonstration, key: str = TRUTH, fill: int | str = -1) -> np.ndarray:
    """The per-frame label sequence ``(T,)`` of ``demo``'s annotations ``key`` (``fill`` where
    no segment covers a frame)."""
    segs = demo.annotations.get(key, [])
    labels = np.full(len(demo), fill, dtype=object)
    for s in segs:
        labels[s.start:s.end] = s.label
    return labels


def load_mocap6(directory: str | os.PathLike) -> list[Demonstration]:
    """The six Mocap6 sequences in ``directory`` (module docstring), in file-name order."""
    root = Path(directory)
    if not root.is_dir():
        raise LfdkitError(f"{root}: no Mocap6 directory here (expected the *.dat files of the "
                          "NPBayesHMM mocap6 data set)")
    files = sorted(p for p in root.glob("*.dat") if not p.name.startswith("zTrue"))
    if not files:
        raise LfdkitError(f"{root}: no <subject>_<trial>.dat files")
    demos = []
    for k, path in enumerate(files, start=1):
        try:
            x = np.loadtxt(path, ndmin=2)
        except ValueError as err:
            raise LfdkitError(f"{path}: not a whitespace-separated table of numbers ({err})") \
                from None
        truth_path = root / f"zTrue_seq{k}.dat"
        anns: list[Segment] = []
        if truth_path.exists():
            z = np.loadtxt(truth_path, ndmin=1).astype(np.int64).ravel()
            if len(z) != len(x):
                raise LfdkitError(f"{truth_path}: {len(z)} labels for {len(x)} frames of "
                                  f"{path.name}")
            anns = labels_to_segments(z)
        demos.append(Demonstration.from_arrays(
            np.arange(len(x)) / HZ, {"joints": x}, task="mocap6", source="import",
            annotations={TRUTH: anns}, name=path.stem))
    return demos
