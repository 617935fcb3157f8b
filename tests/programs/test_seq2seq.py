"""The flat seq2seq baseline: token encoding and a short training run."""

import pytest

torch = pytest.importorskip("torch")

from lfdkit.programs.npi.seq2seq import encode, seq2seq_accuracy, train_seq2seq  # noqa: E402


def test_encoding():
    src, tgt = encode("addition", (96, 125))
    assert src == [6 * 11 + 5, 9 * 11 + 2, 10 * 11 + 1]
    assert tgt == [1, 2, 2, 0]
    assert encode("sort", [3, 1, 2]) == ([3, 1, 2], [1, 2, 3])


def test_short_training_runs():
    model = train_seq2seq("sort", [[2, 1], [1, 1], [3, 0]], iterations=3, batch_size=4)
    assert len(model.solve([5, 4, 3])) == 3
    assert 0.0 <= seq2seq_accuracy(model, 3, 2) <= 1.0


def test_baseline_fits_its_training_problems_and_stops():
    problems = [[2, 1, 0], [1, 1, 3], [3, 0, 2], [0, 2, 2]]
    model = train_seq2seq("sort", problems, iterations=2000, batch_size=8, check_every=25,
                          seed=1)
    assert model.train_accuracy_ == 1.0 and model.iterations_ < 2000
    assert all(model.solve(p) == sorted(p) for p in problems)
