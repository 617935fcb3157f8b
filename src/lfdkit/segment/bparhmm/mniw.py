"""Matrix-normal inverse-Wishart (MNIW) prior of a vector-AR mode, its conjugate update.

Notation (Fox et al. 2011, Sec. 4; Fox 2009 thesis, App. F). A mode is ``theta = (A, Sigma)``
with ``y_t = A x_t + e_t``, ``e_t ~ N(0, Sigma)``; ``y_t`` is ``(d,)``, ``x_t`` the lagged
observations ``(m,)`` (``m = d r``). The prior is

    Sigma ~ IW(nu0, S0),    A | Sigma ~ MN(M0, Sigma, K0^-1)

i.e. ``vec(A) ~ N(vec(M0), K0^-1 (x) Sigma)``. Given ``n`` pairs stacked as rows of ``Y (n, d)``
and ``X (n, m)``, with

    S_xx = X'X + K0,   S_yx = Y'X + M0 K0,   S_yy = Y'Y + M0 K0 M0',
    S_y|x = S_yy - S_yx S_xx^-1 S_yx',

the posterior is ``Sigma | Y ~ IW(nu0 + n, S0 + S_y|x)``,
``A | Sigma, Y ~ MN(S_yx S_xx^-1, Sigma, S_xx^-1)`` and the marginal likelihood is

    log p(Y | X) = -n d / 2 log(pi) + d / 2 (log|K0| - log|S_xx|)
                   + nu0 / 2 log|S0| - nu_n / 2 log|S_n| + log G_d(nu_n / 2) - log G_d(nu0 / 2).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy.linalg.lapack import dtrtrs
from scipy.special import multigammaln

__all__ = ["MNIW", "log_marginal_kernel", "stats"]

_LOG2PI = float(np.log(2.0 * np.pi))
_USE_NUMBA = os.environ.get("LFDKIT_NO_NUMBA", "") in ("", "0")


def _log_marginal_py(ss, n, G0, m, nu0, const):
    """``log p(Y | X)`` from one Cholesky factorisation.

    With ``X`` ordered first, ``G = P (ss + G0) P'`` is ``[[S_xx, S_yx'], [S_yx, S_yy + S0]]``
    and its Cholesky factor's diagonal gives ``log|S_xx|`` (first ``m`` entries) and
    ``log|S_n|`` (the last ``d``: the Schur complement ``S0 + S_y|x``).
    """
    p = ss.shape[0]
    d = p - m
    G = np.empty((p, p))
    for a in range(p):
        ia = a + d if a < m else a - m
        for b in range(p):
            ib = b + d if b < m else b - m
            G[a, b] = ss[ia, ib] + G0[ia, ib]
    ldx = 0.0
    ldn = 0.0
    for j in range(p):
        s = G[j, j]
        for k in range(j):
            s -= G[j, k] * G[j, k]
        if s <= 0.0:
            return -np.inf
        r = math.sqrt(s)
        G[j, j] = r
        if j < m:
            ldx += 2.0 * math.log(r)
        else:
            ldn += 2.0 * math.log(r)
        for i in range(j + 1, p):
            t = G[i, j]
            for k in range(j):
                t -= G[i, k] * G[j, k]
            G[i, j] = t / r
    nun = nu0 + n
    lg = 0.0
    for j in range(d):
        lg += math.lgamma(0.5 * nun - 0.5 * j)
    return const - 0.5 * n * d * math.log(math.pi) - 0.5 * d * ldx - 0.5 * nun * ldn + lg


def _log_marginal_batch_py(ss, n, G0, m, nu0, const):
    out = np.empty(ss.shape[0])
    for i in range(ss.shape[0]):
        out[i] = log_marginal_kernel(ss[i], n[i], G0, m, nu0, const)
    return out


if _USE_NUMBA:
    from numba import njit

    log_marginal_kernel = njit(cache=True, nogil=True)(_log_marginal_py)
    log_marginal_batch_kernel = njit(cache=True, nogil=True)(_log_marginal_batch_py)
else:
    log_marginal_kernel = _log_marginal_py
    log_marginal_batch_kernel = _log_marginal_batch_py


def solve_triangular(a: np.ndarray, b: np.ndarray, lower: bool = True,
                     trans: str = "N") -> np.ndarray:
    """``a^-1 b`` (or ``a^-T b`` with ``trans="T"``) for triangular ``a``: LAPACK ``dtrtrs``
    directly, without scipy.linalg's per-call checks (these matrices are tiny)."""
    x, info = dtrtrs(a, b, lower=int(lower), trans=1 if trans == "T" else 0)
    if info != 0:
        raise np.linalg.LinAlgError(f"singular triangular matrix (dtrtrs info {info})")
    return x


def _logdet_chol(c: np.ndarray) -> float:
    return 2.0 * float(np.sum(np.log(np.diag(c))))


def stats(Y: np.ndarray, X: np.ndarray) -> np.ndarray:
    """Sufficient statistics ``[Y X]'[Y X]`` ``(d + m, d + m)`` of ``Y (n, d)``, ``X (n, m)``."""
    D = np.concatenate([Y, X], axis=1)
    return D.T @ D


