"""Segmentation metrics: per-frame label sequences in, numbers out.

Every function takes label sequences of equal length (``(T,)`` arrays of ints or strings; pass
several demos concatenated, or a list of per-demo sequences) and is independent of the method
that produced them.

- :func:`hamming` - normalised Hamming distance after the one-to-one matching of predicted to
  true labels that maximises agreement (Hungarian algorithm; Fox et al. 2009, Sec. 5);
- :func:`ari` - adjusted Rand index (Hubert & Arabie 1985);
- :func:`boundary_scores` - precision, recall and F1 of change points within ``tol`` frames;
- :func:`label_accuracy` - fraction of frames whose predicted label equals the true one;
- :func:`frame_accuracy` - fraction of segments (or frames) assigned the right coordinate frame.

>>> hamming([0, 0, 1, 1], ["b", "b", "a", "a"])
0.0
>>> round(ari([0, 0, 1, 1], [1, 1, 0, 0]), 3)
1.0
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.optimize import linear_sum_assignment

__all__ = ["ari", "boundaries", "boundary_scores", "contingency", "frame_accuracy",
           "frames_from_segments", "hamming", "label_accuracy", "labels_from_segments",
           "match_labels", "summary"]


def labels_from_segments(segments: Sequence, n: int, fill: object = -1) -> np.ndarray:
    """The per-frame label sequence ``(n,)`` of ``segments`` (objects with ``start``, ``end``,
    ``label``); ``fill`` where no segment covers a frame."""
    out = np.full(n, fill, dtype=object)
    for s in segments:
        out[s.start:s.end] = s.label
    return out


def frames_from_segments(segments: Sequence, n: int) -> np.ndarray:
    """The per-frame coordinate frame ``(n,)`` of ``segments`` (None where unknown)."""
    out = np.full(n, None, dtype=object)
    for s in segments:
        out[s.start:s.end] = s.frame
    return out


def _flat(x: Sequence | np.ndarray) -> np.ndarray:
    if isinstance(x, list | tuple) and x and isinstance(x[0], np.ndarray | list | tuple):
        return np.concatenate([np.asarray(a, dtype=object) for a in x])
    return np.asarray(x, dtype=object).ravel()


def _pair(true: Sequence, pred: Sequence) -> tuple[np.ndarray, np.ndarray]:
    t, p = _flat(true), _flat(pred)
    if t.shape != p.shape:
        raise ValueError(f"label sequences differ in length: {t.size} true, {p.size} predicted")
    return t, p


def contingency(true: Sequence, pred: Sequence) -> tuple[np.ndarray, list, list]:
    """Counts ``(n_true_labels, n_pred_labels)`` of frames with each pair of labels."""
    t, p = _pair(true, pred)
    tl, ti = np.unique(t.astype(str), return_inverse=True)
    pl, pi = np.unique(p.astype(str), return_inverse=True)
    c = np.zeros((len(tl), len(pl)), dtype=np.int64)
    np.add.at(c, (ti, pi), 1)
    tl_o = [t[np.flatnonzero(ti == k)[0]] for k in range(len(tl))]
    pl_o = [p[np.flatnonzero(pi == k)[0]] for k in range(len(pl))]
    return c, tl_o, pl_o


def match_labels(true: Sequence, pred: Sequence) -> dict:
    """The one-to-one map predicted label -> true label maximising the frames that agree
    (unmatched predicted labels are absent from the map)."""
    c, tl, pl = contingency(true, pred)
    r, k = linear_sum_assignment(-c)
    return {pl[j]: tl[i] for i, j in zip(r, k, strict=True)}


def hamming(true: Sequence, pred: Sequence) -> float:
    """Fraction of frames mislabelled after the best one-to-one matching of labels."""
    c, _, _ = contingency(true, pred)
    if c.sum() == 0:
        return 0.0
    r, k = linear_sum_assignment(-c)
    return float(1.0 - c[r, k].sum() / c.sum())


def ari(true: Sequence, pred: Sequence) -> float:
    """Adjusted Rand index of the two partitions of the frames (1 = identical)."""
    from sklearn.metrics import adjusted_rand_score

    t, p = _pair(true, pred)
    return float(adjusted_rand_score(t.astype(str), p.astype(str)))


def boundaries(labels: Sequence) -> np.ndarray:
    """Frame indices ``t`` where ``labels[t] != labels[t - 1]`` (one demo)."""
    a = np.asarray(labels, dtype=object)
    return np.flatnonzero(a[1:] != a[:-1]) + 1


def boundary_scores(true: Sequence, pred: Sequence, tol: int = 5) -> dict[str, float]:
    """Precision, recall and F1 of predicted change points, one-to-one matched to true ones
    within ``tol`` frames. A list of per-demo sequences is scored demo by demo and pooled."""
    pairs = (list(zip(true, pred, strict=True))
             if isinstance(true, list | tuple) and true and not np.isscalar(true[0])
             else [(true, pred)])
    tp = n_pred = n_true = 0
    for t, p in pairs:
        bt, bp = boundaries(t), boundaries(p)
        n_true += len(bt)
        n_pred += len(bp)
        if len(bt) and len(bp):
            dist = np.abs(bt[:, None] - bp[None, :])
            cost = np.where(dist <= tol, dist, 10 ** 9)
            r, k = linear_sum_assignment(cost)
            tp += int(np.sum(dist[r, k] <= tol))
    prec = tp / n_pred if n_pred else float(n_true == 0)
    rec = tp / n_true if n_true else float(n_pred == 0)
    f1 = 2 * prec * rec / (prec + rec) if prec + rec > 0 else 0.0
    return {"precision": float(prec), "recall": float(rec), "f1": float(f1)}


def label_accuracy(true: Sequence, pred: Sequence) -> float:
    """Fraction of frames with ``pred == true`` (no matching: for semantic labels)."""
    t, p = _pair(true, pred)
    return float(np.mean(t == p)) if t.size else 1.0


def frame_accuracy(true_frames: Sequence, pred_frames: Sequence) -> float:
    """Fraction of entries (segments or frames) whose assigned coordinate frame is the true one;
    ``None`` entries of ``true_frames`` (unknown) are skipped."""
    t, p = _pair(true_frames, pred_frames)
    keep = np.array([v is not None for v in t], dtype=bool)
    return float(np.mean(t[keep] == p[keep])) if keep.any() else 1.0


def summary(true: Sequence, pred: Sequence, tol: int = 5) -> dict[str, float]:
    """Hamming, ARI, boundary P/R/F1 and the label counts, as one dict."""
    t, p = _flat(true), _flat(pred)
    out = {"hamming": hamming(t, p), "ari": ari(t, p)}
    out.update({f"boundary_{k}": v for k, v in boundary_scores(true, pred, tol).items()})
    out["n_true_labels"] = len(set(t.tolist()))
    out["n_pred_labels"] = len(set(p.tolist()))
    return out
