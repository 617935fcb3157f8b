"""The MCMC sampler of the BP-AR-HMM (Fox et al. 2009, NIPS; 2011, "Joint modeling of multiple
time series via the beta process").

Model. Demo ``i`` has a binary feature vector ``f_i`` over a shared library of AR modes
``theta_k = (A_k, Sigma_k)`` (MNIW prior, :mod:`.mniw`); ``F = [f_i]`` follows the Indian buffet
process with mass ``alpha`` (the beta process marginalised). Its transition weights are
``eta^(i)_jk ~ Gamma(gamma + kappa [j = k], 1)`` and ``pi^(i)_j = eta^(i)_j * f_i / sum`` (the
sticky, feature-restricted transition matrix); ``z^(i)_1`` is uniform over the active modes, and
``y_t = A_{z_t} x_t + e_t``, ``e_t ~ N(0, Sigma_{z_t})``.

One iteration (Fox et al. 2009, Sec. 4), per demo ``i``:

1. every *shared* feature ``k`` (``m_{-i,k} > 0`` other demos use it) is flipped by
   Metropolis-Hastings with ratio ``p(y_i | f') / p(y_i | f) * P(f'_ik) / P(f_ik)``, where
   ``P(f_ik = 1) = m_{-i,k} / N`` (IBP) and ``p(y_i | f)`` sums the state sequence out by the
   forward recursion (:func:`.kernels.forward_loglik`);
2. *unique* features (used by demo ``i`` only; a Poisson(``alpha / N``) number) get a
   reversible-jump birth or death (Geyer & Moller 1994): a birth proposes ``theta*`` from
   ``q = (p0 + q_w) / 2``, half the prior and half the MNIW posterior given a random window of the
   demo (the data-driven proposal of Fox et al. 2011 and Hughes et al. 2012), and is accepted with
   ``p(y_i | f+) / p(y_i | f) * (alpha / N) / (n + 1) * p0(theta*) / q(theta*)``; a death of one of
   the ``n`` unique features, chosen uniformly, uses the inverse ratio;
3. ``z^(i)`` is drawn in one block by forward filtering, backward sampling (:func:`.kernels.ffbs`);

then, for all demos: ``theta_k`` from its MNIW posterior given the frames in mode ``k``;
``eta^(i)`` through ``pi_j ~ Dir(gamma + kappa [j = k] + n_jk)`` over the active modes times an
independent ``Gamma(sum_k (gamma + kappa [j = k]), 1)`` total (the normalised Gamma
representation, Fox et al. 2011, Sec. 5), inactive entries from the prior; ``alpha`` from its
conjugate ``Gamma(a + K+, b + H_N)`` (``H_N`` the harmonic number); ``gamma`` and ``kappa`` by
random-walk MH on the log scale.

A chain is fully determined by its seed: all randomness comes from one
``numpy.random.Generator``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.special import gammaln

from lfdkit.segment.bparhmm import kernels
from lfdkit.segment.bparhmm.mniw import MNIW, solve_triangular, stats
from lfdkit.segment.bparhmm.splitmerge import (
    collapsed_score,
    explicit_merge_split,
    log_ibp,
    split_merge_sweep,
)

__all__ = ["ChainResult", "Data", "SamplerConfig", "loglik_matrix", "run_chain"]

_LOG2PI = math.log(2.0 * math.pi)


@dataclass
class SamplerConfig:
    """Parameters of the model and of the sampler (see :class:`..BPARHMM` for their meaning)."""

    n_iter: int = 1000
    alpha: float = 1.0
    gamma: float = 1.0
    kappa: float = 25.0
    birth_window: int = 20
    init_features: int = 1
    n_split_merge: int = 10
    n_explicit_merge: int = 0
    resample_hyper: bool = True
    hyper_prior: tuple[float, float, float, float, float, float] = (1.0, 1.0, 1.0, 1.0,
                                                                      1.0, 0.01)


@dataclass
class Data:
    """The preprocessed AR pairs of every demo: ``D[i] = [Y_i X_i] (n_i, d + m)``."""

    D: list[np.ndarray]
    d: int
    m: int
    prior: MNIW

    @property
    def offsets(self) -> np.ndarray:
        return np.concatenate([[0], np.cumsum([len(x) for x in self.D])]).astype(np.int64)


@dataclass
class ChainResult:
    """What a chain hands back: its final state, and its traces per iteration."""

    seed: int
    A: np.ndarray
    C: np.ndarray
    F: np.ndarray
    eta: list[np.ndarray]
    z: list[np.ndarray]
    hyper: dict[str, float]
    loglik: np.ndarray
    score: np.ndarray
    n_modes: np.ndarray
    seconds: float
    cpu_seconds: float
    collapsed: float
    accept: dict[str, list[int]] = field(default_factory=dict)


def loglik_matrix(D: np.ndarray, A: np.ndarray, C: np.ndarray, d: int,
                  chunk: int = 2048, out: np.ndarray | None = None) -> np.ndarray:
    """Per-frame log-likelihood ``(n, K)`` of rows ``D = [Y X] (n, d + m)`` under modes
    ``A (K, d, m)``, ``chol(Sigma) C (K, d, d)``: ``log N(y_t; A_k x_t, Sigma_k)``.

    With ``W_k = C_k^-1`` the whitened residual ``W_k (y - A_k x)`` is
    ``[y x] [W_k'; -(W_k A_k)']``,
    so all modes take one matrix product (computed in chunks of rows to bound memory). ``out``
    ``(n, K)``, when given, receives the result.
    """
    K = A.shape[0]
    n = D.shape[0]
    if K == 0:
        return np.zeros((n, 0))
    eye = np.eye(d)
    blocks = []
    half_logdet = np.empty(K)
    for k in range(K):
        W = solve_triangular(C[k], eye, lower=True)
        blocks.append(np.concatenate([W.T, -(W @ A[k]).T], axis=0))
        half_logdet[k] = np.sum(np.log(np.diag(C[k])))
    B = np.concatenate(blocks, axis=1)  # (d + m, K d)
    const = -half_logdet - 0.5 * d * _LOG2PI
    out = np.empty((n, K)) if out is None else out
    for s in range(0, n, chunk):
        Z = D[s:s + chunk] @ B
        Z *= Z
        out[s:s + chunk] = -0.5 * Z.reshape(len(Z), K, d).sum(axis=2) + const
    return out


def _capacity(K: int) -> int:
    return K + max(8, K // 4)


class _Chain:
    def __init__(self, data: Data, cfg: SamplerConfig, rng: np.random.Generator) -> None:
        self.data, self.cfg, self.rng = data, cfg, rng
        self.N = len(data.D)
        self.off = data.offsets
        self.Dall = np.concatenate(data.D, axis=0)
        self.alpha, self.gamma, self.kappa = cfg.alpha, cfg.gamma, cfg.kappa
        self.acc = {"flip": [0, 0], "birth": [0, 0], "death": [0, 0], "hyper": [0, 0],
                    "split": [0, 0], "merge": [0, 0],
                    "xsplit": [0, 0], "xmerge": [0, 0]}
        d, m = data.d, data.m
        self.A = np.zeros((0, d, m))
        self.C = np.zeros((0, d, d))
        self.F = np.zeros((self.N, 0), dtype=bool)
        self.eta: list[np.ndarray] = [np.zeros((0, 0)) for _ in range(self.N)]
        self.z: list[np.ndarray] = []
        # initial state: each demo cut into init_features blocks, one unique mode per block
        for i, Di in enumerate(data.D):
            n = len(Di)
            nb = max(1, min(cfg.init_features, n))
            edges = np.linspace(0, n, nb + 1).astype(int)
            zi = np.empty(n, dtype=np.int64)
            for b in range(nb):
                seg = Di[edges[b]:edges[b + 1]]
                A, C = data.prior.posterior(stats(seg[:, :d], seg[:, d:]), len(seg)).sample(rng)
                k = self._add_feature(A, C)
                self.F[i, k] = True
                zi[edges[b]:edges[b + 1]] = k
            self.z.append(zi)
        self._Lbuf = np.empty((len(self.Dall), 0))
        self._compute_L()

    # -------------------------------------------------------------- bookkeeping
    @property
    def L(self) -> np.ndarray:
        """``(n_total, K)`` per-frame log-likelihood of every mode: a view of a buffer with
        spare columns, so that births and deaths do not copy it."""
        return self._Lbuf[:, :self.A.shape[0]]

    def _compute_L(self) -> None:
        K = self.A.shape[0]
        if self._Lbuf.shape[1] < K:
            self._Lbuf = np.empty((len(self.Dall), _capacity(K)))
        loglik_matrix(self.Dall, self.A, self.C, self.data.d, out=self._Lbuf[:, :K])

    def _push_L(self, col: np.ndarray) -> None:
        """Store the column of the mode just appended (``A`` already has it)."""
        K = self.A.shape[0]
        if self._Lbuf.shape[1] < K:
            buf = np.empty((len(self.Dall), _capacity(K)))
            buf[:, :K - 1] = self._Lbuf[:, :K - 1]
            self._Lbuf = buf
        self._Lbuf[:, K - 1] = col

    def _prior_eta(self, shape: tuple[int, ...]) -> np.ndarray:
        return self.rng.gamma(self.gamma, 1.0, size=shape)

    def _add_feature(self, A: np.ndarray, C: np.ndarray, eta_i: tuple[int, np.ndarray] | None
                     = None) -> int:
        K = self.A.shape[0]
        self.A = np.concatenate([self.A, A[None]], axis=0)
        self.C = np.concatenate([self.C, C[None]], axis=0)
        self.F = np.concatenate([self.F, np.zeros((self.N, 1), dtype=bool)], axis=1)
        for j in range(self.N):
            if eta_i is not None and eta_i[0] == j:
                self.eta[j] = eta_i[1]
                continue
            e = np.empty((K + 1, K + 1))
            e[:K, :K] = self.eta[j]
            e[K, :] = self._prior_eta(K + 1)
            e[:K, K] = self._prior_eta(K)
            e[K, K] += self.rng.gamma(self.kappa) if self.kappa > 0 else 0.0
            self.eta[j] = e
        return K

    def _remove_feature(self, k: int) -> None:
        K = self.A.shape[0]
        self._Lbuf[:, k:K - 1] = self._Lbuf[:, k + 1:K]
        self.A = np.delete(self.A, k, axis=0)
        self.C = np.delete(self.C, k, axis=0)
        self.F = np.delete(self.F, k, axis=1)
        for j in range(self.N):
            self.eta[j] = np.delete(np.delete(self.eta[j], k, axis=0), k, axis=1)
            zj = self.z[j]
            zj[zj > k] -= 1

    def _Li(self, i: int) -> np.ndarray:
        return self.L[self.off[i]:self.off[i + 1]]

    def _extend_eta(self, e: np.ndarray) -> np.ndarray:
        K = e.shape[0]
        out = np.empty((K + 1, K + 1))
        out[:K, :K] = e
        out[K, :] = self._prior_eta(K + 1)
        out[:K, K] = self._prior_eta(K)
        out[K, K] += self.rng.gamma(self.kappa) if self.kappa > 0 else 0.0
        return out

    # ------------------------------------------------------------------ moves
    def _window_posterior(self, i: int) -> MNIW:
        Di = self.data.D[i]
        n = len(Di)
        w = min(self.cfg.birth_window, n)
        s = int(self.rng.integers(0, n - w + 1))
        seg = Di[s:s + w]
        d = self.data.d
        return self.data.prior.posterior(stats(seg[:, :d], seg[:, d:]), w)

    def _log_q_over_p(self, qw: MNIW, A: np.ndarray, C: np.ndarray) -> tuple[float, float]:
        lp = self.data.prior.logpdf(A, C)
        lqw = qw.logpdf(A, C)
        lq = np.logaddexp(lp, lqw) - math.log(2.0)
        return lq, lp

    def _sweep_demo(self, i: int) -> None:
        rng, N = self.rng, self.N
        Li = self._Li(i)
        fi = self.F[i]
        cur = kernels.forward_loglik(Li, self.eta[i], np.flatnonzero(fi))
        m_other = self.F.sum(axis=0) - fi
        # 1. shared features
        for k in rng.permutation(np.flatnonzero(m_other > 0)):
            on = not fi[k]
            if not on and fi.sum() == 1:
                continue
            prop = fi.copy()
            prop[k] = on
            new = kernels.forward_loglik(Li, self.eta[i], np.flatnonzero(prop))
            mk = m_other[k]
            lprior = math.log(mk / (N - mk)) if mk < N else math.inf
            lr = new - cur + (lprior if on else -lprior)
            self.acc["flip"][1] += 1
            if math.log(rng.random()) < lr:
                fi[k] = on
                cur = new
                self.acc["flip"][0] += 1
        # 2. unique features: birth or death
        lam = self.alpha / N
        unique = np.flatnonzero(fi & (m_other == 0))
        if rng.random() < 0.5:
            qw = self._window_posterior(i)
            if rng.random() < 0.5:
                A, C = self.data.prior.sample(rng)
            else:
                A, C = qw.sample(rng)
            lq, lp = self._log_q_over_p(qw, A, C)
            Di = self.data.D[i]
            col = loglik_matrix(Di, A[None], C[None], self.data.d)
            Lp = np.concatenate([Li, col], axis=1)
            ep = self._extend_eta(self.eta[i])
            K = self.A.shape[0]
            act = np.append(np.flatnonzero(fi), K)
            new = kernels.forward_loglik(Lp, ep, act)
            lr = new - cur + math.log(lam / (len(unique) + 1)) + lp - lq
            self.acc["birth"][1] += 1
            if math.log(rng.random()) < lr:
                self.acc["birth"][0] += 1
                k = self._add_feature(A, C, (i, ep))
                self.F[i, k] = True
                self._push_L(loglik_matrix(self.Dall, A[None], C[None], self.data.d)[:, 0])
                cur = new
        elif len(unique) and fi.sum() > 1:
            k = int(unique[rng.integers(len(unique))])
            qw = self._window_posterior(i)
            lq, lp = self._log_q_over_p(qw, self.A[k], self.C[k])
            prop = fi.copy()
            prop[k] = False
            new = kernels.forward_loglik(Li, self.eta[i], np.flatnonzero(prop))
            lr = new - cur + math.log(len(unique) / lam) + lq - lp
            self.acc["death"][1] += 1
            if math.log(rng.random()) < lr:
                self.acc["death"][0] += 1
                fi[k] = False
                self._remove_feature(k)
                cur = new
        # 3. blocked state sequence
        self._draw_z(i, rng)

    def _draw_z(self, i: int, rng: np.random.Generator) -> None:
        """Demo ``i``'s state sequence drawn by forward filtering, backward sampling over its
        active modes."""
        Li = self._Li(i)
        self.z[i] = kernels.ffbs(Li, self.eta[i], np.flatnonzero(self.F[i]), rng.random(len(Li)))

    def _update_theta(self) -> None:
        d, K = self.data.d, self.A.shape[0]
        zall = np.concatenate(self.z)
        order = np.argsort(zall, kind="stable")
        counts = np.bincount(zall, minlength=K)
        starts = np.concatenate([[0], np.cumsum(counts)])
        Ds = self.Dall[order]
        for k in range(K):
            seg = Ds[starts[k]:starts[k + 1]]
            post = self.data.prior.posterior(seg.T @ seg, len(seg))
            self.A[k], self.C[k] = post.sample(self.rng)
        del d
        self._compute_L()

    def _update_eta(self) -> None:
        rng, g, kp = self.rng, self.gamma, self.kappa
        K = self.A.shape[0]
        for i in range(self.N):
            e = rng.gamma(g, 1.0, size=(K, K))
            if kp > 0:
                e[np.diag_indices(K)] += rng.gamma(kp, 1.0, size=K)
            act = np.flatnonzero(self.F[i])
            zi = self.z[i]
            if len(act):
                pos = np.full(K, -1)
                pos[act] = np.arange(len(act))
                Ka = len(act)
                cnt = np.zeros((Ka, Ka))
                if len(zi) > 1:
                    np.add.at(cnt, (pos[zi[:-1]], pos[zi[1:]]), 1.0)
                conc = cnt + g
                conc[np.diag_indices(Ka)] += kp
                pi = rng.gamma(conc)
                pi /= pi.sum(axis=1, keepdims=True)
                tot = rng.gamma(Ka * g + kp, 1.0, size=Ka)
                e[np.ix_(act, act)] = np.maximum(pi * tot[:, None], 1e-300)
            self.eta[i] = e

    def _update_hyper(self) -> None:
        a_a, b_a, a_g, b_g, a_k, b_k = self.cfg.hyper_prior
        K = self.A.shape[0]
        H = float(np.sum(1.0 / np.arange(1, self.N + 1)))
        self.alpha = float(self.rng.gamma(a_a + K, 1.0 / (b_a + H)))
        s_off = s_diag = 0.0
        n_off = n_diag = 0
        for e in self.eta:
            le = np.log(e)
            tr = float(np.trace(le))
            s_diag += tr
            s_off += float(le.sum()) - tr
            n_diag += e.shape[0]
            n_off += e.shape[0] * (e.shape[0] - 1)

        def logp(g: float, kp: float) -> float:
            return ((g - 1) * s_off - n_off * gammaln(g) + (g + kp - 1) * s_diag
                    - n_diag * gammaln(g + kp) + (a_g - 1) * math.log(g) - b_g * g
                    + (a_k - 1) * math.log(kp) - b_k * kp)

        for _ in range(5):
            g2 = self.gamma * math.exp(0.2 * self.rng.standard_normal())
            k2 = self.kappa * math.exp(0.2 * self.rng.standard_normal())
            lr = logp(g2, k2) - logp(self.gamma, self.kappa) + math.log(g2 * k2 /
                                                                          (self.gamma * self.kappa))
            self.acc["hyper"][1] += 1
            if math.log(self.rng.random()) < lr:
                self.gamma, self.kappa = g2, k2
                self.acc["hyper"][0] += 1

    # ----------------------------------------------------------------- scores
    def loglik(self) -> float:
        return float(sum(kernels.forward_loglik(self._Li(i), self.eta[i],
                                                np.flatnonzero(self.F[i]))
                         for i in range(self.N)))

    def log_prior(self) -> float:
        """``log p(theta) + log p(F | alpha)`` (IBP over unordered features)."""
        lp = sum(self.data.prior.logpdf(self.A[k], self.C[k]) for k in range(self.A.shape[0]))
        return float(lp + log_ibp(self.F, self.alpha))

    def step(self) -> None:
        for i in range(self.N):
            self._sweep_demo(i)
        split_merge_sweep(self, self.cfg.n_split_merge)
        self._update_theta()
        self._update_eta()
        for _ in range(self.cfg.n_explicit_merge):
            explicit_merge_split(self)
        if self.cfg.resample_hyper:
            self._update_hyper()


def run_chain(data: Data, cfg: SamplerConfig, seed: int | np.random.SeedSequence,
              callback: Callable[[int, float, int], None] | None = None) -> ChainResult:
    """Run one chain of ``cfg.n_iter`` iterations from ``seed``; ``callback(it, loglik, K)``
    is called after every iteration."""
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    rng = np.random.default_rng(ss)
    t0 = time.perf_counter()
    c0 = time.process_time()
    ch = _Chain(data, cfg, rng)
    ll = np.empty(cfg.n_iter)
    sc = np.empty(cfg.n_iter)
    nm = np.empty(cfg.n_iter, dtype=np.int64)
    best: dict[str, Any] | None = None
    for it in range(cfg.n_iter):
        ch.step()
        ll[it] = ch.loglik()
        sc[it] = ll[it] + ch.log_prior()
        nm[it] = len(np.unique(np.concatenate(ch.z)))
        if best is None or sc[it] >= best["score"]:
            best = {"score": sc[it], "A": ch.A.copy(), "C": ch.C.copy(), "F": ch.F.copy(),
                    "eta": [e.copy() for e in ch.eta], "z": [z.copy() for z in ch.z],
                    "hyper": {"alpha": ch.alpha, "gamma": ch.gamma, "kappa": ch.kappa}}
        if callback is not None:
            callback(it, float(ll[it]), int(nm[it]))
    if best is None:  # n_iter == 0
        best = {"A": ch.A, "C": ch.C, "F": ch.F, "eta": ch.eta, "z": ch.z,
                "hyper": {"alpha": ch.alpha, "gamma": ch.gamma, "kappa": ch.kappa}}
    h = best["hyper"]
    coll = collapsed_score(data.D, data.prior, best["z"], best["F"], h["alpha"], h["gamma"],
                           h["kappa"])
    return ChainResult(int(ss.entropy if isinstance(ss.entropy, int) else 0), best["A"],
                       best["C"], best["F"], best["eta"], best["z"], best["hyper"], ll, sc, nm,
                       time.perf_counter() - t0, time.process_time() - c0, coll, ch.acc)
