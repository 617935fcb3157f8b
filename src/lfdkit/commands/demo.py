"""``lfdkit demo``: the main job, end to end, on what the library can do so far.

Today: write synthetic demonstrations with ground truth, validate and summarise them, and
project them into every task space. Later issues grow this into teach -> learn -> replay.
"""

from __future__ import annotations

from pathlib import Path

import typer


def demo(out: Path = typer.Option(Path("build/demo"), "-o", "--output",
                                  help="Folder for the demo's files."),
         seed: int = typer.Option(0, "--seed")) -> None:
    """Run the built-in demonstration of the pipeline."""
    from rich.console import Console

    from lfdkit.commands.data import _summary
    from lfdkit.data import DemoStore, project
    from lfdkit.data.synthetic import pick_and_place

    con = Console()
    out.mkdir(parents=True, exist_ok=True)
    path = out / "demos.h5"
    if path.exists():
        path.unlink()
    store = DemoStore(path)
    for i in range(3):
        store.append(pick_and_place(seed + i))
    s = _summary(path)
    con.print(f"[bold]1. demonstrations[/]: {s['demos']} demos, {s['total_steps']} steps in "
              f"{path}; channels {list(s['channels'])}")
    for d in store:
        ts = project(d)
        start = {f: ts.position["right"][f][0].round(3).tolist() for f in ts.frames}
        con.print(f"[bold]2. task spaces[/] of {d.name}: frames {ts.frames}; "
                  f"start position per frame {start}")
        con.print("   ground truth: " + ", ".join(
            f"{g.label}@{g.frame} [{g.start},{g.end})" for g in d.truth))
    con.print(f"files in {out}: {sorted(p.name for p in out.iterdir())}")


def register(app: typer.Typer) -> None:
    app.command()(demo)
