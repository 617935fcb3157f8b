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
