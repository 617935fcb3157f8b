"""``lfdkit info``, ``lfdkit validate``, ``lfdkit example``: look at demo files."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from lfdkit.data.demonstration import TRUTH
from lfdkit.data.store import DemoStore


def _summary(path: Path) -> dict:
    store = DemoStore(path, create=False)
    demos = []
    first = None
    for name in store.names():
        d = store.read(name, validate=False)
        if first is None:
            first = d
        demos.append({
            "name": name, "task": d.task, "source": d.source, "seed": d.meta.get("seed"),
            "steps": len(d), "duration_s": round(d.duration, 4),
            "annotations": {k: len(v) for k, v in d.annotations.items()},
            "events": len(d.events),
        })
    return {
        "file": str(path),
        "demos": len(demos),
        "total_steps": sum(d["steps"] for d in demos),
        "channels": {k: int(v.shape[1]) for k, v in sorted(first.channels.items())} if first
        else {},
        "arms": first.arms if first else [],
        "objects": first.objects if first else [],
        "tasks": sorted({d["task"] for d in demos if d["task"]}),
        "per_demo": demos,
    }


def info(file: Path = typer.Argument(..., help="An lfdkit HDF5 demo file."),
         as_json: bool = typer.Option(False, "--json", help="Print JSON.")) -> None:
    """Summarise a demo file: demos, lengths, durations, channels, objects, annotations."""
    s = _summary(file)
    if as_json:
        typer.echo(json.dumps(s, indent=1))
        return
    from rich.console import Console
    from rich.table import Table

    con = Console()
    con.print(f"[bold]{s['file']}[/]: {s['demos']} demos, {s['total_steps']} steps; "
              f"arms {s['arms']}, objects {s['objects']}, tasks {s['tasks']}")
    con.print("channels: " + ", ".join(f"{k} ({w})" for k, w in s["channels"].items()))
    table = Table("demo", "task", "source", "steps", "duration (s)", "annotations", "events")
    for d in s["per_demo"]:
        anns = ", ".join(f"{k}: {n}" for k, n in d["annotations"].items()) or "-"
        table.add_row(d["name"], str(d["task"]), str(d["source"]), str(d["steps"]),
                      f"{d['duration_s']:.2f}", anns, str(d["events"]))
    con.print(table)


def validate(file: Path = typer.Argument(..., help="An lfdkit HDF5 demo file."),
             as_json: bool = typer.Option(False, "--json", help="Print JSON.")) -> None:
    """Check every demo of a file; exit 1 with the first problem (file, demo, channel, index)."""
    from lfdkit.data.errors import DemoError

    store = DemoStore(file, create=False)
    names = store.names()
    try:
        for name in names:
            store.read(name)
    except DemoError as err:
        if as_json:
            typer.echo(json.dumps({"file": str(file), "valid": False, "error": str(err),
                                   "demo": err.demo, "channel": err.channel,
                                   "index": err.index}))
            raise typer.Exit(1) from None
        raise
    if as_json:
        typer.echo(json.dumps({"file": str(file), "valid": True, "demos": len(names)}))
    else:
        typer.echo(f"{file}: {len(names)} demos, valid")


def example(out: Path = typer.Option(..., "-o", "--output", help="HDF5 file to write."),
            n: int = typer.Option(3, "-n", help="Number of demos."),
            seed: int = typer.Option(0, "--seed")) -> None:
    """Write synthetic pick-and-place demos with ground truth (a file to try the tools on)."""
    from lfdkit.data.synthetic import pick_and_place

    if out.exists():
        out.unlink()
    store = DemoStore(out)
    for i in range(n):
        store.append(pick_and_place(seed + i))
    typer.echo(f"wrote {n} demos to {out} (ground truth under {TRUTH!r})")


def register(app: typer.Typer) -> None:
    app.command()(info)
    app.command()(validate)
    app.command()(example)
