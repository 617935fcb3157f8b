import numpy as np
import pytest
from scipy.integrate import quad
from scipy.spatial.transform import Rotation
from scipy.stats import multivariate_normal

from lfdkit.segment.dnd import (
    DirectionalNormal,
    DirectionalNormalRotation,
    dnd_logpdf,
    nearest_rotation,
)

MU = np.array([0.5, 0.2, 0.1])


def converging_segments(rng, n_seg=12, stop_far=True, mu=MU, n=60):
    xs, vs = [], []
    for i in range(n_seg):
        start = mu + rng.normal(0, 0.3, 3)
        frac = rng.uniform(0.3, 0.7) if (stop_far and i % 2) else 1.0
        s = np.linspace(0, 1, n)[:, None]
        prof = 10 * s**3 - 15 * s**4 + 6 * s**5
        goal = mu + rng.normal(0, 0.005, 3)
        path = start + (goal - start) * prof * frac
        vel = np.gradient(path, 0.01, axis=0)
        xs.append(path)
        vs.append(vel)
    return xs, vs


def test_ray_factor_matches_numerical_integral():
    """The closed form equals the Gaussian integrated along the ray, up to the stated constant."""
    rng = np.random.default_rng(0)
    cov = np.array([[0.04, 0.01, 0.0], [0.01, 0.02, 0.0], [0.0, 0.0, 0.03]])
    for _ in range(5):
        x = MU + rng.normal(0, 0.3, 3)
        v = rng.normal(size=3)
        u = v / np.linalg.norm(v)
        integral, _ = quad(lambda t, x=x, u=u: multivariate_normal.pdf(x + t * u, MU, cov),
                           0, np.inf)
        prec = np.linalg.inv(cov)
        sigma_t = 1 / np.sqrt(u @ prec @ u)
        # closed form = N(x) exp(z^2/2) 2 Phi(z); the ray integral = that * sqrt(2 pi) sigma_t / 2
        expect = np.log(integral) - np.log(np.sqrt(2 * np.pi) * sigma_t / 2)
        assert np.isclose(dnd_logpdf(x[None], v[None], MU, cov)[0], expect, rtol=1e-6)


def test_at_rest_the_dnd_is_the_gaussian():
    cov = np.diag([0.01, 0.02, 0.03])
    x = MU + np.array([[0.1, 0.0, 0.0], [0.0, -0.2, 0.1]])
    assert np.allclose(dnd_logpdf(x, np.zeros_like(x), MU, cov),
                       multivariate_normal.logpdf(x, MU, cov))


def test_no_overflow_for_extreme_directions():
    cov = np.eye(3) * 1e-6
    x = np.array([[100.0, 0, 0], [100.0, 0, 0]])
    v = np.array([[-1.0, 0, 0], [1.0, 0, 0]])  # towards, away
    lp = dnd_logpdf(x, v, np.zeros(3), cov)
    assert np.all(np.isfinite(lp)) and lp[0] > lp[1]


def test_converging_scores_higher_than_diverging():
    rng = np.random.default_rng(1)
    xs, vs = converging_segments(rng, stop_far=False)
    d = DirectionalNormal().fit(xs, vs)
    conv = d.logpdf(xs[0], vs[0]).sum()
    div = d.logpdf(xs[0][::-1], -vs[0][::-1]).sum()
    assert conv > div + 10


def test_em_recovers_attractor_of_segments_that_stop_short():
    rng = np.random.default_rng(2)
    xs, vs = converging_segments(rng, stop_far=True)
    d = DirectionalNormal().fit(xs, vs)
    err = np.linalg.norm(d.mean_ - MU)
    ends = np.array([x[-1] for x in xs])
    endpoint_err = np.linalg.norm(ends.mean(axis=0) - MU)
    assert err < 0.03, err
    assert err < 0.3 * endpoint_err  # the end-point Gaussian is fooled, the DND is not
    assert np.all(np.isfinite(d.covariance_)) and np.all(np.linalg.eigvalsh(d.covariance_) > 0)


def test_weights_select_segments():
    rng = np.random.default_rng(3)
    xa, va = converging_segments(rng, mu=MU)
    other = np.array([-0.4, 0.3, 0.5])
    xb, vb = converging_segments(rng, mu=other)
    x = np.concatenate(xa + xb)
    v = np.concatenate(va + vb)
    w = np.r_[np.zeros(sum(map(len, xa))), np.ones(sum(map(len, xb)))]
    assert np.linalg.norm(DirectionalNormal().fit(x, v, w).mean_ - other) < 0.03


def test_degenerate_inputs_are_finite_or_clear():
    d = DirectionalNormal().fit(np.tile(MU, (10, 1)), np.zeros((10, 3)))  # at rest throughout
    assert np.allclose(d.mean_, MU) and np.all(np.isfinite(d.covariance_))
    one = DirectionalNormal().fit(MU[None], np.zeros((1, 3)))
    assert np.all(np.isfinite(one.logpdf(MU[None], np.zeros((1, 3)))))
    with pytest.raises(ValueError, match="NaN"):
        DirectionalNormal().fit(np.full((3, 3), np.nan), np.zeros((3, 3)))
    with pytest.raises(ValueError, match="differ in shape"):
        DirectionalNormal().fit(np.zeros((3, 3)), np.zeros((4, 3)))


def test_nearest_rotation_is_a_rotation_and_fixes_rotations():
    r = Rotation.random(random_state=5).as_matrix()
    assert np.allclose(nearest_rotation(r), r)
    noisy = nearest_rotation(r + np.random.default_rng(0).normal(0, 0.05, (3, 3)))
    assert np.allclose(noisy @ noisy.T, np.eye(3), atol=1e-12)
    assert np.isclose(np.linalg.det(noisy), 1.0)


def test_orientation_em_recovers_target_rotation():
    rng = np.random.default_rng(4)
    target = Rotation.from_euler("xyz", [20, -30, 45], degrees=True)
    rots, omegas = [], []
    for i in range(10):
        start = target * Rotation.from_rotvec(rng.normal(0, 0.6, 3))
        frac = 0.5 if i % 2 else 1.0
        rel = (start.inv() * target).as_rotvec()
        s = np.linspace(0, 1, 50)
        prof = (10 * s**3 - 15 * s**4 + 6 * s**5) * frac
        path = start * Rotation.from_rotvec(prof[:, None] * rel[None])
        # world-frame angular velocity: log(R_{k+1} R_k^T) / dt
        w = (path[1:] * path[:-1].inv()).as_rotvec() / 0.01
        rots.append(path[:-1].as_matrix())
        omegas.append(w)
    d = DirectionalNormalRotation().fit(np.concatenate(rots), np.concatenate(omegas))
    err = Rotation.from_matrix(d.mean_.T @ target.as_matrix()).magnitude()
    ends = Rotation.from_matrix(np.array([r[-1] for r in rots])).mean()
    assert np.degrees(err) < 2.0, np.degrees(err)
    assert err < 0.3 * (ends.inv() * target).magnitude()  # the end points are fooled
    assert np.allclose(d.mean_ @ d.mean_.T, np.eye(3), atol=1e-9)
