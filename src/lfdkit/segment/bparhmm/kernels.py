"""HMM recursions of the BP-AR-HMM: forward log-likelihood, forward-filter backward-sample, Viterbi.

Every kernel takes the per-frame log-likelihoods ``L (T, K)`` of *all* modes, the transition
weights ``eta (K, K)`` of one demonstration and the indices ``act (Ka,)`` of the modes its feature
vector switches on; the transition matrix is ``pi_jk = eta_jk / sum_{l in act} eta_jl`` over
``j, k in act`` and the initial distribution is uniform over ``act`` (Fox et al. 2009, Sec. 3).

The forward recursion (Rabiner 1989, eq. 19-20) is run in log space with one scale per frame:
``alpha_t = (alpha_{t-1} pi) * exp(L_t - max L_t) / c_t``, so that
``log p(y) = sum_t (log c_t + max L_t)`` is exact and no probability under- or overflows.

Each kernel exists twice: compiled with numba (used by default) and in plain NumPy (``_np``
suffix), giving the same numbers up to rounding; ``LFDKIT_NO_NUMBA=1`` selects the NumPy ones.
"""

from __future__ import annotations

import os

import numpy as np

__all__ = ["ffbs", "forward_loglik", "viterbi"]

USE_NUMBA = os.environ.get("LFDKIT_NO_NUMBA", "") in ("", "0")


def _trans(eta: np.ndarray, act: np.ndarray) -> np.ndarray:
    P = eta[np.ix_(act, act)]
    return P / P.sum(axis=1, keepdims=True)


def forward_loglik_np(L: np.ndarray, eta: np.ndarray, act: np.ndarray) -> float:
    """``log p(y_1..T | act, eta, theta)``, the state sequence summed out (NumPy)."""
    P = _trans(eta, act)
    B = L[:, act]
    mx = B.max(axis=1)
    E = np.exp(B - mx[:, None])
    a = E[0] / len(act)
    s = a.sum()
    ll = np.log(s) + mx[0]
    a = a / s
    for t in range(1, B.shape[0]):
        a = (a @ P) * E[t]
        s = a.sum()
        ll += np.log(s) + mx[t]
        a = a / s
    return float(ll)


def ffbs_np(L: np.ndarray, eta: np.ndarray, act: np.ndarray, u: np.ndarray) -> np.ndarray:
    """A draw of the state sequence ``(T,)`` (global mode indices) given everything else.

    ``u (T,)`` are uniforms on [0, 1) that drive the backward sampling (inverse CDF), so that the
    draw is fixed by the caller's random generator.
    """
    P = _trans(eta, act)
    B = L[:, act]
    T, K = B.shape
    E = np.exp(B - B.max(axis=1, keepdims=True))
    al = np.empty((T, K))
    a = E[0] / K
    al[0] = a / a.sum()
    for t in range(1, T):
        a = (al[t - 1] @ P) * E[t]
        al[t] = a / a.sum()
    z = np.empty(T, dtype=np.int64)
    w = al[T - 1]
    z[T - 1] = min(int(np.searchsorted(np.cumsum(w), u[T - 1] * w.sum(), side="right")), K - 1)
    for t in range(T - 2, -1, -1):
        w = al[t] * P[:, z[t + 1]]
        z[t] = min(int(np.searchsorted(np.cumsum(w), u[t] * w.sum(), side="right")), K - 1)
    return act[z]


def viterbi_np(L: np.ndarray, eta: np.ndarray, act: np.ndarray) -> np.ndarray:
    """The most probable state sequence ``(T,)`` (global mode indices)."""
    lP = np.log(_trans(eta, act))
    B = L[:, act]
    T, K = B.shape
    back = np.empty((T, K), dtype=np.int64)
    v = B[0] - np.log(K)
    for t in range(1, T):
        cand = v[:, None] + lP
        back[t] = np.argmax(cand, axis=0)
        v = cand[back[t], np.arange(K)] + B[t]
    z = np.empty(T, dtype=np.int64)
    z[T - 1] = int(np.argmax(v))
    for t in range(T - 1, 0, -1):
        z[t - 1] = back[t, z[t]]
    return act[z]


