"""Inner loops of the primitives: a plain NumPy/Python version and the same code compiled by numba.

Both back-ends run the same function body, so they give the same numbers up to floating-point
reassociation; ``tests/primitives`` checks that they agree. ``BACKENDS`` lists what is available
(numba is a core dependency, but a broken install falls back to NumPy rather than failing).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["BACKENDS", "features", "foh_coefficients", "lti_recurrence", "quat_rollout"]


def foh_coefficients(h: np.ndarray, tau: float, k: float
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact discretisation of the critically damped DMP transformation system.

    The open-loop system ``tau dv = -K x - D v + u(t)``, ``tau dx = v``, ``D = 2 sqrt(K)``, is
    ``dz = A z + B u`` with ``z = (x, v)``, ``A = [[0, 1/tau], [-K/tau, -D/tau]]``,
    ``B = (0, 1/tau)``. ``A`` has the double eigenvalue ``-w``, ``w = sqrt(K)/tau``, so
    ``exp(A r) = exp(-w r) (I + r (A + w I))`` in closed form. With ``u`` linear between samples
    (first-order hold) the step of length ``h`` is exact::

        z_{k+1} = Phi z_k + G0 u_k + G1 u_{k+1},
        Phi = exp(A h),  G0 = I1,  G1 = I0 - I1,
        I0 = int_0^h exp(A r) B dr,  I1 = int_0^h exp(A r) B (r/h) dr.

    With ``J_n = int_0^h r^n exp(-w r) dr``: ``I0 = (J1/tau^2, (J0 - w J1)/tau)`` and
    ``I1 = (J2/tau^2, (J1 - w J2)/tau) / h``. For small ``w h`` the ``J_n`` come from their
    power series (no cancellation).

    Parameters
    ----------
    h : (m,) step lengths in seconds.
    tau, k : the temporal scaling (s) and the stiffness ``K``.

    Returns
    -------
    phi (m, 2, 2), g0 (m, 2), g1 (m, 2).
    """
    h = np.asarray(h, dtype=float)
    w = math.sqrt(k) / tau
    a = w * h
    e = np.exp(-a)
    j = np.empty((3, len(h)))
    big = a > 0.1
    ab, eb = a[big], e[big]
    j[0, big] = -np.expm1(-ab) / w
    j[1, big] = (-np.expm1(-ab) - ab * eb) / w**2
    j[2, big] = (2.0 * (-np.expm1(-ab)) - eb * (2.0 * ab + ab * ab)) / w**3
    small = ~big
    if small.any():
        asm, hs = a[small], h[small]
        for n in range(3):
            term = np.ones_like(asm)
            acc = term / (n + 1)
            for i in range(1, 14):
                term = term * (-asm) / i
                acc = acc + term / (n + i + 1)
            j[n, small] = hs ** (n + 1) * acc
    phi = np.empty((len(h), 2, 2))
    phi[:, 0, 0] = e * (1.0 + a)
    phi[:, 0, 1] = e * h / tau
    phi[:, 1, 0] = -e * w * w * tau * h
    phi[:, 1, 1] = e * (1.0 - a)
    i0 = np.stack([j[1] / tau**2, (j[0] - w * j[1]) / tau], axis=1)
    i1 = np.stack([j[2] / tau**2, (j[1] - w * j[2]) / tau], axis=1) / h[:, None]
    return phi, i1, i0 - i1


def _lti_recurrence(phi, g0, g1, u, x0, v0, out_x, out_v):  # pragma: no cover - via wrappers
    """``z_{k+1} = phi_k z_k + g0_k u_k + g1_k u_{k+1}`` for every column of ``u (n, d)``."""
    n, d = u.shape
    x = x0.copy()
    v = v0.copy()
    for j in range(d):
        out_x[0, j] = x[j]
        out_v[0, j] = v[j]
    for k in range(n - 1):
        p00 = phi[k, 0, 0]
        p01 = phi[k, 0, 1]
        p10 = phi[k, 1, 0]
        p11 = phi[k, 1, 1]
        a0 = g0[k, 0]
        a1 = g0[k, 1]
        b0 = g1[k, 0]
        b1 = g1[k, 1]
        for j in range(d):
            xj = x[j]
            vj = v[j]
            uk = u[k, j]
            un = u[k + 1, j]
            x[j] = p00 * xj + p01 * vj + a0 * uk + b0 * un
            v[j] = p10 * xj + p11 * vj + a1 * uk + b1 * un
            out_x[k + 1, j] = x[j]
            out_v[k + 1, j] = v[j]


