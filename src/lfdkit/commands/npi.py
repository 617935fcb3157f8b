"""``lfdkit npi ...``: train, evaluate and trace Neural Programmer-Interpreters.

torch is imported inside the commands, so ``lfdkit --help`` stays fast and works without it.
"""

from __future__ import annotations

import json
from pathlib import Path

import typer

from lfdkit.errors import LfdkitError

npi_app = typer.Typer(help="Neural Programmer-Interpreters (Reed & de Freitas 2016).",
                      no_args_is_help=True)

DEFAULT_LENGTHS = {"addition": [10, 20, 100, 500, 1000], "sort": [10, 20, 40, 60],
                   "max": [10, 20, 40], "canon": [None], "canon-unseen": [None]}
# canonicalisation: None is a uniformly random pose; a length is a distance in 15-degree steps


def _short(name: str) -> str:
    return name.split("/", 1)[-1]


def train_with_progress(recipe: str, *, examples, seed, base=None, minutes=14.0,
                        iterations=20000, quiet=False):
    """Train by ``recipe`` with a progress bar showing each program's step error."""
    from tqdm import tqdm

    from lfdkit.programs.npi.experiment import train_task

    bar = tqdm(total=iterations, desc=f"npi {recipe}", unit="it", disable=quiet, leave=False)

    def show(it: int, errors: dict) -> None:
        bar.update(it - bar.n)
        bar.set_postfix_str(" ".join(f"{_short(k)}={v:.3f}" for k, v in errors.items()))

    try:
        return train_task(recipe, examples=examples, seed=seed, base=base,
                          iterations=iterations, max_seconds=minutes * 60, callback=show)
    finally:
        bar.close()


@npi_app.command("train")
def train(task: str = typer.Argument(..., help="addition, sort, canon, multi or max."),
          examples: int = typer.Option(None, "--examples",
                                       help="Problems per training length (default: paper's)."),
          seed: int = typer.Option(0, "--seed"),
          out: Path = typer.Option(..., "-o", "--output", help="Model folder to write."),
          base: Path = typer.Option(None, "--base",
                                    help="For max: the sort or multi model to extend; for "
                                         "the others: a model to go on training."),
          minutes: float = typer.Option(None, "--minutes",
                                        help="Training time limit (default 14; multi 45)."),
          iterations: int = typer.Option(20000, "--iterations", help="Iteration limit.")) -> None:
    """Train an NPI from execution traces and save it (safetensors + JSON)."""
    from lfdkit.programs.npi import checkpoint

    base_model = previous = None
    if task == "max" and base is None:
        raise LfdkitError("npi train max needs --base MODEL_DIR (a trained sort or multi "
                          "model); its core stays frozen")
    if base is not None:
        base_model, previous = checkpoint.load(base)
        if task != "max" and previous.get("recipe") != task:
            raise LfdkitError(f"--base {base} was trained by recipe "
                              f"{previous.get('recipe')!r}, not {task!r}")
    from lfdkit.programs.npi.experiment import TRAIN_MINUTES

    if minutes is None:
        minutes = TRAIN_MINUTES.get(task, 14.0)
    model, meta = train_with_progress(task, examples=examples, seed=seed, base=base_model,
                                      minutes=minutes, iterations=iterations)
    if base is not None:
        meta["base"] = base.name
        if task != "max":  # the time and iterations of all sessions together
            meta["train"]["sessions"] = [previous["train"]["seconds"], meta["train"]["seconds"]]
            meta["train"]["seconds"] += previous["train"]["seconds"]
            meta["train"]["iterations"] += previous["train"]["iterations"]
    checkpoint.save(model, out, meta)
    tr = meta["train"]
    typer.echo(f"trained {task} in {tr['seconds']:.0f} s, {tr['iterations']} iterations -> {out}")
    for name, err in tr["errors"].items():
        typer.echo(f"  {_short(name):<12} step error {err:.4f}")


def _lengths(text: str | None) -> list[int] | None:
    if text is None:
        return None
    try:
        values = [int(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise LfdkitError(f"--lengths must be comma-separated integers, got {text!r}") from None
    if not values or min(values) < 1:
        raise LfdkitError(f"--lengths must be positive integers, got {text!r}")
    return values


@npi_app.command("eval")
def evaluate(model_dir: Path = typer.Argument(..., help="A model folder from `npi train`."),
             lengths: str = typer.Option(None, "--lengths",
                                         help="Comma-separated problem sizes (digits, items)."),
             n: int = typer.Option(20, "-n", help="Problems per length."),
             seed: int = typer.Option(1234, "--seed"),
             as_json: bool = typer.Option(False, "--json", help="Print JSON.")) -> None:
    """Per-sequence accuracy of a trained NPI on fresh problems of each length."""
    import torch

    from lfdkit.programs.npi import checkpoint
    from lfdkit.programs.npi.experiment import accuracy
    from lfdkit.programs.npi.model import NumpyCore

    torch.set_num_threads(1)
    model, meta = checkpoint.load(model_dir)
    core = NumpyCore(model)
    asked = _lengths(lengths)
    report = {}
    for task in meta.get("tasks", []):
        report[task] = {"any" if k is None else str(k): accuracy(core, task, k, n, seed=seed)
                        for k in (asked or DEFAULT_LENGTHS[task])}
    if as_json:
        typer.echo(json.dumps(report, indent=2))
        return
    for task, rows in report.items():
        typer.echo(f"{task}:")
        for k, r in rows.items():
            rate = r["steps"] / max(r["seconds"], 1e-9)
            label = "random pose" if k == "any" else f"length {k:>5}"
            typer.echo(f"  {label}: {100 * r['accuracy']:6.1f}% of {r['n']}  "
                       f"({rate:,.0f} steps/s)")


@npi_app.command("trace")
def trace(task: str = typer.Argument(..., help="addition, sort, max or canon."),
          numbers: list[int] = typer.Argument(..., help="addition: A B; sort, max: digits; "
                                              "canon: AZIMUTH ELEVATION [CAR SEED] (degrees)")
          ) -> None:
    """Print the reference execution trace, indented by call depth."""
    from lfdkit.programs.npi.tasks import TASKS

    if task == "canon":
        _trace_canon(numbers)
        return
    if task not in TASKS:
        raise LfdkitError(f"no trace generator for {task!r}; choose one of {', '.join(TASKS)}")
    if task == "addition":
        if len(numbers) != 2:
            raise LfdkitError("npi trace addition takes two numbers, e.g. 96 125")
        problem = tuple(numbers)
    else:
        problem = list(numbers)
    t = TASKS[task]
    typer.echo(t.trace(problem).format(t.make_env(problem)))


def _trace_canon(numbers: list[int]) -> None:
    from lfdkit.programs.npi import canon

    if len(numbers) not in (2, 3) or any(v % canon.STEP_DEG for v in numbers[:2]):
        raise LfdkitError("npi trace canon takes AZIMUTH ELEVATION [CAR SEED], the angles in "
                          "degrees, multiples of 15 (elevation 0-60), e.g. 90 45")
    shapes = canon.ShapeSet("trace", [numbers[2] if len(numbers) == 3 else 0])
    az, el = numbers[0] % 360 // canon.STEP_DEG, numbers[1] // canon.STEP_DEG
    env = canon.CanonEnv(shapes, 0, az, el)
    trace = canon.canon_trace(env)
    typer.echo(trace.format(env))


def register(app: typer.Typer) -> None:
    app.add_typer(npi_app, name="npi")
