"""``lfdkit npi ...`` end to end on tiny budgets."""

import json

import pytest

from lfdkit.cli import main

from .test_traces import FIGURE_3


def test_trace_addition_prints_figure_3(capsys):
    assert main(["npi", "trace", "addition", "96", "125"]) == 0
    assert capsys.readouterr().out.splitlines() == FIGURE_3


def test_trace_needs_two_numbers(capsys):
    assert main(["npi", "trace", "addition", "96"]) == 1
    assert "two numbers" in capsys.readouterr().err


def test_unknown_task_is_a_clear_error(capsys):
    assert main(["npi", "train", "juggle", "-o", "x"]) == 1
    assert "unknown NPI task 'juggle'" in capsys.readouterr().err


def test_max_needs_a_base(capsys, tmp_path):
    assert main(["npi", "train", "max", "-o", str(tmp_path / "m")]) == 1
    assert "--base" in capsys.readouterr().err


def test_train_then_eval(tmp_path, capsys):
    pytest.importorskip("torch")
    out = tmp_path / "add"
    assert main(["npi", "train", "addition", "--examples", "1", "--iterations", "1",
                 "--seed", "3", "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "ADD1" in text and (out / "model.safetensors").is_file()
    assert main(["npi", "eval", str(out), "--lengths", "1,3", "-n", "2", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert set(report["addition"]) == {"1", "3"}
    assert all(0.0 <= r["accuracy"] <= 1.0 for r in report["addition"].values())
    assert main(["npi", "eval", str(out), "--lengths", "1,x"]) == 1
    assert "--lengths" in capsys.readouterr().err
    more = tmp_path / "more"
    assert main(["npi", "train", "addition", "--examples", "1", "--iterations", "1",
                 "--base", str(out), "-o", str(more)]) == 0
    meta = json.loads((more / "npi.json").read_text())["meta"]
    assert meta["train"]["iterations"] == 2 and meta["base"] == "add"
    assert main(["npi", "train", "sort", "--base", str(out), "-o", str(more)]) == 1
    assert "not 'sort'" in capsys.readouterr().err


def test_evaluate_npi_without_models(tmp_path, capsys):
    pytest.importorskip("torch")
    out = tmp_path / "report"
    assert main(["evaluate", "npi", "--models", str(tmp_path / "none"), "--no-train",
                 "-o", str(out), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["table_1"]["addition"] == {"single": None, "multi": None, "+max": None}
    assert json.loads((out / "npi_report.json").read_text()) == result
