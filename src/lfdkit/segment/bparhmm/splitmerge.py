"""Split-merge moves of the BP-AR-HMM (after Hughes, Fox & Sudderth 2012, Sec. 3).

The move acts on the features ``F`` and the state sequences ``z`` with the AR parameters and the
transition weights integrated out; the sampler redraws both from their full conditionals right
after, so the combination is a valid partially collapsed Gibbs scheme. The target is

    p(y | z) p(z | F) p(F):
    p(y | z)  = prod_k  MNIW marginal likelihood of the frames in mode k   (:mod:`.mniw`)
    p(z | F)  = prod_i 1/|f_i| prod_{j in f_i} DirMult(n^(i)_j. ; gamma + kappa [j = k])
    p(F)      = alpha^K exp(-alpha H_N) prod_k (N - m_k)! (m_k - 1)! / N!   (unordered features)

Items are the *runs* (maximal constant stretches of ``z``). Two runs are picked as anchors: the
first uniformly, the second with probability ``1/2 (R - 1)^-1 + 1/2 softmax_r(s(r1, r) / 10)``,
where ``s(r1, r) = log p(y_r1, y_r) - log p(y_r1) - log p(y_r)`` depends on the two runs' data
only; as a merge keeps the runs (see below), this choice has the same probability in both
directions and cancels from the ratio.

If the anchors share a mode ``m``, propose a split: anchor 1 keeps ``m`` (becoming ``a``),
anchor 2 starts ``b``, and the other runs of ``m`` (in a fixed order) join ``a`` or ``b`` with
probability proportional to their predictive likelihood under each (sequential allocation, Dahl
2005); a demo keeps ``a`` / ``b`` active exactly when it uses them, and a demo with ``m`` active
but unused gets one of {a}, {b}, {a, b} uniformly. Otherwise propose merging the anchors' modes
``a`` and ``b``; the merge is only proposed from states a split can produce (no run of ``a``
next to a run of ``b``; features consistent with the rule above), so that each move has its
reverse. Acceptance is ``min(1, p(s') q(s | s') / (p(s) q(s' | s)))``.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import gammaln

from lfdkit.segment.bparhmm import kernels

__all__ = ["collapsed_score", "explicit_merge_split", "log_ibp", "log_z_given_f", "split_merge",
           "split_merge_sweep"]


def log_ibp(F: np.ndarray, alpha: float) -> float:
    """``log p(F)`` of an IBP with mass ``alpha`` over unordered features, ``F (N, K)`` bool."""
    N, K = F.shape
    m = F.sum(axis=0)
    H = float(np.sum(1.0 / np.arange(1, N + 1)))
    return float(K * math.log(alpha) - alpha * H
                 + np.sum(gammaln(N - m + 1) + gammaln(m) - gammaln(N + 1)))


def log_z_given_f(z: np.ndarray, act: np.ndarray, gamma: float, kappa: float) -> float:
    """``log p(z | f)`` of one demo, the transition weights integrated out (module docstring)."""
    Ka = len(act)
    pos = np.full(int(max(act.max(), z.max())) + 1, -1)
    pos[act] = np.arange(Ka)
    out = -math.log(Ka)
    if len(z) < 2:
        return out
    cnt = np.zeros((Ka, Ka))
    np.add.at(cnt, (pos[z[:-1]], pos[z[1:]]), 1.0)
    conc = np.full((Ka, Ka), gamma)
    conc[np.diag_indices(Ka)] += kappa
    out += float(np.sum(gammaln(conc.sum(axis=1)) - gammaln(conc.sum(axis=1) + cnt.sum(axis=1))))
    out += float(np.sum(gammaln(conc + cnt) - gammaln(conc)))
    return out


def collapsed_score(D: list[np.ndarray], prior, z: list[np.ndarray], F: np.ndarray,
                    alpha: float, gamma: float, kappa: float) -> float:
    """``log p(y | z) + log p(z | F) + log p(F)`` (module docstring) of a sample: AR parameters
    and transition weights integrated out. ``D[i] = [Y_i X_i]``; ``prior`` the MNIW prior."""
    Dall = np.concatenate(D)
    zz = np.concatenate(z)
    out = 0.0
    for k in np.unique(zz):
        seg = Dall[zz == k]
        out += prior.log_marginal(seg.T @ seg, len(seg))
    out += sum(log_z_given_f(zi, np.flatnonzero(F[i]), gamma, kappa) for i, zi in enumerate(z))
    return float(out + log_ibp(F[:, F.any(axis=0)], alpha))


def _runs(z: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """All runs: demo, start, end (exclusive), mode."""
    demo, start, end, mode = [], [], [], []
    for i, zi in enumerate(z):
        cut = np.flatnonzero(zi[1:] != zi[:-1]) + 1
        s = np.concatenate([[0], cut])
        e = np.concatenate([cut, [len(zi)]])
        demo.append(np.full(len(s), i))
        start.append(s)
        end.append(e)
        mode.append(zi[s])
    return (np.concatenate(demo), np.concatenate(start), np.concatenate(end),
            np.concatenate(mode))


def split_merge_sweep(ch, n: int) -> int:
    """``n`` split-merge proposals on the chain ``ch``; returns how many were accepted."""
    acc = 0
    cache = None
    for _ in range(n):
        if cache is None:
            cache = _run_cache(ch)
        if split_merge(ch, cache):
            acc += 1
            cache = None
    return acc


def _run_cache(ch) -> dict:
    rd, rs, re, rm = _runs(ch.z)
    Dall, off = ch.Dall, ch.off
    p = Dall.shape[1]
    ss = np.empty((len(rd), p, p))
    for r in range(len(rd)):
        blk = Dall[off[rd[r]] + rs[r]:off[rd[r]] + re[r]]
        ss[r] = blk.T @ blk
    cnt = (re - rs).astype(float)
    return {"runs": (rd, rs, re, rm), "ss": ss, "n": cnt,
            "ml": ch.data.prior.log_marginal_batch(ss, cnt)}


def split_merge(ch, cache: dict | None = None) -> int:
    """One split-merge proposal on the chain ``ch`` (a ``sampler._Chain``); returns 1 when
    accepted (``ch.z`` and ``ch.F`` changed; ``ch.A``, ``ch.C`` hold placeholders to redraw)."""
    rng = ch.rng
    prior = ch.data.prior
    cache = cache or _run_cache(ch)
    rd, rs, re, rm = cache["runs"]
    R = len(rd)
    if R < 2:
        return 0
    rss, rn, rml = cache["ss"], cache["n"], cache["ml"]
    r1 = int(rng.integers(R))
    sim = prior.log_marginal_batch(rss + rss[r1], rn + rn[r1]) - rml - rml[r1]
    sim[r1] = -np.inf
    w = np.exp((sim - sim.max()) / 10.0)
    pr = 0.5 * w / w.sum() + 0.5 / (R - 1)
    pr[r1] = 0.0
    r2 = int(rng.choice(R, p=pr / pr.sum()))

    def ss_of(idx) -> tuple[np.ndarray, int]:
        idx = list(idx)
        return rss[idx].sum(axis=0), int(rn[idx].sum())

    def ml(ss: tuple[np.ndarray, int]) -> float:
        return prior.log_marginal_fast(ss[0], ss[1])

    g, kp = ch.gamma, ch.kappa
    split = rm[r1] == rm[r2]
    F = ch.F
    K = F.shape[1]
    if split:
        m = int(rm[r1])
        others = [r for r in np.flatnonzero(rm == m) if r != r1 and r != r2]
        ssa, ssb = ss_of([r1]), ss_of([r2])
        in_a = {r1}
        lq = 0.0
        for r in others:
            ssr = ss_of([r])
            la = ml((ssa[0] + ssr[0], ssa[1] + ssr[1])) - ml(ssa)
            lb = ml((ssb[0] + ssr[0], ssb[1] + ssr[1])) - ml(ssb)
            pa = 1.0 / (1.0 + math.exp(min(700.0, lb - la)))
            if rng.random() < pa:
                in_a.add(r)
                ssa = (ssa[0] + ssr[0], ssa[1] + ssr[1])
                lq += math.log(max(pa, 1e-300))
            else:
                ssb = (ssb[0] + ssr[0], ssb[1] + ssr[1])
                lq += math.log(max(1.0 - pa, 1e-300))
        ssm = (ssa[0] + ssb[0], ssa[1] + ssb[1])
        b = K
        z_new = [zi.copy() for zi in ch.z]
        for r in [r2, *others]:
            if r not in in_a:
                z_new[rd[r]][rs[r]:re[r]] = b
        F_new = np.concatenate([F, np.zeros((ch.N, 1), dtype=bool)], axis=1)
        for i in np.flatnonzero(F[:, m]):
            ua, ub = bool(np.any(z_new[i] == m)), bool(np.any(z_new[i] == b))
            if not (ua or ub):
                c = int(rng.integers(3))
                ua, ub = c != 1, c != 0
                lq += -math.log(3.0)
            F_new[i, m], F_new[i, b] = ua, ub
        demos = np.flatnonzero(F[:, m])
        lr = (ml(ssa) + ml(ssb) - ml(ssm) + log_ibp(F_new, ch.alpha) - log_ibp(F, ch.alpha)
              + sum(log_z_given_f(z_new[i], np.flatnonzero(F_new[i]), g, kp)
                    - log_z_given_f(ch.z[i], np.flatnonzero(F[i]), g, kp) for i in demos)
              - lq)
        ch.acc["split"][1] += 1
        if math.log(rng.random()) < lr:
            ch.acc["split"][0] += 1
            ch.z = z_new
            ch.F = F_new
            ch.A = np.concatenate([ch.A, ch.A[m:m + 1]], axis=0)
            ch.C = np.concatenate([ch.C, ch.C[m:m + 1]], axis=0)
            for i in range(ch.N):
                ch.eta[i] = ch._extend_eta(ch.eta[i])
            ch._push_L(ch.L[:, m].copy())
            return 1
        return 0
    # merge
    a, b = int(rm[r1]), int(rm[r2])
    # no run of a directly followed by a run of b (or vice versa) within a demo
    nxt = np.append(rd[1:] == rd[:-1], False)
    pairs = nxt & (((rm == a) & (np.roll(rm, -1) == b)) | ((rm == b) & (np.roll(rm, -1) == a)))
    if np.any(pairs):
        return 0
    ua = np.array([np.any(zi == a) for zi in ch.z])
    ub = np.array([np.any(zi == b) for zi in ch.z])
    used = ua | ub
    if np.any(used & ((F[:, a] != ua) | (F[:, b] != ub))):
        return 0
    fm = F[:, a] | F[:, b]
    lq = -math.log(3.0) * int(np.sum(fm & ~used))
    # the reverse split's allocation, anchors r1 -> a, r2 -> b, others in the fixed order
    others = [r for r in np.flatnonzero((rm == a) | (rm == b)) if r != r1 and r != r2]
    ssa, ssb = ss_of([r1]), ss_of([r2])
    for r in others:
        ssr = ss_of([r])
        la = ml((ssa[0] + ssr[0], ssa[1] + ssr[1])) - ml(ssa)
        lb = ml((ssb[0] + ssr[0], ssb[1] + ssr[1])) - ml(ssb)
        pa = 1.0 / (1.0 + math.exp(min(700.0, lb - la)))
        if rm[r] == a:
            ssa = (ssa[0] + ssr[0], ssa[1] + ssr[1])
            lq += math.log(max(pa, 1e-300))
        else:
            ssb = (ssb[0] + ssr[0], ssb[1] + ssr[1])
            lq += math.log(max(1.0 - pa, 1e-300))
    ssm = (ssa[0] + ssb[0], ssa[1] + ssb[1])
    z_new = []
    for zi in ch.z:
        zn = zi.copy()
        zn[zn == b] = a
        zn[zn > b] -= 1
        z_new.append(zn)
    F_new = F.copy()
    F_new[:, a] = fm
    F_new = np.delete(F_new, b, axis=1)
    demos = np.flatnonzero(fm)
    lr = (ml(ssm) - ml(ssa) - ml(ssb) + log_ibp(F_new, ch.alpha) - log_ibp(F, ch.alpha)
          + sum(log_z_given_f(z_new[i], np.flatnonzero(F_new[i]), g, kp)
                - log_z_given_f(ch.z[i], np.flatnonzero(F[i]), g, kp) for i in demos)
          + lq)
    ch.acc["merge"][1] += 1
    if math.log(rng.random()) < lr:
        ch.acc["merge"][0] += 1
        ch.F = F.copy()
        ch.F[:, a] = fm
        for zi in ch.z:
            zi[zi == b] = a
        ch._remove_feature(b)
        return 1
    return 0


def _merge_weights(L: np.ndarray, b: int, extra: np.ndarray | None = None,
                   chunk: int = 4096) -> np.ndarray:
    """``q(a | b)`` over every mode ``a != b``: half uniform, half ``softmax_a S[b, a]``, where
    ``S[b, a]`` is the mean change of log-likelihood when the frames mode ``b`` explains (soft
    responsibilities from ``L (n, K)``, which depends on the AR parameters only) go to ``a``.
    ``extra (n,)``, when given, is one more column of ``L`` (a proposed mode); rows are taken in
    chunks to bound memory."""
    K = L.shape[1] + (extra is not None)
    num = np.zeros(K)
    den = 0.0
    for s in range(0, L.shape[0], chunk):
        blk = L[s:s + chunk]
        if extra is not None:
            blk = np.concatenate([blk, extra[s:s + chunk, None]], axis=1)
        R = np.exp(blk - blk.max(axis=1, keepdims=True))
        w = R[:, b] / R.sum(axis=1)
        num += w @ blk
        den += float(w.sum())
    S = num / max(den, 1e-300)
    S = S - S[b]
    S[b] = -np.inf
    e = np.exp(S - S.max())
    q = 0.5 * e / e.sum() + 0.5 / (K - 1)
    q[b] = 0.0
    return q


def explicit_merge_split(ch) -> int:
    """A merge or split with the state sequences summed out (forward recursion) and the AR
    parameters explicit, so that modes that alternate (``a b a b``, which the run-level move
    cannot merge) can still merge.

    Merge (probability 1/2): pick ``b`` uniformly and ``a`` from :func:`_merge_weights`; ``a``
    keeps its parameters, takes ``f_a | f_b``, and ``b`` is deleted. Split: pick ``m``
    uniformly; a new mode ``b`` gets parameters from the birth proposal ``q`` (prior / window
    posterior mixture), transition weights from the prior, and every demo with ``m`` on gets one
    of {m}, {b}, {m, b} uniformly. The merge's ratio is

        prod_i p(y_i | s') / p(y_i | s) * p(F') / p(F) * q(theta_b) / p0(theta_b)
        * 3^-n * (1 / (K - 1)) / (q(a | b) / K)

    over the ``n`` demos that have ``a`` or ``b``; the split's is its inverse. Affected demos'
    state sequences are then redrawn (blocked Gibbs).
    """
    rng = ch.rng
    K = ch.A.shape[0]
    N = ch.N
    F = ch.F
    if rng.random() < 0.5:
        if K < 2:
            return 0
        b = int(rng.integers(K))
        qa = _merge_weights(ch.L, b)
        a = int(rng.choice(K, p=qa / qa.sum()))
        aff = np.flatnonzero(F[:, a] | F[:, b])
        F_new = F.copy()
        F_new[:, a] = F[:, a] | F[:, b]
        F_new[:, b] = False
        ll = 0.0
        for i in aff:
            Li = ch._Li(i)
            ll += (kernels.forward_loglik(Li, ch.eta[i], np.flatnonzero(F_new[i]))
                   - kernels.forward_loglik(Li, ch.eta[i], np.flatnonzero(F[i])))
        qw = ch._window_posterior(int(rng.integers(N)))
        lq, lp = ch._log_q_over_p(qw, ch.A[b], ch.C[b])
        lr = (ll + log_ibp(np.delete(F_new, b, axis=1), ch.alpha) - log_ibp(F, ch.alpha)
              + lq - lp - len(aff) * math.log(3.0) - math.log(K - 1)
              - math.log(qa[a] / qa.sum() / K))
        ch.acc["xmerge"][1] += 1
        if math.log(rng.random()) < lr:
            ch.acc["xmerge"][0] += 1
            ch.F = F_new
            for i in aff:
                ch.z[i][ch.z[i] == b] = a
            ch._remove_feature(b)
            for i in aff:
                ch._draw_z(i, rng)
            return 1
        return 0
    # split
    if K < 1:
        return 0
    m = int(rng.integers(K))
    aff = np.flatnonzero(F[:, m])
    qw = ch._window_posterior(int(rng.integers(N)))
    if rng.random() < 0.5:
        A, C = ch.data.prior.sample(rng)
    else:
        A, C = qw.sample(rng)
    lq, lp = ch._log_q_over_p(qw, A, C)
    choice = rng.integers(3, size=len(aff))  # 0: {m}, 1: {b}, 2: {m, b}
    if not np.any(choice != 0) or not np.any(choice != 1):
        return 0  # b or m would be used by no demo
    F_new = np.concatenate([F, np.zeros((N, 1), dtype=bool)], axis=1)
    F_new[aff, m] = choice != 1
    F_new[aff, K] = choice != 0
    from lfdkit.segment.bparhmm.sampler import loglik_matrix

    col = loglik_matrix(ch.Dall, A[None], C[None], ch.data.d)[:, 0]
    eta_new = [ch._extend_eta(e) for e in ch.eta]
    ll = 0.0
    for i in aff:
        Li = ch._Li(i)
        Lp = np.concatenate([Li, col[ch.off[i]:ch.off[i + 1], None]], axis=1)
        ll += (kernels.forward_loglik(Lp, eta_new[i], np.flatnonzero(F_new[i]))
               - kernels.forward_loglik(Li, ch.eta[i], np.flatnonzero(F[i])))
    qa = _merge_weights(ch.L, K, extra=col)
    lr = (ll + log_ibp(F_new, ch.alpha) - log_ibp(F, ch.alpha) + lp - lq
          + len(aff) * math.log(3.0) + math.log(qa[m] / qa.sum() / (K + 1)) + math.log(K))
    ch.acc["xsplit"][1] += 1
    if math.log(rng.random()) < lr:
        ch.acc["xsplit"][0] += 1
        ch.A = np.concatenate([ch.A, A[None]], axis=0)
        ch.C = np.concatenate([ch.C, C[None]], axis=0)
        ch.F = F_new
        ch.eta = eta_new
        ch._push_L(col)
        for i in aff:
            ch._draw_z(i, rng)
        return 1
    return 0
