"""The BP-AR-HMM segmenter: recovery of the generative model, determinism, degenerate input."""

import itertools

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from lfdkit.data import Demonstration
from lfdkit.errors import LfdkitError
from lfdkit.segment import get_segmenter, metrics
from lfdkit.segment.base import Segmentation
from lfdkit.segment.bparhmm import BPARHMM
from lfdkit.segment.bparhmm.splitmerge import log_z_given_f
from lfdkit.segment.bparhmm.synthetic import switching_ar


@pytest.fixture(scope="module")
def synthetic():
    return switching_ar(n_demos=4, n_steps=300, n_modes=4, seed=1)


@pytest.fixture(scope="module")
def fitted(synthetic):
    demos, _ = synthetic
    return BPARHMM(n_iter=150, smooth=0.0, random_state=0).fit(demos)


def test_recovers_modes_and_features(synthetic, fitted):
    demos, truth = synthetic
    assert metrics.ari(truth["z"], fitted.labels_) >= 0.9
    # match modes to true modes, then compare which modes each demo uses
    c, tl, pl = metrics.contingency(truth["z"], fitted.labels_)
    r, k = linear_sum_assignment(-c)
    to_true = {pl[j]: tl[i] for i, j in zip(r, k, strict=True)}
    for i, lab in enumerate(fitted.labels_):
        vals, counts = np.unique(lab, return_counts=True)
        used = {to_true.get(v) for v, n in zip(vals, counts, strict=True) if n >= 10}
        assert used == set(np.flatnonzero(truth["features"][i]).tolist())


def test_segments_are_runs_of_modes(synthetic, fitted):
    demos, _ = synthetic
    for d, lab in zip(demos, fitted.labels_, strict=True):
        segs = fitted.segment(d)
        assert segs[0].start == 0 and segs[-1].end == len(d)
        assert all(a.end == b.start and a.label != b.label for a, b in itertools.pairwise(segs))
        assert all(np.all(lab[s.start:s.end] == s.label) for s in segs)
    assert np.isfinite(fitted.loglik_) and np.all(np.isfinite(fitted.A_))


def test_new_demo_is_decoded_with_the_learned_modes(synthetic, fitted):
    demos, _ = synthetic
    fresh = demos[0].copy()  # a different object: decoded, not looked up
    lab = fitted.labels(fresh)
    assert len(lab) == len(fresh)
    assert metrics.ari(fitted.labels_[0], lab) > 0.8


def test_a_seed_fixes_the_chain(synthetic):
    demos, _ = synthetic
    a = BPARHMM(n_iter=15, random_state=3).fit(demos)
    b = BPARHMM(n_iter=15, random_state=3).fit(demos)
    c = BPARHMM(n_iter=15, random_state=4).fit(demos)
    assert a.trace_ == b.trace_
    for x, y in zip(a.labels_, b.labels_, strict=True):
        np.testing.assert_array_equal(x, y)
    assert a.trace_["loglik"] != c.trace_["loglik"]


def test_worker_count_does_not_change_results(synthetic):
    demos, _ = synthetic
    small = [d.slice(0, 120) for d in demos[:2]]
    one = BPARHMM(n_iter=8, n_chains=2, n_workers=1, random_state=5).fit(small)
    two = BPARHMM(n_iter=8, n_chains=2, n_workers=2, random_state=5).fit(small)
    assert one.chain_scores_ == two.chain_scores_
    for x, y in zip(one.labels_, two.labels_, strict=True):
        np.testing.assert_array_equal(x, y)


def test_constant_channel_gives_no_nan(synthetic):
    demos, _ = synthetic
    flat = []
    for d in demos[:2]:
        x = np.concatenate([d.channels["joints"], np.full((len(d), 1), 2.5)], axis=1)
        flat.append(Demonstration.from_arrays(d.t, {"joints": x}, name=d.name))
    m = BPARHMM(n_iter=20, random_state=0).fit(flat)
    assert np.isfinite(m.loglik_) and np.isfinite(m.score_)
    assert all(np.all(np.isfinite(t)) for t in m.trace_["loglik"])
    assert m.n_modes_ >= 1
    still = [Demonstration.from_arrays(np.arange(40) * 0.1, {"joints": np.ones((40, 3))},
                                       name=f"still_{i}") for i in range(2)]
    s = BPARHMM(n_iter=5, random_state=0).fit(still)
    assert s.n_modes_ == 1 and np.isfinite(s.loglik_)


def test_short_and_bad_demos_are_clear_errors(synthetic):
    demos, _ = synthetic
    short = demos[0].slice(0, 2)
    short.name = "tiny"
    with pytest.raises(LfdkitError, match="'tiny': 2 frames, not more than the AR order 2"):
        BPARHMM(order=2, n_iter=2).fit([demos[1], short])
    ok = BPARHMM(order=1, n_iter=3, random_state=0).fit([demos[1], short])
    assert len(ok.labels_[1]) == 2
    with pytest.raises(LfdkitError, match="order must be"):
        BPARHMM(order=0).fit(demos)
    with pytest.raises(LfdkitError, match="no channel 'nope'"):
        BPARHMM(channels=["nope"]).fit(demos)


def test_registry_and_json_round_trip(synthetic, tmp_path):
    demos, _ = synthetic
    seg = get_segmenter("bparhmm", n_iter=5, random_state=0).fit_segment(demos[:2])
    assert seg.method == "bparhmm" and seg.info["n_modes"] >= 1
    seg.save(tmp_path / "s.json")
    back = Segmentation.load(tmp_path / "s.json")
    assert back.segments == seg.segments and back.info["n_modes"] == seg.info["n_modes"]


@pytest.mark.parametrize("act", [[0, 1], [0, 2, 3]])
def test_collapsed_transition_probability_normalises(act):
    """Summed over every state sequence, p(z | f) with eta integrated out is 1."""
    act = np.array(act)
    total = sum(np.exp(log_z_given_f(np.array(z), act, 0.7, 3.0))
                for z in itertools.product(act.tolist(), repeat=4))
    assert total == pytest.approx(1.0, rel=1e-10)
