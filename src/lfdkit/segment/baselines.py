"""The baselines of Manschitz et al. 2020, Fig. 10, behind the same Segmenter interface.

- ``endpoint``: the HMM of :mod:`lfdkit.segment.dnd_hmm` with each segment reduced to its end
  point at rest, so that every emission is a mixture over frames of Gaussians on end points
  (the DND with zero velocity *is* that Gaussian). A segment that stops short of its
  attractor pulls this model's target to where it stopped.
- ``tpgmm``: a task-parameterised GMM (Calinon 2016) over the segments' end points: each
  component has a Gaussian in every frame, the density of a segment is their product (frames
  independent given the component), fitted by EM (k-means initialised) with BIC over K; a
  component's frame is the frame where its Gaussian is tightest (smallest covariance
  determinant). No sequence model: the labels come from the mixture alone. Known weakness: the
  EM, initialised by k-means on each frame's coordinates, can stop below the likelihood of the
  true clustering when only a few end points exist (18 in the tests).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.special import logsumexp
from sklearn.cluster import KMeans

from lfdkit.data.demonstration import Demonstration
from lfdkit.data.segment import Segment
from lfdkit.errors import LfdkitError
from lfdkit.segment.base import Segmenter, register_segmenter
from lfdkit.segment.dnd_hmm import DNDHMM

__all__ = ["TPGMM", "EndpointHMM"]


@register_segmenter("endpoint")
class EndpointHMM(DNDHMM):
    """HMM over ZVC segments with Gaussian-mixture emissions on their end points."""

    def _observations(self, demos):
        seqs = super()._observations(demos)
        for seq in seqs:
            for o in seq:
                o.x = [x[-1:] for x in o.x]
                o.v = [np.zeros_like(v[-1:]) for v in o.v]
        return seqs


@register_segmenter("tpgmm")
class TPGMM(Segmenter):
    """Task-parameterised GMM over segment end points (module docstring).

    Parameters
    ----------
    n_components : an int or "auto" (BIC over ``k_range``).
    frames : candidate frames (default: every frame of the first demo).
    reg_covar : added to each per-frame covariance diagonal, m^2.
    n_init, max_iter : EM restarts and iterations.  random_state : seed.
    """

    def __init__(self, *, n_components: int | str = "auto", k_range: tuple[int, int] = (1, 15),
                 frames: Sequence[str] | None = None, arm: str | None = None,
                 reg_covar: float = 1e-4, n_init: int = 2, max_iter: int = 200,
                 random_state: int | None = 0) -> None:
        self.n_components = n_components
        self.k_range = k_range
        self.frames = frames
        self.arm = arm
        self.reg_covar = reg_covar
        self.n_init = n_init
        self.max_iter = max_iter
        self.random_state = random_state

    def _ends(self, demo: Demonstration) -> tuple[list[tuple[int, int]], np.ndarray]:
        from lfdkit.data.taskspace import project
        from lfdkit.segment.zvc import ZVC

        b = ZVC(entities=("position",)).fit([demo]).boundaries(demo, self.arm_)["position"]
        edges = [0, *b, len(demo)]
        spans = list(zip(edges[:-1], edges[1:], strict=True))
        ts = project(demo, self.frames_)
        x = np.stack([np.concatenate([ts.position[self.arm_][f][e - 1] for f in self.frames_])
                      for _, e in spans])
        return spans, x

    def _loglik(self, x: np.ndarray, w, mu, cov) -> np.ndarray:
        """``log w_k + sum_f log N(x^f; mu_kf, cov_kf)`` for ``x (n, 3F)``: ``(n, K)``."""
        n, k, nf = len(x), len(w), len(self.frames_)
        out = np.tile(np.log(w), (n, 1))
        for j in range(k):
            for f in range(nf):
                d = x[:, 3 * f:3 * f + 3] - mu[j, f]
                c = cov[j, f]
                sign, logdet = np.linalg.slogdet(c)
                sol = np.linalg.solve(c, d.T).T
                out[:, j] += -0.5 * (np.sum(d * sol, 1) + logdet + 3 * np.log(2 * np.pi))
        return out

    def _em(self, x: np.ndarray, k: int, rng: np.random.Generator):
        n, nf = len(x), len(self.frames_)
        best = None
        # start from a k-means clustering of each frame's coordinates (the frame that explains
        # a component proposes it) and of all of them together, ``n_init`` times each
        views = [x[:, 3 * f:3 * f + 3] for f in range(nf)] + [x]
        for view in views * self.n_init:
            resp = np.full((n, k), 1e-3)
            km = KMeans(n_clusters=min(k, len(np.unique(view.round(4), axis=0))), n_init=1,
                        random_state=int(rng.integers(2**31))).fit(view)
            resp[np.arange(n), km.labels_] = 1.0
            resp /= resp.sum(1, keepdims=True)
            ll_prev = -np.inf
            for _ in range(self.max_iter):
                nk = resp.sum(0) + 1e-10
                w = nk / n
                mu = np.einsum("nk,nd->kd", resp, x) / nk[:, None]
                mu = mu.reshape(k, nf, 3)
                cov = np.empty((k, nf, 3, 3))
                for j in range(k):
                    for f in range(nf):
                        d = x[:, 3 * f:3 * f + 3] - mu[j, f]
                        cov[j, f] = (resp[:, j, None] * d).T @ d / nk[j] + \
                            self.reg_covar * np.eye(3)
                lik = self._loglik(x, w, mu, cov)
                ll = float(logsumexp(lik, axis=1).sum())
                resp = np.exp(lik - logsumexp(lik, axis=1, keepdims=True))
                if ll - ll_prev < 1e-6 * max(1.0, abs(ll)):
                    break
                ll_prev = ll
            if best is None or ll > best[0]:
                best = (ll, w, mu, cov)
        return best

    def fit(self, demos: Sequence[Demonstration]) -> TPGMM:
        demos = list(demos)
        if not demos:
            raise LfdkitError("tpgmm: no demonstrations")
        self.arm_ = self.arm or demos[0].arms[0]
        self.frames_ = list(self.frames or demos[0].frame_names())
        x = np.concatenate([self._ends(d)[1] for d in demos])
        rng = np.random.default_rng(self.random_state)
        n, nf = len(x), len(self.frames_)
        ks = (range(self.k_range[0], min(self.k_range[1], n) + 1)
              if self.n_components == "auto" else [int(self.n_components)])
        self.bic_, best = {}, None
        for k in ks:
            ll, w, mu, cov = self._em(x, k, rng)
            p = (k - 1) + k * nf * (3 + 6)
            bic = -2 * ll + p * np.log(n)
            self.bic_[k] = float(bic)
            if best is None or bic < best[0]:
                best = (bic, k, w, mu, cov)
        _, self.n_components_, self.weights_, self.means_, self.covariances_ = best
        logdet = np.linalg.slogdet(self.covariances_)[1]  # (K, F)
        self.component_frames_ = [self.frames_[int(np.argmin(r))] for r in logdet]
        return self

    def segment(self, demo: Demonstration) -> list[Segment]:
        spans, x = self._ends(demo)
        lab = np.argmax(self._loglik(x, self.weights_, self.means_, self.covariances_), 1)
        return [Segment(int(a), int(b), f"tp{int(k)}", self.component_frames_[int(k)],
                        None, "position", self.arm_) for (a, b), k in zip(spans, lab,
                                                                          strict=True)]

    def info(self) -> dict:
        return {"n_components": int(self.n_components_), "frames": self.frames_,
                "bic": {str(k): v for k, v in self.bic_.items()},
                "component_frames": self.component_frames_}