def _features_numpy(s, centers, widths):
    """``psi_i(s) s / sum_j psi_j(s)`` for ``s (n,)``: ``(n, n_basis)``, vectorised NumPy."""
    s = s[:, None]
    logits = -widths * (s - centers) ** 2
    # normalise in log space: the largest basis is exp(0) = 1, so the sum never underflows
    logits -= logits.max(axis=1, keepdims=True)
    psi = np.exp(logits)
    return psi * (s / psi.sum(axis=1, keepdims=True))


def _features_loop(s, centers, widths, out):  # pragma: no cover - compiled by numba
    """The same as :func:`_features_numpy`, one row at a time (for numba)."""
    n, m = out.shape
    for i in range(n):
        top = -np.inf
        for j in range(m):
            d = s[i] - centers[j]
            out[i, j] = -widths[j] * d * d
            if out[i, j] > top:
                top = out[i, j]
        total = 0.0
        for j in range(m):
            out[i, j] = math.exp(out[i, j] - top)
            total += out[i, j]
        scale = s[i] / total
        for j in range(m):
            out[i, j] *= scale


def _build_quat(jit):
    """The quaternion DMP loop and its helpers, each wrapped by ``jit`` (identity or njit)."""

    @jit
    def mul(a0, a1, a2, a3, b0, b1, b2, b3):
        return (a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3,
                a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2,
                a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1,
                a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0)

    @jit
    def log2(w, x, y, z):
        # 2 log(q) of a unit quaternion, the shortest way round: a rotation vector
        if w < 0.0:
            w, x, y, z = -w, -x, -y, -z
        n = math.sqrt(x * x + y * y + z * z)
        if n < 1e-12:
            return 2.0 * x, 2.0 * y, 2.0 * z
        c = 2.0 * math.atan2(n, w) / n
        return c * x, c * y, c * z

    @jit
    def exp_half(rx, ry, rz):
        # exp(r / 2): the unit quaternion of the rotation vector r
        n = math.sqrt(rx * rx + ry * ry + rz * rz)
        if n < 1e-12:
            return 1.0, 0.5 * rx, 0.5 * ry, 0.5 * rz
        c = math.sin(0.5 * n) / n
        return math.cos(0.5 * n), c * rx, c * ry, c * rz

    @jit
    def acc(q, eta, g, e0, s, f, k, d):
        # tau d(eta)/dt = K 2log(g q*) - D eta - K 2log(g q0*) s + K f
        c = mul(g[0], g[1], g[2], g[3], q[0], -q[1], -q[2], -q[3])
        ex, ey, ez = log2(c[0], c[1], c[2], c[3])
        return (k * (ex - e0[0] * s + f[0]) - d * eta[0],
                k * (ey - e0[1] * s + f[1]) - d * eta[1],
                k * (ez - e0[2] * s + f[2]) - d * eta[2])

    @jit
    def rollout(h, s_k, s_m, f_k, f_m, q0, eta0, g, e0, tau, k, d, out_q, out_eta):
        # explicit midpoint rule on the sphere: eta in R^3, q advanced by exp maps
        q = q0.copy()
        eta = eta0.copy()
        qm = np.empty(4)
        etam = np.empty(3)
        out_q[0] = q
        out_eta[0] = eta
        for i in range(len(h)):
            hi = h[i] / tau
            a = acc(q, eta, g, e0, s_k[i], f_k[i], k, d)
            for j in range(3):
                etam[j] = eta[j] + 0.5 * hi * a[j]
            dq = exp_half(0.5 * hi * eta[0], 0.5 * hi * eta[1], 0.5 * hi * eta[2])
            r = mul(dq[0], dq[1], dq[2], dq[3], q[0], q[1], q[2], q[3])
            for j in range(4):
                qm[j] = r[j]
            am = acc(qm, etam, g, e0, s_m[i], f_m[i], k, d)
            dq = exp_half(hi * etam[0], hi * etam[1], hi * etam[2])
            r = mul(dq[0], dq[1], dq[2], dq[3], q[0], q[1], q[2], q[3])
            nrm = math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2] + r[3] * r[3])
            for j in range(4):
                q[j] = r[j] / nrm
            for j in range(3):
                eta[j] = eta[j] + hi * am[j]
            out_q[i + 1] = q
            out_eta[i + 1] = eta

    return rollout