if USE_NUMBA:
    from numba import njit

    @njit(cache=True, nogil=True)
    def _trans_nb(eta, act):  # pragma: no cover - compiled
        K = act.shape[0]
        P = np.empty((K, K))
        for j in range(K):
            s = 0.0
            for k in range(K):
                P[j, k] = eta[act[j], act[k]]
                s += P[j, k]
            for k in range(K):
                P[j, k] /= s
        return P

    @njit(cache=True, nogil=True)
    def _forward_nb(L, eta, act, store):  # pragma: no cover - compiled
        T = L.shape[0]
        K = act.shape[0]
        P = _trans_nb(eta, act)
        al = np.empty((T if store else 1, K))
        a = np.empty(K)
        b = np.empty(K)
        ll = 0.0
        for t in range(T):
            mx = -np.inf
            for k in range(K):
                b[k] = L[t, act[k]]
                if b[k] > mx:
                    mx = b[k]
            s = 0.0
            if t == 0:
                for k in range(K):
                    b[k] = np.exp(b[k] - mx) / K
                    s += b[k]
            else:
                for k in range(K):
                    acc = 0.0
                    for j in range(K):
                        acc += a[j] * P[j, k]
                    b[k] = acc * np.exp(b[k] - mx)
                    s += b[k]
            for k in range(K):
                a[k] = b[k] / s
            if store:
                for k in range(K):
                    al[t, k] = a[k]
            ll += np.log(s) + mx
        return ll, al, P

    @njit(cache=True, nogil=True)
    def _ffbs_nb(L, eta, act, u):  # pragma: no cover - compiled
        T = L.shape[0]
        K = act.shape[0]
        _, al, P = _forward_nb(L, eta, act, True)
        z = np.empty(T, dtype=np.int64)
        w = np.empty(K)
        for t in range(T - 1, -1, -1):
            s = 0.0
            for k in range(K):
                w[k] = al[t, k] if t == T - 1 else al[t, k] * P[k, z[t + 1]]
                s += w[k]
            target = u[t] * s
            c = 0.0
            pick = K - 1
            for k in range(K):
                c += w[k]
                if c > target:
                    pick = k
                    break
            z[t] = pick
        out = np.empty(T, dtype=np.int64)
        for t in range(T):
            out[t] = act[z[t]]
        return out

    @njit(cache=True, nogil=True)
    def _viterbi_nb(L, eta, act):  # pragma: no cover - compiled
        T = L.shape[0]
        K = act.shape[0]
        lP = np.log(_trans_nb(eta, act))
        back = np.empty((T, K), dtype=np.int64)
        v = np.empty(K)
        nv = np.empty(K)
        for k in range(K):
            v[k] = L[0, act[k]] - np.log(K)
        for t in range(1, T):
            for k in range(K):
                best = -np.inf
                arg = 0
                for j in range(K):
                    c = v[j] + lP[j, k]
                    if c > best:
                        best = c
                        arg = j
                back[t, k] = arg
                nv[k] = best + L[t, act[k]]
            for k in range(K):
                v[k] = nv[k]
        z = np.empty(T, dtype=np.int64)
        z[T - 1] = np.argmax(v)
        for t in range(T - 1, 0, -1):
            z[t - 1] = back[t, z[t]]
        out = np.empty(T, dtype=np.int64)
        for t in range(T):
            out[t] = act[z[t]]
        return out


def _args(L: np.ndarray, eta: np.ndarray, act: np.ndarray):
    # L may be a strided view (a column block of the sampler's buffer): numba takes it as is
    return (np.asarray(L, dtype=np.float64), np.ascontiguousarray(eta, dtype=np.float64),
            np.ascontiguousarray(act, dtype=np.int64))


def forward_loglik(L: np.ndarray, eta: np.ndarray, act: np.ndarray) -> float:
    """``log p(y | act, eta, theta)`` (module docstring); ``L (T, K)``, ``eta (K, K)``.

    >>> import numpy as np
    >>> L = np.log(np.full((3, 2), 0.5))
    >>> round(forward_loglik(L, np.ones((2, 2)), np.array([0, 1])), 6)  # 3 log(1/2)
    -2.079442
    """
    if USE_NUMBA:
        return float(_forward_nb(*_args(L, eta, act), False)[0])
    return forward_loglik_np(L, eta, act)


def ffbs(L: np.ndarray, eta: np.ndarray, act: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Blocked draw of the state sequence ``(T,)`` given ``u (T,)`` uniforms (see ``ffbs_np``)."""
    if USE_NUMBA:
        return _ffbs_nb(*_args(L, eta, act), np.ascontiguousarray(u, dtype=np.float64))
    return ffbs_np(L, eta, act, u)


def viterbi(L: np.ndarray, eta: np.ndarray, act: np.ndarray) -> np.ndarray:
    """The most probable state sequence ``(T,)``, global mode indices."""
    if USE_NUMBA:
        return _viterbi_nb(*_args(L, eta, act))
    return viterbi_np(L, eta, act)
