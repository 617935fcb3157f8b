"""HMM recursions against brute-force enumeration, and compiled against plain NumPy."""

import itertools

import numpy as np
import pytest

from lfdkit.segment.bparhmm import kernels


def _case(seed, T=5, K=4):
    rng = np.random.default_rng(seed)
    L = rng.normal(-3.0, 2.0, (T, K))
    eta = rng.gamma(1.0, 1.0, (K, K)) + 3 * np.eye(K)
    act = np.array([0, 2, 3])
    return L, eta, act


def _brute(L, eta, act):
    P = eta[np.ix_(act, act)]
    P = P / P.sum(axis=1, keepdims=True)
    T = L.shape[0]
    joint = {}
    for seq in itertools.product(range(len(act)), repeat=T):
        lp = -np.log(len(act)) + L[0, act[seq[0]]]
        for t in range(1, T):
            lp += np.log(P[seq[t - 1], seq[t]]) + L[t, act[seq[t]]]
        joint[seq] = lp
    vals = np.array(list(joint.values()))
    return np.log(np.sum(np.exp(vals))), joint


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("impl", ["compiled", "numpy"])
def test_forward_equals_enumeration(seed, impl):
    L, eta, act = _case(seed)
    ref, _ = _brute(L, eta, act)
    f = kernels.forward_loglik if impl == "compiled" else kernels.forward_loglik_np
    assert f(L, eta, act) == pytest.approx(ref, rel=1e-12, abs=1e-10)


def test_forward_survives_tiny_likelihoods():
    L, eta, act = _case(3)
    shifted = kernels.forward_loglik(L - 5000.0, eta, act)
    assert np.isfinite(shifted)
    assert shifted == pytest.approx(kernels.forward_loglik(L, eta, act) - 5 * 5000.0)


@pytest.mark.parametrize("seed", [0, 1])
def test_viterbi_is_the_argmax(seed):
    L, eta, act = _case(seed)
    _, joint = _brute(L, eta, act)
    best = max(joint, key=joint.get)
    np.testing.assert_array_equal(kernels.viterbi(L, eta, act), act[list(best)])
    np.testing.assert_array_equal(kernels.viterbi_np(L, eta, act), act[list(best)])


def test_ffbs_draws_from_the_posterior():
    """Frequencies of blocked draws match the enumerated posterior over sequences."""
    L, eta, act = _case(4, T=3)
    lz, joint = _brute(L, eta, act)
    rng = np.random.default_rng(0)
    n = 20000
    counts: dict[tuple, int] = {}
    for _ in range(n):
        z = kernels.ffbs(L, eta, act, rng.random(3))
        key = tuple(int(np.flatnonzero(act == k)[0]) for k in z)
        counts[key] = counts.get(key, 0) + 1
    for seq, lp in joint.items():
        p = np.exp(lp - lz)
        if p > 0.02:
            assert counts.get(seq, 0) / n == pytest.approx(p, abs=4 * np.sqrt(p / n) + 1e-3)


def test_compiled_and_numpy_ffbs_agree():
    L, eta, act = _case(5, T=50, K=4)
    L = np.random.default_rng(1).normal(-2, 1, (50, 4))
    u = np.random.default_rng(2).random(50)
    np.testing.assert_array_equal(kernels.ffbs(L, eta, act, u), kernels.ffbs_np(L, eta, act, u))
