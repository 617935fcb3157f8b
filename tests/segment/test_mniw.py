"""The MNIW conjugate update against closed forms computed independently (scipy.stats)."""

import numpy as np
import pytest
from scipy import stats as st

from lfdkit.segment.bparhmm.mniw import MNIW, stats


def _prior(seed, d=2, m=3):
    rng = np.random.default_rng(seed)
    B = rng.normal(size=(m, m))
    C = rng.normal(size=(d, d))
    return MNIW(rng.normal(size=(d, m)), B @ B.T + m * np.eye(m), d + 3.5,
                C @ C.T + d * np.eye(d)), rng


def _data(rng, n, d, m):
    return rng.normal(size=(n, d)), rng.normal(size=(n, m))


def test_posterior_mean_matches_vectorised_regression():
    """For fixed Sigma, vec(A) | Y is Gaussian with precision (S_xx (x) Sigma^-1)."""
    prior, rng = _prior(0)
    d, m = prior.d, prior.m
    Y, X = _data(rng, 15, d, m)
    post = prior.posterior(stats(Y, X), 15)
    Sigma = np.array([[1.3, 0.2], [0.2, 0.7]])
    Si = np.linalg.inv(Sigma)
    # vec() stacks columns: vec(A X') = (X (x) I) vec(A)
    prec0 = np.kron(prior.K, Si)
    prec = prec0 + np.kron(X.T @ X, Si)
    rhs = prec0 @ prior.M.flatten(order="F") + (np.kron(X, np.eye(d)).T
                                               @ np.kron(np.eye(len(Y)), Si)
                                               @ Y.flatten(order="C"))
    mean = np.linalg.solve(prec, rhs).reshape((d, m), order="F")
    np.testing.assert_allclose(post.M, mean, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(post.K, prior.K + X.T @ X, rtol=1e-12)
    assert post.nu == prior.nu + 15


@pytest.mark.parametrize("seed", [0, 1])
def test_marginal_likelihood_identity(seed):
    """p(Y) = p(Y | A, Sigma) p(A, Sigma) / p(A, Sigma | Y) at any (A, Sigma)."""
    prior, rng = _prior(seed)
    d, m = prior.d, prior.m
    Y, X = _data(rng, 12, d, m)
    ss = stats(Y, X)
    post = prior.posterior(ss, 12)
    A = rng.normal(size=(d, m))
    Sigma = np.array([[0.9, -0.1], [-0.1, 1.4]])
    lik = st.multivariate_normal(np.zeros(d), Sigma).logpdf(Y - X @ A.T).sum()

    def logp(dist):
        return (st.invwishart(dist.nu, dist.S).logpdf(Sigma)
                + st.matrix_normal(dist.M, Sigma, np.linalg.inv(dist.K)).logpdf(A))

    expected = lik + logp(prior) - logp(post)
    assert prior.log_marginal(ss, 12) == pytest.approx(expected, rel=1e-10)
    assert prior.log_marginal_fast(ss, 12) == pytest.approx(expected, rel=1e-10)
    cs = np.linalg.cholesky(Sigma)
    assert prior.logpdf(A, cs) == pytest.approx(logp(prior), rel=1e-10)


def test_samples_have_the_right_moments():
    """E[Sigma] = S / (nu - d - 1), E[A] = M, Cov(vec A) = E[Sigma] (x) K^-1 (Monte Carlo)."""
    base, rng = _prior(2)
    prior = MNIW(base.M, base.K, base.d + 8.0, base.S)
    draws = [prior.sample(rng) for _ in range(6000)]
    ESig = prior.S / (prior.nu - prior.d - 1)
    Sig = np.mean([c @ c.T for _, c in draws], axis=0)
    np.testing.assert_allclose(Sig, ESig, rtol=0.06, atol=0.03)
    A = np.array([a for a, _ in draws])
    np.testing.assert_allclose(A.mean(axis=0), prior.M, atol=0.04)
    vec = A.transpose(0, 2, 1).reshape(len(A), -1)  # vec() stacks columns
    np.testing.assert_allclose(np.cov(vec, rowvar=False), np.kron(np.linalg.inv(prior.K), ESig),
                               atol=0.03)
