import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from lfdkit.primitives import DMP, _kernels
from lfdkit.primitives._common import phase

from ._data import min_jerk, smooth_curve

T = np.linspace(0.0, 2.0, 400)


@pytest.fixture(scope="module")
def demo():
    return T, smooth_curve(T, 3, seed=1)


@pytest.fixture(scope="module")
def dmp(demo):
    return DMP(n_basis=40).fit(*demo)


def ode_rollout(dmp, t, x0, g, tau):
    """Independent reference: the DMP's ODE integrated by scipy's adaptive RK (DOP853)."""
    k, d, a = dmp.stiffness, 2 * math.sqrt(dmp.stiffness), dmp.alpha_s
    n = dmp.n_dims_

    def rhs(time, z):
        x, v = z[:n], z[n:]
        s = math.exp(-a * time / tau)
        f = dmp.forcing([s])[0]
        return np.concatenate([v / tau, (k * (g - x) - d * v - k * (g - x0) * s + k * f) / tau])

    sol = solve_ivp(rhs, (0, t[-1] - t[0]), np.concatenate([x0, np.zeros(n)]),
                    t_eval=t - t[0], method="DOP853", rtol=1e-11, atol=1e-12)
    return sol.y[:n].T


def test_foh_coefficients_match_matrix_exponential():
    k, tau = 900.0, 1.7
    a = np.array([[0, 1 / tau], [-k / tau, -2 * math.sqrt(k) / tau]])
    b = np.array([0, 1 / tau])
    for h in (1e-7, 1e-4, 3e-3, 0.05, 0.4):
        m = np.zeros((4, 4))
        m[:2, :2], m[:2, 2], m[2, 3] = a * h, b * h, 1.0
        e = expm(m)
        phi, g0, g1 = _kernels.foh_coefficients(np.array([h]), tau, k)
        np.testing.assert_allclose(phi[0], e[:2, :2], rtol=1e-9, atol=1e-14)
        # u(s) = u_k + (u_{k+1} - u_k) s/h: G0 = E12 - E13, G1 = E13
        np.testing.assert_allclose(g0[0], e[:2, 2] - e[:2, 3], rtol=1e-7, atol=1e-16)
        np.testing.assert_allclose(g1[0], e[:2, 3], rtol=1e-7, atol=1e-16)


def test_rollout_matches_adaptive_ode_solver(dmp):
    g = dmp.goal + np.array([0.3, -0.2, 0.1])
    t = np.linspace(0.0, 3.0, 13)  # coarse: the rollout must subdivide internally
    ref = ode_rollout(dmp, t, dmp.start, g, dmp.tau)
    np.testing.assert_allclose(dmp.rollout(t, goal=g), ref, atol=2e-5)
    # first-order hold: halving the internal step quarters the error
    fine = DMP.from_dict(dmp.to_dict() | {"params": dmp.get_params() | {"max_step": 1e-3}})
    err_coarse = np.abs(dmp.rollout(t, goal=g) - ref).max()
    err_fine = np.abs(fine.rollout(t, goal=g) - ref).max()
    assert 3.0 < err_coarse / err_fine < 5.0


@pytest.mark.parametrize("t_kind", ["uniform", "random"])
def test_numba_and_numpy_backends_agree(dmp, t_kind):
    t = T if t_kind == "uniform" else np.sort(np.random.default_rng(3).uniform(0, 2, 300))
    a = dmp.rollout(t, backend="numba")
    b = dmp.rollout(t, backend="numpy")
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)


def test_imitation_accuracy_against_the_known_curve(demo, dmp):
    t, y = demo
    x = dmp.rollout()
    assert x.shape == y.shape
    assert np.sqrt(np.mean((x - y) ** 2)) < 1e-3
    assert np.abs(x - y).max() < 5e-3