@dataclass(frozen=True)
class MNIW:
    """A matrix-normal inverse-Wishart distribution over ``(A (d, m), Sigma (d, d))``.

    Attributes
    ----------
    M : ``(d, m)`` mean of ``A``.
    K : ``(m, m)`` column precision of ``A`` (``A | Sigma ~ MN(M, Sigma, K^-1)``).
    nu : degrees of freedom of the inverse Wishart, ``> d - 1``.
    S : ``(d, d)`` scale of the inverse Wishart.
    """

    M: np.ndarray
    K: np.ndarray
    nu: float
    S: np.ndarray

    @property
    def d(self) -> int:
        return int(self.M.shape[0])

    @property
    def m(self) -> int:
        return int(self.M.shape[1])

    @cached_property
    def _g0(self) -> np.ndarray:
        """The prior's share of ``[Y X]'[Y X]``: ``[[M K M' + S0, M K], [K M', K]]``."""
        MK = self.M @ self.K
        return np.block([[MK @ self.M.T + self.S, MK], [MK.T, self.K]])

    @cached_property
    def _lmvg(self) -> float:
        return float(multigammaln(0.5 * self.nu, self.d))

    @cached_property
    def _ml_const(self) -> float:
        d = self.d
        lg0 = float(multigammaln(0.5 * self.nu, d))
        return float(0.5 * d * np.linalg.slogdet(self.K)[1]
                     + 0.5 * self.nu * np.linalg.slogdet(self.S)[1]
                     + 0.25 * d * (d - 1) * np.log(np.pi) - lg0)

    def log_marginal_fast(self, ss: np.ndarray, n: float) -> float:
        """:meth:`log_marginal` by one compiled Cholesky factorisation (same number)."""
        return float(log_marginal_kernel(np.ascontiguousarray(ss, dtype=np.float64), float(n),
                                         self._g0, self.m, float(self.nu), self._ml_const))

    def log_marginal_batch(self, ss: np.ndarray, n: np.ndarray) -> np.ndarray:
        """:meth:`log_marginal_fast` of each of ``ss (B, p, p)`` with counts ``n (B,)``."""
        return log_marginal_batch_kernel(np.ascontiguousarray(ss, dtype=np.float64),
                                         np.ascontiguousarray(n, dtype=np.float64), self._g0,
                                         self.m, float(self.nu), self._ml_const)

    def posterior(self, ss: np.ndarray, n: float) -> MNIW:
        """The posterior after ``n`` pairs with sufficient statistics ``ss`` (see :func:`stats`)."""
        d = self.d
        syy, syx, sxx = ss[:d, :d], ss[:d, d:], ss[d:, d:]
        MK = self.M @ self.K
        Sxx = sxx + self.K
        Syx = syx + MK
        Syy = syy + MK @ self.M.T
        c = np.linalg.cholesky(Sxx)
        # Mn = Syx Sxx^-1 through the Cholesky factor
        Mn = solve_triangular(c, solve_triangular(c, Syx.T, lower=True), lower=True,
                              trans="T").T
        Syx_ = Syy - Mn @ Syx.T
        Sn = self.S + 0.5 * (Syx_ + Syx_.T)
        return MNIW(Mn, Sxx, self.nu + n, Sn)

    def log_marginal(self, ss: np.ndarray, n: float) -> float:
        """``log p(Y | X)`` of the data summarised by ``ss``, ``n`` (module docstring)."""
        post = self.posterior(ss, n)
        d = self.d
        ck0, ckn = np.linalg.cholesky(self.K), np.linalg.cholesky(post.K)
        cs0, csn = np.linalg.cholesky(self.S), np.linalg.cholesky(post.S)
        return float(-0.5 * n * d * np.log(np.pi)
                     + 0.5 * d * (_logdet_chol(ck0) - _logdet_chol(ckn))
                     + 0.5 * self.nu * _logdet_chol(cs0) - 0.5 * post.nu * _logdet_chol(csn)
                     + multigammaln(0.5 * post.nu, d) - multigammaln(0.5 * self.nu, d))

    def sample(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """One draw ``(A (d, m), chol(Sigma) (d, d) lower)``.

        ``Sigma^-1 ~ Wishart(nu, S^-1)`` by the Bartlett decomposition: with ``S = U U'`` and
        ``B`` lower triangular (``B_ii^2 ~ chi2(nu - i)``, ``B_ij ~ N(0, 1)`` below the diagonal),
        ``Sigma = (U B^-T)(U B^-T)'``. Then ``A = M + chol(Sigma) Z chol(K)^-1`` with ``Z (d, m)``
        standard normal.
        """
        d, m = self.d, self.m
        B = np.zeros((d, d))
        B[np.diag_indices(d)] = np.sqrt(rng.chisquare(self.nu - np.arange(d)))
        il = np.tril_indices(d, -1)
        B[il] = rng.standard_normal(len(il[0]))
        U = np.linalg.cholesky(self.S)
        F = solve_triangular(B, U.T, lower=True).T  # U B^-T
        sig = F @ F.T
        cs = np.linalg.cholesky(0.5 * (sig + sig.T))
        ck = np.linalg.cholesky(self.K)
        Z = rng.standard_normal((d, m))
        A = self.M + cs @ solve_triangular(ck, Z.T, lower=True, trans="T").T
        return A, cs

    def logpdf(self, A: np.ndarray, cs: np.ndarray) -> float:
        """``log p(A, Sigma)`` with ``cs = chol(Sigma)`` (lower)."""
        d, m = self.d, self.m
        ldS = _logdet_chol(cs)
        cS = np.linalg.cholesky(self.S)
        w = solve_triangular(cs, cS, lower=True)  # tr(S Sigma^-1) = ||cs^-1 cS||^2
        liw = (0.5 * self.nu * _logdet_chol(cS) - 0.5 * self.nu * d * np.log(2.0)
               - self._lmvg - 0.5 * (self.nu + d + 1) * ldS
               - 0.5 * float(np.sum(w * w)))
        ck = np.linalg.cholesky(self.K)
        R = solve_triangular(cs, A - self.M, lower=True) @ ck  # tr(K R' Sig^-1 R)
        lmn = (-0.5 * d * m * _LOG2PI - 0.5 * m * ldS + 0.5 * d * _logdet_chol(ck)
               - 0.5 * float(np.sum(R * R)))
        return float(liw + lmn)
