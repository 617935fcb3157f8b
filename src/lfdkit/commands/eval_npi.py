"""``lfdkit evaluate npi``: the NPI paper's Table 1 and generalisation curves.

Loads the models under ``--models`` (``addition``, ``sort``, ``multi``, ``max``, as written by
``lfdkit npi train``), trains the missing ones unless ``--no-train``, trains the seq2seq
baseline on the same problems, and writes ``npi_report.json`` and ``npi_curves.png``.
"""

from __future__ import annotations

import json
from pathlib import Path

import typer

from lfdkit.commands.evaluate import evaluate_app


@evaluate_app.command("npi")
def evaluate_npi(models: Path = typer.Option(Path("build/npi"), "--models",
                                             help="Folder of model folders (trained if missing)."),
                 out: Path = typer.Option(Path("build/npi/report"), "-o", "--output"),
                 n: int = typer.Option(20, "-n", help="Problems per length."),
                 train: bool = typer.Option(True, "--train/--no-train",
                                            help="Train the models that are missing."),
                 baseline_minutes: float = typer.Option(3.0, "--baseline-minutes"),
                 seed: int = typer.Option(0, "--seed"),
                 as_json: bool = typer.Option(False, "--json", help="Print JSON.")) -> None:
    """Table 1 (single / multi / +max accuracy) and curves against the seq2seq baseline."""
    import torch

    from lfdkit.commands.npi import train_with_progress
    from lfdkit.programs.npi import report
    from lfdkit.programs.npi.experiment import TRAIN_MINUTES
    from lfdkit.programs.npi.seq2seq import train_seq2seq
    from lfdkit.programs.npi.tasks import TASKS

    torch.set_num_threads(1)
    found = report.ensure_models(
        models, seed=seed, train=train,
        trainer=lambda recipe, base: train_with_progress(
            recipe, examples=None, seed=seed, base=base,
            minutes=TRAIN_MINUTES.get(recipe, 14.0)))
    baselines = {}
    for task in ("addition", "sort"):
        if task in found:
            t = TASKS[task]
            import numpy as np

            rng = np.random.default_rng([seed, list(TASKS).index(task)])
            problems = t.problems(rng, t.train_lengths, t.examples_per_length)
            baselines[task] = train_seq2seq(task, problems, seed=seed,
                                            max_seconds=baseline_minutes * 60)
    result = {"table_1": report.table_1(found, n=n),
              "curves": report.curves(found, baselines, n=n),
              "training": {k: {"seconds": m["train"]["seconds"],
                               "iterations": m["train"]["iterations"],
                               "base": m.get("base")}
                           for k, (_, m) in found.items()},
              "seq2seq_training": {k: {"train_accuracy": round(100 * b.train_accuracy_, 1),
                                       "iterations": b.iterations_,
                                       "seconds": round(b.seconds_, 1)}
                                   for k, b in baselines.items()}}
    out.mkdir(parents=True, exist_ok=True)
    (out / "npi_report.json").write_text(json.dumps(result, indent=2) + "\n")
    if result["curves"]:
        report.plot_curves(result["curves"], out / "npi_curves.png")
    if as_json:
        typer.echo(json.dumps(result, indent=2))
        return
    typer.echo("Table 1: per-sequence accuracy (%)")
    typer.echo(f"  {'task':<14}{'single':>8}{'multi':>8}{'+max':>8}")
    for task, row in result["table_1"].items():
        cells = "".join(f"{'-' if v is None else v:>8}" for v in row.values())
        typer.echo(f"  {task:<14}{cells}")
    for task, c in result["curves"].items():
        typer.echo(f"{task}: accuracy (%) by length")
        for key in ("npi", "seq2seq"):
            if key in c:
                pts = "  ".join(f"{k}:{v:g}" for k, v in zip(c["lengths"], c[key], strict=True))
                typer.echo(f"  {key:<8} {pts}")
    for k, v in result["training"].items():
        typer.echo(f"trained {k} in {v['seconds']:.0f} s ({v['iterations']} iterations)")
    for k, v in result["seq2seq_training"].items():
        typer.echo(f"seq2seq {k}: {v['train_accuracy']:g}% of its training problems after "
                   f"{v['iterations']} iterations ({v['seconds']:.0f} s)")
    typer.echo(f"wrote {out / 'npi_report.json'} and {out / 'npi_curves.png'}")


def register(app: typer.Typer) -> None:
    """The command is added to the shared ``evaluate`` group on import."""