def test_fit_on_nonuniform_timestamps():
    rng = np.random.default_rng(7)
    t = np.sort(np.concatenate([[0.0, 2.0], rng.uniform(0, 2, 500)]))
    dense = np.linspace(0, 2, 1000)
    model = DMP(n_basis=40).fit(t, smooth_curve(t, 3, seed=1))
    # the truth is the closed-form curve, sampled on a grid the DMP never saw
    err = model.rollout(dense) - smooth_curve(dense, 3, seed=1)
    assert np.sqrt(np.mean(err**2)) < 2e-3


def test_converges_to_goal_even_if_moved(dmp):
    for g in (dmp.goal, dmp.goal + [1.0, -2.0, 0.5]):
        t = np.linspace(0, 6 * dmp.tau, 600)
        x, v = dmp.rollout(t, goal=g, return_velocity=True)
        np.testing.assert_allclose(x[-1], g, atol=1e-5)
        np.testing.assert_allclose(v[-1], 0.0, atol=1e-4)


def test_goal_equal_to_start_is_handled():
    t = np.linspace(0, 1, 200)
    y = np.c_[(4 * t * (1 - t)) ** 2, min_jerk(t)]  # dim 0 returns exactly to its start
    model = DMP(n_basis=30).fit(t, y)
    assert model.start_[0] == model.goal_[0] == 0.0
    x = model.rollout()
    assert np.all(np.isfinite(x))
    assert np.abs(x - y).max() < 1e-2
    x2 = model.rollout(goal=[0.0, 0.0])  # the second dim too now
    assert np.all(np.isfinite(x2))


def speed_profile_correlation(a, b):
    return np.corrcoef(np.linalg.norm(np.diff(a, axis=0), axis=1),
                       np.linalg.norm(np.diff(b, axis=0), axis=1))[0, 1]


def test_new_start_and_goal_keep_the_shape():
    t = np.linspace(0, 1, 300)
    y = np.c_[min_jerk(t), 0.5 * min_jerk(t) + 0.1 * np.sin(np.pi * t) ** 2, 0 * t]
    model = DMP().fit(t, y)
    rng = np.random.default_rng(0)
    for _ in range(5):
        start = model.start_ + rng.normal(0, 0.1, 3)
        goal = model.goal_ + rng.normal(0, 0.1, 3)
        x = model.rollout(start=start, goal=goal)
        np.testing.assert_allclose(x[0], start)
        assert speed_profile_correlation(x, y) > 0.95
        # and it keeps moving between the new endpoints, not elsewhere
        assert np.linalg.norm(x[-1] - goal) < 0.05


@settings(max_examples=25, deadline=None)
@given(k=st.floats(0.2, 5.0), n=st.integers(1, 60))
def test_temporal_scaling_is_a_time_warp(dmp, k, n):
    t = np.linspace(0.0, 1.5 * dmp.tau, n)
    base = dmp.rollout(t)
    slow, vel = dmp.rollout(t * k, tau=dmp.tau * k, return_velocity=True)
    np.testing.assert_allclose(slow, base, atol=1e-9)
    _, vbase = dmp.rollout(t, return_velocity=True)
    np.testing.assert_allclose(vel * k, vbase, atol=1e-7)


@pytest.mark.parametrize("n", [1, 2, 3, 999, 1000, 1001])
def test_exactly_one_sample_per_requested_time(dmp, n):
    t = np.linspace(0.3, 2.3, n)
    assert dmp.rollout(t).shape == (n, 3)
    assert dmp.rollout(t, tau=5.0).shape == (n, 3)


def test_default_times_are_the_demo_times_stretched(dmp):
    assert dmp.rollout().shape == (len(T), 3)
    np.testing.assert_allclose(dmp.rollout(tau=2 * dmp.tau), dmp.rollout(T * 2, tau=2 * dmp.tau),
                               atol=1e-12)


def test_step_matches_rollout(dmp):
    dt = 0.005
    t = np.arange(0, 400) * dt
    ref, vref = dmp.rollout(t, return_velocity=True)
    x, v, s = dmp.start, np.zeros(3), 1.0
    out = [x]
    for _ in range(len(t) - 1):
        x, v, s = dmp.step(x, v, s, dt)
        out.append(x)
    np.testing.assert_allclose(np.array(out), ref, atol=1e-5)
    np.testing.assert_allclose(v / dmp.tau, vref[-1], atol=1e-4)
    assert s == pytest.approx(phase(t[-1], dmp.tau, dmp.alpha_s))


