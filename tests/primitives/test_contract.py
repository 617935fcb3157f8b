"""What every primitive promises: ValueError on bad input, exact round trip, no pickle."""

import json

import numpy as np
import pytest

from lfdkit.data.frames import Frame
from lfdkit.primitives import DMP, AttractorMP, CartesianDMP, QuaternionDMP

from ._data import smooth_curve, smooth_quats

T = np.linspace(0.0, 1.0, 120)


def _poses():
    return np.c_[smooth_curve(T, 3, 0), smooth_quats(T, 1)]


CASES = {
    "DMP": (lambda: DMP(n_basis=20), lambda: smooth_curve(T, 4, 3)),
    "QuaternionDMP": (lambda: QuaternionDMP(n_basis=20), lambda: smooth_quats(T, 4)),
    "CartesianDMP": (lambda: CartesianDMP(n_basis=20), _poses),
    "AttractorMP": (lambda: AttractorMP(alpha=10.0, frame=Frame.of_object("cup"),
                                        modes=("position", "force", "position")),
                    lambda: smooth_curve(T, 3, 5)),
}


def fit(name, t, y):
    make, _ = CASES[name]
    if name == "AttractorMP":
        return make().fit(t, y, forces=np.ones_like(y))
    return make().fit(t, y)


@pytest.mark.parametrize("name", CASES)
def test_bad_input_raises_value_error(name):
    y = CASES[name][1]()
    nan = y.copy()
    nan[7, 1] = np.nan
    with pytest.raises(ValueError, match="not finite at sample 7"):
        fit(name, T, nan)
    with pytest.raises(ValueError, match="at least 3"):
        fit(name, T[:2], y[:2])
    t_bad = T.copy()
    t_bad[50] = t_bad[49]
    with pytest.raises(ValueError, match="strictly increasing"):
        fit(name, t_bad, y)
    t_nan = T.copy()
    t_nan[3] = np.nan
    with pytest.raises(ValueError, match="not finite"):
        fit(name, t_nan, y)
    with pytest.raises(ValueError, match="samples"):
        fit(name, T[:-1], y)
    model = fit(name, T, y)
    with pytest.raises(ValueError, match="strictly increasing"):
        model.rollout(T[::-1])


@pytest.mark.parametrize("name", ["DMP", "QuaternionDMP", "CartesianDMP"])
def test_bad_start_goal_and_tau(name):
    model = fit(name, T, CASES[name][1]())
    with pytest.raises(ValueError):
        model.goal = np.full(7 if name == "CartesianDMP" else 2, np.nan)
    with pytest.raises(ValueError, match="tau"):
        model.tau = 0.0
    with pytest.raises(ValueError, match="tau"):
        model.rollout(tau=-1.0)
    with pytest.raises(ValueError, match="not fitted"):
        CASES[name][0]().rollout()


def test_quaternion_inputs_must_be_unit():
    q = smooth_quats(T, 0) * 1.5
    with pytest.raises(ValueError, match="unit quaternion"):
        QuaternionDMP().fit(T, q)
    model = QuaternionDMP(n_basis=10).fit(T, smooth_quats(T, 0))
    with pytest.raises(ValueError, match="unit quaternion"):
        model.goal = [2.0, 0.0, 0.0, 0.0]


def _only_plain(d):
    """Every leaf is a number, string, bool, None or a float ndarray: no objects to unpickle."""
    if isinstance(d, dict):
        return all(isinstance(k, str) and _only_plain(v) for k, v in d.items())
    if isinstance(d, list | tuple):
        return all(_only_plain(v) for v in d)
    if isinstance(d, np.ndarray):
        return d.dtype.kind == "f"
    return d is None or isinstance(d, bool | int | float | str)


def _to_disk(d, path):
    """Nested dict -> JSON + npz (arrays named by their key path) and back."""
    arrays = {}

    def strip(x, prefix):
        if isinstance(x, dict):
            return {k: strip(v, f"{prefix}{k}/") for k, v in x.items()}
        if isinstance(x, np.ndarray):
            arrays[prefix] = x
            return {"__array__": prefix}
        return x

    (path / "m.json").write_text(json.dumps(strip(d, "")))
    np.savez(path / "m.npz", **arrays)
    with np.load(path / "m.npz", allow_pickle=False) as z:
        loaded = {k: z[k] for k in z.files}

    def fill(x):
        if isinstance(x, dict):
            return loaded[x["__array__"]] if "__array__" in x else {k: fill(v)
                                                                     for k, v in x.items()}
        return x

    return fill(json.loads((path / "m.json").read_text()))


@pytest.mark.parametrize("name", CASES)
def test_serialisation_round_trip_is_exact(name, tmp_path):
    model = fit(name, T, CASES[name][1]())
    d = model.to_dict()
    assert _only_plain(d)
    back = type(model).from_dict(_to_disk(d, tmp_path))
    t = np.linspace(0, 2, 57)
    np.testing.assert_array_equal(back.rollout(t), model.rollout(t))
    d2 = back.to_dict()
    assert json.dumps({k: v for k, v in d.items() if not isinstance(v, np.ndarray | dict)}) == \
        json.dumps({k: v for k, v in d2.items() if not isinstance(v, np.ndarray | dict)})
    # an unfitted primitive round-trips too
    fresh = CASES[name][0]()
    assert type(fresh).from_dict(fresh.to_dict()).get_params() == fresh.get_params()


@pytest.mark.parametrize("name", CASES)
def test_from_dict_rejects_garbage(name):
    cls = type(CASES[name][0]())
    with pytest.raises(ValueError):
        cls.from_dict({"type": "Something", "version": 1})
    with pytest.raises(ValueError):
        cls.from_dict({"type": cls._kind, "version": 99, "params": {}})
    d = fit(name, T, CASES[name][1]()).to_dict()
    del d["params"]
    with pytest.raises(ValueError, match="malformed"):
        cls.from_dict(d)


@pytest.mark.parametrize("name", CASES)
def test_plain_json_round_trip_is_exact(name):
    """Arrays written as JSON lists (Python's float repr is exact) load back bit for bit."""
    model = fit(name, T, CASES[name][1]())
    text = json.dumps(model.to_dict(), default=lambda a: a.tolist())
    back = type(model).from_dict(json.loads(text))
    t = np.linspace(0, 2, 31)
    np.testing.assert_array_equal(back.rollout(t), model.rollout(t))
