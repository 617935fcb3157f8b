"""``lfdkit evaluate manschitz``: box flipping, box stacking and light bulb, as in the paper."""

from __future__ import annotations

import json

import typer

from lfdkit.commands.evaluate import evaluate_app, table_console


@evaluate_app.command("manschitz")
def manschitz(trials: int = typer.Option(20, "--trials", help="New layouts per task."),
              tasks: str = typer.Option("box_flip,box_stack,light_bulb", "--tasks"),
              workers: int = typer.Option(1, "--workers"),
              seed: int = typer.Option(0, "--seed"),
              methods: str = typer.Option("dnd", "--methods",
                                          help="Segmenters, comma-separated: dnd, endpoint "
                                               "(the paper's Fig. 10 baseline)."),
              classifier: str = typer.Option("knn", "--classifier",
                                             help="Transition classifier: knn or logistic."),
              as_json: bool = typer.Option(False, "--json")) -> None:
    """Teach (5 / 3 / 9 demos), learn and replay each task; one table."""
    from rich.console import Console
    from rich.table import Table

    from lfdkit.eval.manschitz import run_task

    con = Console(stderr=True)
    rows = [run_task(t.strip(), trials=trials, seed=seed, workers=workers, classifier=classifier,
                     method=m.strip(), log=None if as_json else con.print)
            for t in tasks.split(",") for m in methods.split(",")]
    if as_json:
        typer.echo(json.dumps(rows))
        return
    table = Table("task", "method", "demos", "MPs pos/ori/hand", "nodes", "label acc",
                  "boundary F1", "node acc", "node F1", "frames right", "success", "95% CI")
    for r in rows:
        m = r["mps"]
        table.add_row(r["task"], r["method"], str(r["demos"]),
                      f"{m.get('position')}/{m.get('orientation')}/{m.get('hand')}",
                      str(r["nodes"]), f"{r['label_accuracy']:.2f}", f"{r['boundary_f1']:.2f}",
                      f"{r['node_label_accuracy']:.2f}", f"{r['node_boundary_f1']:.2f}",
                      f"{r['frame_accuracy']:.2f}", f"{r['successes']}/{r['trials']}",
                      f"{100 * r['ci95'][0]:.0f}-{100 * r['ci95'][1]:.0f}%")
    table_console().print(table)
    con.print("label acc / boundary F1: the position primitives against the teacher's segments; "
              "node acc / node F1: the skill's nodes (position x hand) against them")


def register(app: typer.Typer) -> None:
    """The command is added to the ``evaluate`` group at import."""