def _closed_loop(dmp, n_steps, dt, hold=None, push=None):
    """Run step() from the 'measured' state; hold: (k0, k1, x_held); push: (k0, k1, force)."""
    x, v, s = dmp.start.copy(), np.zeros(dmp.n_dims_), 1.0
    xs = [x]
    for k in range(n_steps):
        ext = push[2] if push is not None and push[0] <= k < push[1] else None
        x, v, s = dmp.step(x, v, s, dt, external=ext)
        if hold is not None and hold[0] <= k < hold[1]:
            x, v = hold[2].copy(), np.zeros_like(v)  # the arm is held: measured state
        xs.append(x)
    return np.array(xs)


def test_step_recovers_after_a_held_perturbation(dmp):
    dt, n = 0.01, 600
    free = _closed_loop(dmp, n, dt)
    held_at = free[60]
    held = _closed_loop(dmp, n, dt, hold=(60, 120, held_at))
    np.testing.assert_allclose(held[61:121], np.tile(held_at, (60, 1)))
    dev = np.linalg.norm(held - free, axis=1)
    assert dev[121] > 0.05  # it really was held back
    assert dev[-1] < 1e-3 * dev[121:].max()  # and recovered: both end at the goal
    np.testing.assert_allclose(held[-1], dmp.goal, atol=1e-4)


def test_step_recovers_after_an_external_push(dmp):
    dt, n = 0.01, 600
    free = _closed_loop(dmp, n, dt)
    pushed = _closed_loop(dmp, n, dt, push=(50, 100, np.array([300.0, 0.0, -300.0])))
    dev = np.linalg.norm(pushed - free, axis=1)
    assert dev[100] > 0.05
    assert dev[-1] < 1e-3 * dev.max()
    np.testing.assert_allclose(pushed[-1], dmp.goal, atol=1e-4)


def test_goal_and_start_can_change_any_time(dmp):
    model = DMP.from_dict(dmp.to_dict())
    model.goal = model.goal + 1.0
    model.start = model.start - 0.5
    t = np.linspace(0, 20, 400)
    np.testing.assert_allclose(model.rollout(t)[0], dmp.start - 0.5)
    np.testing.assert_allclose(model.rollout(t)[-1], dmp.goal + 1.0, atol=1e-5)
    model.reset()
    np.testing.assert_array_equal(model.rollout(), dmp.rollout())


def test_goal_moved_during_closed_loop_execution(dmp):
    x, v, s = dmp.start.copy(), np.zeros(3), 1.0
    model = DMP.from_dict(dmp.to_dict())
    new_goal = dmp.goal + np.array([0.5, 0.0, -0.5])
    for k in range(1500):
        if k == 100:
            model.goal = new_goal  # the object moved mid-movement
        x, v, s = model.step(x, v, s, 0.01)
        assert np.all(np.isfinite(x))
    np.testing.assert_allclose(x, new_goal, atol=1e-5)


def test_serialisation_round_trip_through_json_and_npz(dmp, tmp_path):
    d = dmp.to_dict()
    arrays = {k: v for k, v in d.items() if isinstance(v, np.ndarray)}
    rest = {k: v for k, v in d.items() if k not in arrays}
    np.savez(tmp_path / "a.npz", **arrays)
    (tmp_path / "a.json").write_text(json.dumps(rest))
    with np.load(tmp_path / "a.npz", allow_pickle=False) as z:
        back = json.loads((tmp_path / "a.json").read_text()) | {k: z[k] for k in z.files}
    model = DMP.from_dict(back)
    np.testing.assert_array_equal(model.weights_, dmp.weights_)
    np.testing.assert_array_equal(model.rollout(), dmp.rollout())
    assert model.get_params() == dmp.get_params()
