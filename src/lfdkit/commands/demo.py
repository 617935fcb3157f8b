"""``lfdkit demo``: the main job, end to end, on a simulated task.

Teach (the scripted teacher demonstrates N times), learn (DND-HMM per entity with BIC, sequence
graph with transition classifiers), replay on new layouts, and write a folder with the demos,
the skill, a segmentation plot, the graph picture, one replay video and a JSON summary.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import typer


def demo(out: Path = typer.Option(Path("build/demo"), "-o", "--output",
                                  help="Folder for the demo's files."),
         task: str = typer.Option("light_bulb", "--task", help="Task to teach (lfdkit tasks)."),
         n_demos: int = typer.Option(9, "--demos", help="Teacher demonstrations."),
         classifier: str = typer.Option("knn", "--classifier",
                                        help="Transition classifier: knn or logistic."),
         trials: int = typer.Option(20, "--trials", help="New layouts to replay on."),
         workers: int = typer.Option(1, "--workers", help="Worker processes for replay."),
         video: bool = typer.Option(True, "--video/--no-video", help="Render one replay."),
         seed: int = typer.Option(0, "--seed")) -> None:
    """Teach a task, learn a skill, replay it on new layouts; write plots, video, summary."""
    from rich.console import Console
    from rich.table import Table
    from tqdm import tqdm

    from lfdkit.data import DemoStore
    from lfdkit.eval.replay import evaluate_skill, replay_once
    from lfdkit.sim import teach
    from lfdkit.structure.learn import ENTITIES, learn_sequence_graph
    from lfdkit.viz.graph import draw_sequence_graph
    from lfdkit.viz.segments import plot_segmentation

    con = Console()
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    path = out / "demos.h5"
    for stale in (path, Path(f"{path}.lock")):
        if stale.exists():
            stale.unlink()
    store = DemoStore(path)
    con.print(f"[bold]1. teach[/] {n_demos} demonstrations of {task}")
    seed_i, taught = seed, 0
    with tqdm(total=n_demos, unit="demo") as bar:
        while taught < n_demos:
            d, ok = teach(task, seed_i)
            seed_i += 1
            if ok:
                store.append(d)
                taught += 1
                bar.update()
    demos = list(store)
    con.print(f"[bold]2. learn[/] from {len(demos)} demos ({path})")
    found = {}
    # the plot shows the longest demo's segments of every entity (on the light bulb, the one
    # with the most unscrew cycles)
    shown = max(range(len(demos)), key=lambda i: demos[i].duration)
    segs: list = []

    def report(entity, hmm, segmentation):
        found[entity] = hmm.n_states_
        segs.extend(segmentation.segments[shown])
        con.print(f"   {entity}: {hmm.n_states_} primitives (BIC over K = {min(hmm.bic_)}.."
                  f"{max(hmm.bic_)})")

    skill = learn_sequence_graph(demos, task=task, k_range=(1, 15), n_restarts=2,
                                 classifier=classifier, random_state=seed, progress=report)
    skill.save(out / "skill")
    n_nodes = len(skill.structure["nodes"])
    con.print(f"   sequence graph: {n_nodes} nodes -> {out / 'skill'}")
    draw_sequence_graph(skill, out / "graph.png")
    plot_segmentation(demos[shown], segs, out / "segmentation.png",
                      title=f"{demos[shown].name}: DND-HMM primitives per entity")
    con.print(f"[bold]3. replay[/] on {trials} new layouts")
    with tqdm(total=trials, unit="trial") as bar:
        summary = evaluate_skill(skill, trials, seed=10_000 + seed, workers=workers,
                                 progress=lambda r: bar.update())
    table = Table("task", "demos", "MPs pos/ori/hand", "nodes", "success", "95% CI",
                  "failures")
    lo, hi = summary["ci95"]
    table.add_row(task, str(len(demos)),
                  "/".join(str(found.get(e, 1)) for e in ENTITIES), str(n_nodes),
                  f"{summary['successes']}/{summary['trials']}",
                  f"{100 * lo:.0f}-{100 * hi:.0f}%",
                  ", ".join(f"{k}: {v}" for k, v in summary["failures"].items()) or "-")
    con.print(table)
    files = ["demos.h5", "skill/", "graph.png", "segmentation.png", "summary.json"]
    if video:
        try:
            from lfdkit.sim.render import RenderError, render_demo, write_frames

            r = replay_once(skill, summary["seeds"][0], record=True)
            import importlib.util

            name = "replay.mp4" if importlib.util.find_spec("imageio_ffmpeg") else "replay.gif"
            write_frames(render_demo(r.demo, width=320, height=240, every=5), out / name,
                         fps=20)
            files.append(name)
        except (RenderError, ImportError) as err:
            con.print(f"[yellow]no replay video: {err}[/]")
    summary.update({"demos": len(demos), "primitives": found, "nodes": n_nodes,
                    "seconds": round(time.perf_counter() - started, 1)})
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    con.print(f"wrote {', '.join(files)} in {out} ({summary['seconds']} s)")


def register(app: typer.Typer) -> None:
    app.command()(demo)
