"""BP-AR-HMM segmentation (Fox et al. 2009, 2011) as Niekum et al. (2012, 2013) use it.

A shared library of vector-AR modes; each demonstration switches among the modes its binary
feature vector allows, with sticky transitions. :class:`BPARHMM` preprocesses the demos (smooth,
scale each dimension so that its first differences have unit variance, noise prior from the data),
runs several MCMC chains (:mod:`.sampler`, :mod:`.splitmerge`). Each chain keeps its best sample by
``log p(y | F, eta, theta) + log p(theta) + log p(F)``; of those, the one with the highest
collapsed posterior ``log p(y | z) + log p(z | F) + log p(F)`` (parameters integrated out,
:func:`.splitmerge.collapsed_score`) is kept: on Mocap6 it ranked chains by Hamming distance far
better than the point score or the log-likelihood. Each demo is cut into maximal runs of one mode,
labelled with the mode's id.

>>> import numpy as np
>>> from lfdkit.segment.bparhmm.synthetic import switching_ar
>>> demos, _ = switching_ar(n_demos=2, n_steps=120, n_modes=2, seed=0)
>>> seg = BPARHMM(n_iter=30, random_state=0).fit_segment(demos)
>>> seg.info["n_modes"] >= 1 and all(s[-1].end == len(d) for s, d in zip(seg.segments, demos))
True
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from lfdkit.data.demonstration import Demonstration
from lfdkit.data.segment import Segment
from lfdkit.errors import LfdkitError
from lfdkit.segment.base import Segmenter, register_segmenter
from lfdkit.segment.bparhmm import kernels
from lfdkit.segment.bparhmm.chains import chain_seeds, run_chains
from lfdkit.segment.bparhmm.mniw import MNIW
from lfdkit.segment.bparhmm.preprocess import ar_design, noise_scale, standardise
from lfdkit.segment.bparhmm.sampler import Data, SamplerConfig, loglik_matrix

__all__ = ["BPARHMM", "demo_series"]


def demo_series(demo: Demonstration, channels: Sequence[str] | None = None) -> np.ndarray:
    """The ``(T, d)`` series a demo is segmented on: ``channels`` concatenated, or by default
    ``joints`` when present, else every ``ee_pose/*`` and ``gripper/*`` channel."""
    if channels is None:
        if "joints" in demo.channels:
            channels = ["joints"]
        else:
            channels = sorted(k for k in demo.channels
                              if k.startswith(("ee_pose/", "gripper/")))
            if not channels:
                raise LfdkitError(f"demo {demo.name!r}: no 'joints', 'ee_pose/*' or "
                                  f"'gripper/*' channel; pass channels= (has "
                                  f"{sorted(demo.channels)})")
    parts = []
    for c in channels:
        if c not in demo.channels:
            raise LfdkitError(f"demo {demo.name!r}: no channel {c!r} (has "
                              f"{sorted(demo.channels)})")
        parts.append(demo.channels[c])
    return np.concatenate(parts, axis=1).astype(float)


def _runs(labels: np.ndarray) -> list[Segment]:
    cut = np.flatnonzero(labels[1:] != labels[:-1]) + 1
    starts = np.concatenate([[0], cut])
    ends = np.concatenate([cut, [len(labels)]])
    return [Segment(int(s), int(e), int(labels[s])) for s, e in zip(starts, ends, strict=True)]


@register_segmenter("bparhmm")
class BPARHMM(Segmenter):
    """Beta-process autoregressive HMM segmenter.

    Parameters
    ----------
    channels : channels to model, concatenated (default: see :func:`demo_series`).
    order : AR order ``r``.
    affine : give every mode an offset, ``y_t = A x_t + b + e_t`` (``x_t`` gets a 1 appended).
    n_iter : MCMC iterations per chain.
    n_chains, n_workers : chains, and processes running them (results do not depend on it).
    smooth : Gaussian smoothing width in frames before scaling (0 = none).
    alpha, gamma, kappa : initial IBP mass, transition concentration and stickiness (resampled
        when ``resample_hyper``).
    prior_precision : ``K0 = prior_precision * I``, the column precision of the AR matrix prior
        (mean ``M0 = 0``).
    sigma_scale, sigma_dof : the noise prior ``Sigma ~ IW(d + sigma_dof, S0)`` with
        ``E[Sigma] = sigma_scale * cov(first differences)`` (Fox et al. 2011 use 0.75).
    birth_window : frames of the data-driven birth proposal.
    n_split_merge : split-merge proposals per iteration (collapsed, run level).
    n_explicit_merge : merge/split proposals per iteration with the state sequences summed out
        (:func:`.splitmerge.explicit_merge_split`; off by default: no gain measured on Mocap6).
    init_features : modes each demo starts with (contiguous blocks).
    decode : "viterbi" (most probable sequence under the kept sample) or "sample" (its ``z``).
    random_state : seed of the chains.
    verbose : show a progress bar (log-likelihood, modes).

    Attributes
    ----------
    A_ : ``(K, d, d r)`` AR matrices of the kept sample, in scaled units (``y / scale_``).
    Sigma_ : ``(K, d, d)`` their noise covariances, scaled units.
    features_ : ``(N, K)`` bool, the demos' feature vectors.
    labels_ : per training demo, the per-frame mode ``(T_i,)``.
    scale_ : ``(d,)`` the preprocessing scale.
    loglik_, score_ : the kept sample's log-likelihood and collapsed score; ``chain_scores_``
        the collapsed score of each chain's sample, ``chain_point_scores_`` their point scores.
    chain_labels_ : per chain, its best sample's per-frame modes of each demo (diagnostics).
    seconds_per_iter_, cpu_seconds_per_iter_ : wall and CPU time per iteration (mean over
        chains; CPU time is the fair measure on a busy machine).
    """

    def __init__(self, *, channels: Sequence[str] | None = None, order: int = 1,
                 affine: bool = False, n_iter: int = 1000, n_chains: int = 1, n_workers: int = 1,
                 smooth: float = 1.0, alpha: float = 1.0, gamma: float = 1.0,
                 kappa: float = 25.0, prior_precision: float = 10.0, sigma_scale: float = 0.75,
                 sigma_dof: float = 20.0, birth_window: int = 20, n_split_merge: int = 10,
                 n_explicit_merge: int = 0,
                 init_features: int = 1, resample_hyper: bool = True, decode: str = "viterbi",
                 random_state: int | None = None, verbose: bool = False) -> None:
        self.channels = channels
        self.order = order
        self.affine = affine
        self.n_iter = n_iter
        self.n_chains = n_chains
        self.n_workers = n_workers
        self.smooth = smooth
        self.alpha = alpha
        self.gamma = gamma
        self.kappa = kappa
        self.prior_precision = prior_precision
        self.sigma_scale = sigma_scale
        self.sigma_dof = sigma_dof
        self.birth_window = birth_window
        self.n_split_merge = n_split_merge
        self.n_explicit_merge = n_explicit_merge
        self.init_features = init_features
        self.resample_hyper = resample_hyper
        self.decode = decode
        self.random_state = random_state
        self.verbose = verbose

    # ----------------------------------------------------------------- checks
    def _check(self) -> None:
        if int(self.order) != self.order or self.order < 1:
            raise LfdkitError(f"bparhmm: order must be a positive integer, got {self.order!r}")
        for name in ("n_iter", "n_chains", "n_workers"):
            v = getattr(self, name)
            if int(v) != v or v < (0 if name == "n_iter" else 1):
                raise LfdkitError(f"bparhmm: {name} must be a positive integer, got {v!r}")
        for name in ("alpha", "gamma", "prior_precision", "sigma_scale", "sigma_dof"):
            if not getattr(self, name) > 0:
                raise LfdkitError(f"bparhmm: {name} must be > 0, got {getattr(self, name)!r}")
        if not self.kappa >= 0:
            raise LfdkitError(f"bparhmm: kappa must be >= 0, got {self.kappa!r}")
        if self.decode not in ("viterbi", "sample"):
            raise LfdkitError(f"bparhmm: decode must be 'viterbi' or 'sample', got "
                              f"{self.decode!r}")

    def _config(self) -> SamplerConfig:
        return SamplerConfig(n_iter=int(self.n_iter), alpha=self.alpha, gamma=self.gamma,
                             kappa=self.kappa, birth_window=int(self.birth_window),
                             init_features=int(self.init_features),
                             n_split_merge=int(self.n_split_merge),
                             n_explicit_merge=int(self.n_explicit_merge),
                             resample_hyper=bool(self.resample_hyper))

    def _prepare(self, demos: Sequence[Demonstration]) -> tuple[Data, list[str]]:
        names = [d.name or f"demo_{i}" for i, d in enumerate(demos)]
        raw = [demo_series(d, self.channels) for d in demos]
        for n, s in zip(names, raw, strict=True):
            if len(s) <= self.order:
                raise LfdkitError(f"demo {n!r}: {len(s)} frames, not more than the AR order "
                                  f"{self.order}; drop it or lower the order")
        series, scale = standardise(raw, self.smooth, names)
        self.scale_ = scale
        d = series[0].shape[1]
        m = d * int(self.order) + int(bool(self.affine))
        nu0 = d + float(self.sigma_dof)
        S0 = self.sigma_scale * (nu0 - d - 1) * noise_scale(series) if nu0 - d - 1 > 0 else \
            self.sigma_scale * noise_scale(series)
        prior = MNIW(np.zeros((d, m)), self.prior_precision * np.eye(m), nu0, S0)
        self.prior_ = prior
        D = [np.concatenate(ar_design(s, int(self.order), bool(self.affine)), axis=1)
             for s in series]
        return Data(D, d, m, prior), names

    # -------------------------------------------------------------------- fit
    def fit(self, demos: Sequence[Demonstration]) -> BPARHMM:
        """Run the chains on ``demos`` and keep the best one (class docstring)."""
        self._check()
        demos = list(demos)
        if not demos:
            raise LfdkitError("bparhmm: no demonstrations to fit")
        data, names = self._prepare(demos)
        cfg = self._config()
        seeds = chain_seeds(self.random_state, int(self.n_chains))
        t0 = time.perf_counter()
        if self.verbose:
            results = self._run_with_bar(data, cfg, seeds)
        else:
            results = run_chains(data, cfg, seeds, int(self.n_workers))
        wall = time.perf_counter() - t0
        best_scores = [float(np.max(r.score)) if len(r.score) else -np.inf for r in results]
        collapsed = [float(r.collapsed) for r in results]
        b = int(np.argmax(collapsed))
        res = results[b]
        self.chain_scores_ = collapsed
        self.chain_point_scores_ = best_scores
        r0 = int(self.order)
        self.chain_labels_ = [[np.concatenate([np.full(r0, z[0]), z]) for z in c.z]
                              for c in results]
        self.chain_ = b
        self.score_ = collapsed[b]
        self.trace_ = {"loglik": res.loglik.tolist(), "n_modes": res.n_modes.tolist()}
        it = int(np.argmax(res.score)) if len(res.score) else -1
        self.loglik_ = float(res.loglik[it]) if len(res.loglik) else float("nan")
        self.seconds_per_iter_ = float(np.mean([r.seconds for r in results])
                                       / max(1, int(self.n_iter)))
        self.cpu_seconds_per_iter_ = float(np.mean([r.cpu_seconds for r in results])
                                           / max(1, int(self.n_iter)))
        self.wall_seconds_ = wall
        self.hyper_ = res.hyper
        self.accept_ = res.accept
        r = int(self.order)
        # decode, then relabel modes 0..K-1 in order of first appearance
        Lall = loglik_matrix(np.concatenate(data.D), res.A, res.C, data.d)
        off = data.offsets
        zs = []
        for i in range(len(demos)):
            act = np.flatnonzero(res.F[i])
            if self.decode == "viterbi":
                zs.append(kernels.viterbi(Lall[off[i]:off[i + 1]], res.eta[i], act))
            else:
                zs.append(np.asarray(res.z[i]))
        used: dict[int, int] = {}
        for z in zs:
            for k in z:
                used.setdefault(int(k), len(used))
        keep = np.array(sorted(used, key=used.get), dtype=np.int64)
        relabel = np.full(res.A.shape[0], -1, dtype=np.int64)
        relabel[keep] = np.arange(len(keep))
        self.A_ = res.A[keep]
        C = res.C[keep]
        self.Sigma_ = C @ np.transpose(C, (0, 2, 1))
        self._chol = C
        self.features_ = res.F[:, keep]
        self.eta_ = [e[np.ix_(keep, keep)] for e in res.eta]
        self.labels_ = [np.concatenate([np.full(r, relabel[z[0]]), relabel[z]]) for z in zs]
        self.n_modes_ = len(keep)
        self.names_ = names
        self._fitted = [id(d) for d in demos]
        return self

    def _run_with_bar(self, data: Data, cfg: SamplerConfig, seeds: list) -> list:
        from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

        state: dict[int, tuple[int, float, int]] = {}
        with Progress(TextColumn("[bold]bparhmm[/]"), BarColumn(),
                      TextColumn("{task.completed}/{task.total} it"),
                      TextColumn("{task.description}"), TimeRemainingColumn(),
                      transient=False) as bar:
            task = bar.add_task("", total=len(seeds) * cfg.n_iter)

            def progress(c: int, it: int, ll: float, k: int) -> None:
                state[c] = (it + 1, ll, k)
                done = sum(v[0] for v in state.values())
                best = max(state.values(), key=lambda v: v[1])
                bar.update(task, completed=done,
                           description=f"log-lik {best[1]:.1f}  modes {best[2]}")

            return run_chains(data, cfg, seeds, int(self.n_workers), progress)

    # ---------------------------------------------------------------- segment
    def _labels_new(self, demo: Demonstration) -> np.ndarray:
        x = demo_series(demo, self.channels)
        if x.shape[1] != self.scale_.shape[0]:
            raise LfdkitError(f"demo {demo.name!r}: {x.shape[1]} dimensions, the model has "
                              f"{self.scale_.shape[0]}")
        r = int(self.order)
        if len(x) <= r:
            raise LfdkitError(f"demo {demo.name!r}: {len(x)} frames, not more than the AR "
                              f"order {r}")
        if self.smooth > 0:
            from scipy.ndimage import gaussian_filter1d

            x = gaussian_filter1d(x, self.smooth, axis=0, mode="nearest")
        Y, X = ar_design(x / self.scale_, r, bool(self.affine))
        L = loglik_matrix(np.concatenate([Y, X], axis=1), self.A_, self._chol, Y.shape[1])
        K = self.n_modes_
        g, kp = self.hyper_["gamma"], self.hyper_["kappa"]
        eta = np.full((K, K), g) + kp * np.eye(K)
        z = kernels.viterbi(L, eta, np.arange(K))
        return np.concatenate([np.full(r, z[0]), z])

    def labels(self, demo: Demonstration) -> np.ndarray:
        """The per-frame mode ``(T,)`` of ``demo`` (a training demo's fitted labels, or a new
        demo decoded with every mode)."""
        if not hasattr(self, "labels_"):
            raise LfdkitError("bparhmm: call fit() before segment()")
        if id(demo) in self._fitted:
            return self.labels_[self._fitted.index(id(demo))]
        return self._labels_new(demo)

    def segment(self, demo: Demonstration) -> list[Segment]:
        """Maximal runs of one mode, labelled with the mode id."""
        return _runs(self.labels(demo))

    def info(self) -> dict[str, Any]:
        """What :meth:`fit` found, JSON-serialisable."""
        params = {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.get_params().items()
                  if k != "verbose"}
        return {"params": params, "n_modes": int(self.n_modes_), "loglik": self.loglik_,
                "score": self.score_, "chain": self.chain_, "chain_scores": self.chain_scores_,
                "chain_point_scores": self.chain_point_scores_,
                "seconds_per_iter": self.seconds_per_iter_,
                "cpu_seconds_per_iter": self.cpu_seconds_per_iter_,
                "wall_seconds": self.wall_seconds_,
                "hyper": {k: float(v) for k, v in self.hyper_.items()},
                "features": self.features_.astype(int).tolist(),
                "accept": {k: list(map(int, v)) for k, v in self.accept_.items()},
                "trace": self.trace_}
