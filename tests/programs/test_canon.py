"""Canonicalisation: rendering, trace generator, CNN encoder, and a tiny end-to-end run."""

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

pytest.importorskip("mujoco")

from lfdkit.programs.npi import canon  # noqa: E402
from lfdkit.programs.npi.canon import CanonEnv, ShapeSet, canon_trace, distance  # noqa: E402
from lfdkit.programs.npi.errors import NPIError  # noqa: E402
from lfdkit.programs.npi.tasks import TASKS  # noqa: E402

from .test_traces import replay_acts, replay_through_interpreter  # noqa: E402

SHAPES = ShapeSet("test", [0, 1, 1_000_000])


@pytest.fixture()
def small_sets(monkeypatch):
    """Two- and one-car shape sets in place of the full ones (rendering 300 cars is slow)."""
    monkeypatch.setitem(canon.SHAPE_SETS, "seen", ShapeSet("seen", [3, 4]))
    monkeypatch.setitem(canon.SHAPE_SETS, "unseen", ShapeSet("unseen", [1_000_001]))


def test_rendering_is_deterministic_and_views_differ():
    views = SHAPES.views
    assert views.shape == (3, 24, 5, 32, 32) and views.dtype == np.uint8
    assert np.array_equal(canon.render_views([1]), views[1:2])  # a car's pixels: its seed
    # Every view of a car is a different picture, and the car is in it (not blank).
    flat = views[0].reshape(24 * 5, -1)
    assert len({v.tobytes() for v in flat}) == 24 * 5
    assert (flat.max(1) > 100).all()
    # A pose seen from the mirror side is (nearly) the mirror image: the car is symmetric.
    diff = np.abs(views[0, 3, 1].astype(int) - views[0, 21, 1, :, ::-1].astype(int))
    assert diff.mean() < 0.25 * np.abs(views[0, 3, 1].astype(int) - views[0, 6, 1]).mean() + 5


def test_seen_and_unseen_shapes_are_disjoint():
    seen, unseen = canon.SHAPE_SETS["seen"].seeds, canon.SHAPE_SETS["unseen"].seeds
    assert not set(seen) & set(unseen)
    assert canon.car_params(0) != canon.car_params(1)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(st.integers(0, 2), st.integers(0, 23), st.integers(0, 4))
def test_every_trace_ends_at_the_canonical_view(shape, az, el):
    trace = canon_trace(CanonEnv(SHAPES, shape, az, el))
    env = CanonEnv(SHAPES, shape, az, el)
    replay_acts(trace, env)
    assert env.canonical()
    acts = sum(name == "ACT" for _, name, _ in trace.events)
    assert acts == distance(az, el)  # the shortest way round
    env = replay_through_interpreter(trace, CanonEnv(SHAPES, shape, az, el), "canon", "GOTO")
    assert env.canonical()


def test_trace_structure():
    trace = canon_trace(CanonEnv(SHAPES, 0, 22, 0))
    text = trace.format(CanonEnv(SHAPES, 0, 22, 0)).splitlines()
    assert text == ["GOTO", "  HGOTO", "    RGOTO", "      ACT (RIGHT)", "      ACT (RIGHT)",
                    "  VGOTO", "    UGOTO", "      ACT (UP)"]
    assert [e[1] for e in canon_trace(CanonEnv(SHAPES, 0, 12, 4)).events[:3]] == \
        ["GOTO", "HGOTO", "LGOTO"]  # 180 degrees goes left
    assert [e[1] for e in canon_trace(CanonEnv(SHAPES, 0, 0, 1)).events] == \
        ["GOTO", "HGOTO", "VGOTO"]


def test_sampler_and_errors(small_sets):
    rng = np.random.default_rng(0)
    for d in (0, 3, 12, 15):
        name, shape, az, el = TASKS["canon"].sample(rng, d)
        assert name == "seen" and distance(az, el) == d and 0 <= shape < 2
    assert TASKS["canon-unseen"].sample(rng, None)[0] == "unseen"
    with pytest.raises(NPIError, match="no pose 16 steps"):
        TASKS["canon"].sample(rng, 16)
    with pytest.raises(NPIError, match="outside"):
        CanonEnv(SHAPES, 0, 24, 0)
    with pytest.raises(NPIError, match="not in shape set"):
        CanonEnv(SHAPES, 3, 0, 0)
    env = CanonEnv(SHAPES, 0, 0, 0)
    env.act((3, 0, 0))  # DOWN at the lowest elevation stays
    env.act((0, 0, 0))  # LEFT from 0 wraps to 345 degrees
    assert (env.az, env.el) == (23, 0)


torch = pytest.importorskip("torch")


def test_image_encoder_numpy_core_matches_torch_and_round_trips(tmp_path):
    from lfdkit.programs.npi import checkpoint
    from lfdkit.programs.npi.experiment import new_model
    from lfdkit.programs.npi.model import NumpyCore
    from lfdkit.programs.npi.train import CallSet

    torch.set_num_threads(1)
    model = new_model(["canon"], seed=2)
    traces = [canon_trace(CanonEnv(SHAPES, s, a, e)) for s, a, e in ((0, 5, 3), (2, 20, 0))]
    data = CallSet.from_traces(traces, model.config.programs)
    rows = np.arange(len(data.prog))
    b = data.batch(rows)
    with torch.no_grad():
        end, logits, arg_logits = model(b["domain"], b["prog"], b["args"], b["obs"],
                                        b["lengths"])
        end_all = model(b["domain"], b["prog"], b["args"], b["obs"])[0]
    assert torch.allclose(end[b["valid"]], end_all[b["valid"]], atol=1e-5)
    core = NumpyCore(model)
    for i in rows:
        state = core.zero_state()
        for t in range(int(data.length[i])):
            r, nxt, args = core.step("canon", int(data.prog[i]), data.args[i],
                                     data.obs[data.start[i] + t], state)
            assert r == pytest.approx(float(torch.sigmoid(end[i, t])), abs=1e-5)
            assert nxt == int(logits[i, t].argmax())
    checkpoint.save(model, tmp_path / "m")
    back, _ = checkpoint.load(tmp_path / "m")
    assert back.config == model.config
    for k, v in model.state_dict().items():
        assert torch.equal(v, back.state_dict()[k]), k


def test_train_and_eval_canon_cli(small_sets, tmp_path, capsys):
    from lfdkit.cli import main

    out = tmp_path / "canon"
    assert main(["npi", "train", "canon", "--examples", "4", "--iterations", "2",
                 "-o", str(out)]) == 0
    assert "LGOTO" in capsys.readouterr().out
    meta = json.loads((out / "npi.json").read_text())["meta"]
    assert meta["tasks"] == ["canon", "canon-unseen"]
    assert main(["npi", "eval", str(out), "-n", "2", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert set(report) == {"canon", "canon-unseen"} and set(report["canon"]) == {"any"}
    assert main(["npi", "eval", str(out), "-n", "1", "--lengths", "2,15"]) == 0
    assert "length     2" in capsys.readouterr().out