_PY = {"lti": _lti_recurrence, "quat": _build_quat(lambda f: f)}
BACKENDS = ["numpy"]
_NB: dict = {}
try:  # pragma: no branch
    import numba

    _NB["lti"] = numba.njit(cache=True, nogil=True)(_lti_recurrence)
    _NB["features"] = numba.njit(cache=True, nogil=True)(_features_loop)
    BACKENDS.append("numba")
except ImportError:  # pragma: no cover - numba is a core dependency
    numba = None


def _compiled_quat():
    """Compile the quaternion loop on first use."""
    if "quat" not in _NB:
        _NB["quat"] = _build_quat(numba.njit(nogil=True))
    return _NB["quat"]


def _pick(backend: str) -> str:
    if backend == "auto":
        return BACKENDS[-1]
    if backend not in BACKENDS:
        raise ValueError(f"unknown or unavailable backend {backend!r}, not in {BACKENDS}")
    return backend


def features(s: np.ndarray, centers: np.ndarray, widths: np.ndarray,
             backend: str = "auto") -> np.ndarray:
    """Normalised, phase-weighted Gaussian features ``(n, n_basis)`` of phases ``s (n,)``."""
    s = np.ascontiguousarray(s, dtype=float)
    if _pick(backend) == "numpy":
        return _features_numpy(s, centers, widths)
    out = np.empty((len(s), len(centers)))
    _NB["features"](s, np.ascontiguousarray(centers, dtype=float),
                    np.ascontiguousarray(widths, dtype=float), out)
    return out


def lti_recurrence(phi: np.ndarray, g0: np.ndarray, g1: np.ndarray, u: np.ndarray,
                   x0: np.ndarray, v0: np.ndarray, backend: str = "auto"
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Run the discretised system over ``u (n, d)`` from ``(x0, v0)``: ``x, v (n, d)``."""
    u = np.ascontiguousarray(u, dtype=float)
    out_x = np.empty_like(u)
    out_v = np.empty_like(u)
    fn = _NB["lti"] if _pick(backend) == "numba" else _PY["lti"]
    fn(np.ascontiguousarray(phi), np.ascontiguousarray(g0), np.ascontiguousarray(g1), u,
       np.array(x0, dtype=float), np.array(v0, dtype=float), out_x, out_v)
    return out_x, out_v


def quat_rollout(h, s_k, s_m, f_k, f_m, q0, eta0, g, e0, tau, k, d, backend="auto"):
    """Quaternion DMP rollout over steps ``h (m,)``: ``q (m+1, 4)``, ``eta (m+1, 3)``."""
    m = len(h)
    out_q = np.empty((m + 1, 4))
    out_eta = np.empty((m + 1, 3))
    fn = _compiled_quat() if _pick(backend) == "numba" else _PY["quat"]
    args = [np.ascontiguousarray(a, dtype=float) for a in (h, s_k, s_m, f_k, f_m, q0, eta0, g,
                                                            e0)]
    fn(*args, float(tau), float(k), float(d), out_q, out_eta)
    return out_q, out_eta
