"""Transition classifiers of the sequence graph: the successor choice once a node is done."""

import numpy as np

from lfdkit.structure.sequence_graph import _Fitted


def test_knn_successor_vote_ignores_stay_samples():
    """Node 0's nearest training samples are its own "stay" samples; among the successors
    (1 and 2) the nearest is a 2. A vote over all samples would say "stay" and give the
    successors nothing to choose by."""
    x = np.array([[0.0], [0.05], [0.1], [0.15], [0.2], [3.0], [3.1], [0.9], [1.0], [1.1]])
    y = np.array([0, 0, 0, 0, 0, 1, 1, 2, 2, 2], dtype=float)
    clf = _Fitted("knn", np.array([0, 1, 2]), {"x": x, "y": y, "k": np.array([3])})
    q = np.array([[0.0]])
    np.testing.assert_allclose(clf.proba(q)[0], [1.0, 0.0, 0.0])
    np.testing.assert_allclose(clf.proba(q, among=[1, 2])[0], [0.0, 0.0, 1.0])
    # k larger than the samples left: all of them vote
    clf5 = _Fitted("knn", np.array([0, 1, 2]), {"x": x, "y": y, "k": np.array([8])})
    np.testing.assert_allclose(clf5.proba(q, among=[1])[0], [0.0, 1.0, 0.0])


def test_knn_vote_matches_sklearn():
    """The stored k-NN votes as scikit-learn's uniform-weight KNeighborsClassifier does."""
    from sklearn.neighbors import KNeighborsClassifier

    rng = np.random.default_rng(0)
    x = rng.normal(size=(40, 3))
    y = (x[:, 0] + 0.3 * rng.normal(size=40) > 0).astype(int) + 2 * (x[:, 1] > 1)
    classes = np.unique(y)
    clf = _Fitted("knn", classes, {"x": x, "y": y.astype(float), "k": np.array([5])})
    ref = KNeighborsClassifier(n_neighbors=5).fit(x, y)
    q = rng.normal(size=(25, 3))
    np.testing.assert_allclose(clf.proba(q), ref.predict_proba(q))


def test_evidence_after_a_press_starts_where_its_force_lets_go():
    """A press (5 N) whose successor's visit begins at sample 10 while the force still holds
    for two samples, then drops to 0.4 N: the evidence is the 0.05 s from sample 12 on."""
    from lfdkit.structure.sequence_graph import _after_event

    t = np.arange(40) * 0.01
    f = np.r_[np.full(12, 5.0), np.full(28, 0.4)]
    assert _after_event(f, t, 10, 40, 0.05) == (12, 17)
    assert _after_event(f, t, 10, 14, 0.05) == (12, 14)          # the visit ends first
    # a force that never lets go: from the boundary, at least one sample
    assert _after_event(np.full(40, 5.0), t, 10, 40, 0.0) == (10, 11)
