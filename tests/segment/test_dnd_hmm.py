import itertools

import numpy as np
import pytest
from scipy.special import logsumexp

from lfdkit.data import Demonstration, Segment
from lfdkit.data.synthetic import minimum_jerk
from lfdkit.segment import get_segmenter
from lfdkit.segment.dnd_hmm import forward_backward, viterbi

OFFSETS = {"a": np.array([0.0, 0.0, 0.05]), "b": np.array([0.05, 0.0, 0.0]),
           "c": np.array([0.0, -0.05, 0.02])}


def three_object_demo(seed, hz=50.0, stop_short=True, detour=False, pause=0.0):
    """Reach a, then b, then c (each at a fixed offset in its object's frame), pausing between;
    with ``detour``, by way of a point in the world after a; with ``pause``, the reach to b
    stops halfway for that long (s) and goes on."""
    rng = np.random.default_rng(seed)
    objs = {k: np.r_[rng.uniform(-0.4, 0.4, 2), 0.0] for k in "abc"}
    pos = [np.r_[0.0, 0.0, 0.4] + rng.normal(0, 0.03, 3)]
    pieces, truth, start = [], [], 0
    for k in ("a", "x", "b", "c") if detour else "abc":
        goal = np.array([0.5, 0.5, 0.3]) if k == "x" else objs[k] + OFFSETS[k]
        n = int(hz * rng.uniform(0.8, 1.2))
        frac = 0.85 if stop_short and (seed + ord(k)) % 3 == 0 else 1.0  # some stop short
        move = minimum_jerk(pos[-1], pos[-1] + frac * (goal - pos[-1]), n)
        if k == "b" and pause:
            half = minimum_jerk(pos[-1], 0.5 * (pos[-1] + move[-1]), n // 2)
            move = np.concatenate([half, np.tile(half[-1], (int(pause * hz), 1)),
                                   minimum_jerk(half[-1], move[-1], n // 2)])
        rest = np.tile(move[-1], (int(0.3 * hz), 1))
        pieces += [move, rest]
        truth.append(Segment(start, start + len(move) + len(rest), f"reach {k}",
                             "world" if k == "x" else k))
        start += len(move) + len(rest)
        pos.append(move[-1])
    p = np.concatenate(pieces) + rng.normal(0, 1e-4, (start, 3))
    n = len(p)
    ch = {"ee_pose/right": np.c_[p, np.tile([1.0, 0, 0, 0], (n, 1))],
          "gripper/right": np.ones(n)}
    for k, o in objs.items():
        ch[f"objects/{k}"] = np.tile(np.r_[o, 1.0, 0, 0, 0], (n, 1))
    return Demonstration.from_arrays(np.arange(n) / hz, ch, annotations=[*truth],
                                     name=f"demo_{seed}")


def test_forward_backward_matches_brute_force():
    rng = np.random.default_rng(0)
    k, n = 3, 4
    start = rng.dirichlet(np.ones(k))
    trans = rng.dirichlet(np.ones(k), size=k)
    emit = rng.normal(size=(n, k))
    paths = list(itertools.product(range(k), repeat=n))
    scores = []
    for p in paths:
        s = np.log(start[p[0]]) + emit[0, p[0]]
        for i in range(1, n):
            s += np.log(trans[p[i - 1], p[i]]) + emit[i, p[i]]
        scores.append(s)
    scores = np.array(scores)
    ll, gamma, xi = forward_backward(np.log(start), np.log(trans), emit)
    assert np.isclose(ll, logsumexp(scores))
    post = np.exp(scores - logsumexp(scores))
    for i in range(n):
        for s in range(k):
            assert np.isclose(gamma[i, s], post[[p[i] == s for p in paths]].sum())
    assert np.isclose(xi.sum(), n - 1)
    assert tuple(viterbi(np.log(start), np.log(trans), emit)) == paths[int(np.argmax(scores))]


@pytest.mark.parametrize("frame_mode", ["hard", "mixture"])
def test_recovers_three_primitives_in_their_frames(frame_mode):
    demos = [three_object_demo(s) for s in range(5)]
    hmm = get_segmenter("dnd", k_range=(1, 4), n_restarts=3, frame_mode=frame_mode,
                        random_state=0)
    seg = hmm.fit_segment(demos)
    bic = hmm.bic_
    assert hmm.n_states_ == 3, bic
    assert min(bic, key=bic.get) == 3
    frames = sorted(mp["frame"] for mp in hmm.mps_)
    assert frames == ["a", "b", "c"]
    for mp in hmm.mps_:
        assert mp["confidence"] > 0.9
        assert np.allclose(mp["target"][:3], OFFSETS[mp["frame"]], atol=0.02)
        assert mp["control"] == ("position",) * 3
    # every demo decodes to reach a, b, c in order
    for d, segs in zip(demos, seg.segments, strict=True):
        assert [s.frame for s in segs] == ["a", "b", "c"]
        for s, g in zip(segs, d.truth, strict=True):
            assert abs(s.start - g.start) <= 5
    # and a new demo is segmented the same way
    new = three_object_demo(11)
    assert [s.frame for s in hmm.segment(new)] == ["a", "b", "c"]


def press_demo(seed, hz=50.0):
    """Move above a plate, then press on it with ~10 N without moving: a force MP along z."""
    rng = np.random.default_rng(seed)
    plate = np.r_[rng.uniform(-0.3, 0.3, 2), 0.0]
    start = np.r_[0.0, 0.0, 0.4] + rng.normal(0, 0.03, 3)
    above = plate + [0.0, 0.0, 0.02]
    move = minimum_jerk(start, above, int(hz))
    hold = np.tile(above, (int(1.5 * hz), 1))
    p = np.concatenate([move, hold]) + rng.normal(0, 1e-5, (len(move) + len(hold), 3))
    n = len(p)
    wrench = np.zeros((n, 6))
    ramp = np.clip((np.arange(n) - len(move)) / (0.3 * hz), 0, 1)
    wrench[:, 2] = -10.0 * ramp  # the plate pushes back up on the hand: F_z = -10 N world
    ch = {"ee_pose/right": np.c_[p, np.tile([1.0, 0, 0, 0], (n, 1))], "wrench/right": wrench,
          "objects/plate": np.tile(np.r_[plate, 1.0, 0, 0, 0], (n, 1))}
    return Demonstration.from_arrays(np.arange(n) / hz, ch, name=f"press_{seed}")


def test_force_axis_is_force_controlled():
    demos = [press_demo(s) for s in range(4)]
    hmm = get_segmenter("dnd", n_states=2, n_restarts=2, random_state=0).fit(demos)
    press = min(hmm.mps_, key=lambda mp: mp["target"][5])  # most negative z force
    assert press["frame"] == "plate"
    assert press["control"] == ("position", "position", "force")
    assert press["target"][5] < -5.0
    other = [mp for mp in hmm.mps_ if mp is not press][0]
    assert other["control"] == ("position",) * 3


def test_segmentation_round_trips_and_is_written_beside_the_truth(tmp_path):
    from lfdkit.data import DemoStore
    from lfdkit.segment import Segmentation

    store = DemoStore(tmp_path / "d.h5")
    store.extend([three_object_demo(s) for s in range(4)])
    demos = list(store)
    seg = get_segmenter("dnd", n_states=3, n_restarts=2).fit_segment(demos)
    seg.save(tmp_path / "seg.json")
    back = Segmentation.load(tmp_path / "seg.json")
    assert back.segments == seg.segments and back.info["n_states"] == 3
    back.write_to(store)
    d = store.read(2)
    assert d.annotations["dnd"] == seg.segments[2] and len(d.truth) == 3


def test_k_values_in_parallel_give_the_serial_result():
    demos = [three_object_demo(s) for s in range(4)]
    # 200 points per segment: enough work for the model to start processes
    kw = {"k_range": (1, 4), "n_restarts": 1, "random_state": 3, "points_per_segment": 200}
    one = get_segmenter("dnd", **kw).fit(demos)
    two = get_segmenter("dnd", n_jobs=2, **kw).fit(demos)
    assert one.bic_ == two.bic_ and one.n_states_ == two.n_states_
    assert [mp["target"] for mp in one.mps_] == [mp["target"] for mp in two.mps_]


def _obs(ends, attached=None):
    """Segments (``_Obs``) of two points each, ending at ``ends[f]`` in frame ``f``."""
    from lfdkit.segment.dnd_hmm import _Obs

    x = [np.stack([e + [0.0, 0.0, 0.1], e]) for e in np.asarray(ends, float)]
    v = [np.tile([0.0, 0.0, -0.1], (2, 1)) for _ in x]
    return _Obs(0, 0, 2, x, v, np.zeros((len(x), 3)),
                None if attached is None else np.asarray(attached))


def test_initial_clusters_compare_segment_ends_in_their_closest_frame():
    from lfdkit.segment.dnd_hmm import _frame_clusters

    rng = np.random.default_rng(0)
    # frames world, a, b: three segments end together in a, three in b; everywhere else
    # their ends scatter over half a metre
    obs = []
    for i in range(6):
        ends = rng.uniform(-0.5, 0.5, (3, 3))
        ends[1 if i < 3 else 2] = rng.normal(0, 0.002, 3)
        obs.append(_obs(ends))
    lab = _frame_clusters(obs, 2)
    assert len(set(lab[:3])) == 1 and len(set(lab[3:])) == 1 and lab[0] != lab[3]
    # a frame that moved with the hand does not count: ends that agree only there stay apart
    ends = np.full((3, 3), 0.3)
    ends[1] = 0.0
    obs[1] = _obs(ends, attached=[False, True, False])
    lab = _frame_clusters(obs, 3)
    assert lab[1] not in (lab[0], lab[2])


def test_initial_clusters_tell_a_press_from_an_approach_to_the_same_point():
    """The position entity's segments carry the force (scaled) beside the position: three
    segments end at rest on a point, three end on it pressing (4 N, 0.1 scaled); compared
    on the position alone they are one cluster."""
    from lfdkit.segment.dnd_hmm import _frame_clusters, _Obs

    rng = np.random.default_rng(2)
    obs = []
    for i in range(6):
        end = np.r_[rng.normal(0, 0.002, 3), 0.0, 0.0, 0.1 if i >= 3 else 0.0]
        x = [np.stack([end + np.r_[0.0, 0.0, 0.1, 0.0, 0.0, 0.0], end])]
        v = [np.tile(np.r_[0.0, 0.0, -0.1, 0.0, 0.0, 0.0], (2, 1))]
        obs.append(_Obs(0, 0, 2, x, v, np.zeros((1, 3))))
    lab = _frame_clusters(obs, 2)
    assert len(set(lab[:3])) == 1 and len(set(lab[3:])) == 1 and lab[0] != lab[3]


def test_an_attached_frame_explains_a_segment_worse_than_any_other():
    from lfdkit.segment.dnd import DirectionalNormal
    from lfdkit.segment.dnd_hmm import ATTACHED, DNDHMM

    rng = np.random.default_rng(1)
    X = rng.normal(0, 0.01, (20, 3))
    V = -X
    tight = DirectionalNormal().fit(X, V)
    h = DNDHMM()
    h.frames_ = ["world", "a"]
    obs = [_obs([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]),
           _obs([[3.0, 3.0, 3.0], [0.0, 0.0, 0.0]], attached=[False, True])]
    per = h._frame_terms(obs, [[tight, tight], [tight, tight]])
    # far from every state in the world (a log-likelihood far below -1e4), yet the attached
    # frame, where it fits perfectly, scores lower still
    assert per[1, :, 0].max() < -1e4
    assert per[1, :, 1].max() <= per[1, :, 0].min() - ATTACHED
    assert np.isfinite(per).all()


def test_a_state_only_one_demo_uses_is_dropped():
    """One demo of five takes a detour: a state of its own (BIC keeps it, 3 + 1 states) that
    a skill would run on every layout. Dropped, its segment joins a shared primitive."""
    demos = [three_object_demo(s, detour=s == 0) for s in range(5)]

    def users(hmm):
        return [{d for d, lab in enumerate(hmm.labels_) if k in lab}
                for k in range(hmm.n_states_)]

    kept = get_segmenter("dnd", k_range=(1, 5), n_restarts=2, random_state=0,
                         shared_states=False).fit(demos)
    assert any(len(u) == 1 for u in users(kept)), kept.bic_
    shared = get_segmenter("dnd", k_range=(1, 5), n_restarts=2, random_state=0).fit(demos)
    assert shared.n_states_ == kept.n_states_ - 1
    assert all(len(u) >= 2 for u in users(shared))
    assert sorted(mp["frame"] for mp in shared.mps_) == ["a", "b", "c"]


def test_a_press_holds_the_force_of_its_pressing_samples():
    """Against the mean taken by hand: a rest that holds 6 N for 6 samples after 4 samples of
    a grasp at 0 N presses 6 N on z; x and y never exceed the threshold: their plain means."""
    from lfdkit.segment.dnd_hmm import _pressing_mean

    f = np.zeros((10, 3))
    f[:, 0] = 0.5
    f[4:, 2] = 6.0
    f[0, 1] = -1.0
    got = _pressing_mean(f, 1.5)
    assert np.allclose(got, [0.5, -0.1, 6.0])
    assert np.allclose(f.mean(axis=0)[2], 3.6)          # what the plain mean would say


def test_a_pause_halfway_is_not_read_as_the_attractor():
    """The reach to b stops halfway for 0.4 s in three demos of six; the ZVC joins the halves
    (one segment). The DND reads a point at rest as lying at its attractor, so the pause's
    points are left out: b's attractor is as tight as without pauses and where it is. (With
    them it spread 8 cm along the reach and its target moved 4 mm.)"""
    def b_state(pause):
        demos = [three_object_demo(s, stop_short=False, pause=pause if s % 2 else 0.0)
                 for s in range(6)]
        hmm = get_segmenter("dnd", k_range=(1, 4), n_restarts=2, random_state=0).fit(demos)
        assert hmm.n_states_ == 3 and len({labs[1] for labs in hmm.labels_}) == 1
        k = next(i for i, mp in enumerate(hmm.mps_) if mp["frame"] == "b")
        dnd = hmm.dnds_[k][hmm.frames_.index("b")]
        return dnd.mean_[:3], np.sqrt(np.diag(dnd.covariance_)[:3])

    mean0, sd0 = b_state(0.0)
    mean, sd = b_state(0.4)
    assert np.all(sd < 1.5 * sd0), (sd, sd0)
    assert np.linalg.norm(mean - OFFSETS["b"]) < 0.002 and \
        np.linalg.norm(mean0 - OFFSETS["b"]) < 0.002, (mean, mean0)
