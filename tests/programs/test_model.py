"""The NPI model: NumPy core equals torch, checkpoints round-trip, a tiny model overfits."""

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("safetensors")

from lfdkit.programs.npi import checkpoint  # noqa: E402
from lfdkit.programs.npi.addition import AdditionEnv, addition_trace  # noqa: E402
from lfdkit.programs.npi.errors import ModelFileError  # noqa: E402
from lfdkit.programs.npi.experiment import new_model  # noqa: E402
from lfdkit.programs.npi.interpreter import run_program  # noqa: E402
from lfdkit.programs.npi.model import NPI, NPIConfig, NumpyCore  # noqa: E402
from lfdkit.programs.npi.sort import ArrayEnv, sort_trace  # noqa: E402
from lfdkit.programs.npi.train import (  # noqa: E402
    CallSet,
    called_programs,
    fit,
    freeze_except,
)

torch.set_num_threads(1)


def tiny(domains=("addition",), seed=0):
    model = new_model(list(domains), seed)
    cfg = NPIConfig(**{**model.config.to_dict(), "state_dim": 32, "prog_dim": 16,
                       "key_dim": 8, "hidden": 64, "head_hidden": 32})
    return NPI(cfg, seed=seed)


def test_numpy_core_matches_torch():
    model = tiny(("addition", "array"), seed=3)
    traces = [addition_trace(57, 68), sort_trace([4, 2, 3])]
    data = CallSet.from_traces(traces, model.config.programs)
    rows = np.arange(len(data.prog))
    b = data.batch(rows)
    with torch.no_grad():
        end, logits, arg_logits = model(b["domain"], b["prog"], b["args"], b["obs"])
    core = NumpyCore(model)
    for i in rows[:40]:
        state = core.zero_state()
        for t in range(int(data.length[i])):
            r, nxt, args = core.step(data.domain[i], int(data.prog[i]), data.args[i],
                                     data.obs[data.start[i] + t], state)
            assert r == pytest.approx(float(torch.sigmoid(end[i, t])), abs=1e-5)
            assert nxt == int(logits[i, t].argmax())
            assert args == tuple(int(v) for v in arg_logits[i, t].argmax(-1))


def test_checkpoint_round_trip_is_exact(tmp_path):
    model = tiny(seed=5)
    model.add_programs(["addition/EXTRA"], seed=1)
    checkpoint.save(model, tmp_path / "m", {"note": "x"})
    back, meta = checkpoint.load(tmp_path / "m")
    assert meta == {"note": "x"}
    assert back.config == model.config
    a, b = model.state_dict(), back.state_dict()
    assert a.keys() == b.keys()
    for k in a:
        assert torch.equal(a[k], b[k]), k


def test_checkpoint_errors(tmp_path):
    with pytest.raises(ModelFileError, match="not an NPI model folder"):
        checkpoint.load(tmp_path)
    checkpoint.save(tiny(), tmp_path / "m")
    doc = (tmp_path / "m" / "npi.json").read_text().replace("lfdkit.npi/1", "other/9")
    (tmp_path / "m" / "npi.json").write_text(doc)
    with pytest.raises(ModelFileError, match="schema"):
        checkpoint.load(tmp_path / "m")


PROBLEMS = [(7, 5), (36, 47), (90, 19), (3, 81)]


def test_tiny_model_overfits_and_runs_its_traces():
    model = tiny(seed=0)
    traces = [addition_trace(a, b) for a, b in PROBLEMS]
    data = CallSet.from_traces(traces, model.config.programs)
    log = fit(model, data, iterations=1500, batch_size=32, lr=3e-3, eval_every=50,
              patience=2, seed=0)
    assert log.last_errors() and max(log.last_errors().values()) == 0.0
    core = NumpyCore(model)
    for a, b in PROBLEMS:
        env = AdditionEnv(a, b)
        run_program(core, env, "ADD", max_steps=500)
        assert env.result() == a + b


def test_untrained_model_does_not_add():
    core = NumpyCore(tiny(seed=0))
    solved = 0
    for a, b in PROBLEMS:
        env = AdditionEnv(a, b)
        try:
            run_program(core, env, "ADD", max_steps=300)
        except Exception:
            continue
        solved += env.correct()
    assert solved < len(PROBLEMS)


def test_frozen_core_trains_only_new_rows():
    model = tiny(("array",), seed=1)
    rows = model.add_programs(["array/RJMP", "array/MAX"], seed=0)
    before = {k: v.clone() for k, v in model.state_dict().items()}
    top = model.index("array/BUBBLESORT")
    freeze_except(model, rows, key_rows=[top])
    data = CallSet.from_traces([sort_trace([2, 1, 3])], model.config.programs)
    from lfdkit.programs.npi.sort import max_trace
    new = CallSet.from_traces([max_trace([2, 1, 3])], model.config.programs)
    fit(model, new, iterations=5, batch_size=4, eval_every=5, replay=data, lr=1e-2)
    after = model.state_dict()
    old = [i for i in range(len(model.config.programs)) if i not in rows]
    for k in before:
        if k in ("m_prog", "m_key"):
            frozen = old if k == "m_prog" else [i for i in old if i != top]
            assert torch.equal(before[k][frozen], after[k][frozen])
            assert not torch.equal(before[k][rows], after[k][rows])
        else:
            assert torch.equal(before[k], after[k]), k
    assert not torch.equal(before["m_key"][top], after["m_key"][top])
    assert top not in called_programs(data)  # nothing calls the top-level program
    assert ArrayEnv([1]).sorted_ok()


def test_callset_keeps_each_distinct_call_once():
    programs = new_model(["array"]).config.programs
    one = CallSet.from_traces([sort_trace([5, 1, 1, 1, 1])], programs)
    two = CallSet.from_traces([sort_trace([5, 1, 1, 1, 1])] * 2, programs)
    every = CallSet.from_traces([sort_trace([5, 1, 1, 1, 1])], programs, distinct=False)
    assert len(two.prog) == len(one.prog) < len(every.prog)
    assert set(one.by_program) == set(every.by_program)
    keys = {(int(p), one.obs[s:s + n].tobytes()) for p, s, n in
            zip(one.prog, one.start, one.length, strict=True)}
    assert len(keys) == len(one.prog)
