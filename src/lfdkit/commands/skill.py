"""``lfdkit learn``, ``lfdkit replay``, ``lfdkit graph``: skills from demo files, and back out."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from lfdkit.errors import LfdkitError

METHODS = ("dnd",)


def learn(file: Path = typer.Argument(..., help="HDF5 demo file."),
          out: Path = typer.Option(..., "-o", "--output", help="Skill directory to write."),
          method: str = typer.Option("dnd", "--method", help=f"One of {', '.join(METHODS)}."),
          k: str = typer.Option("auto", "--k", help="Primitives per entity: auto (BIC) or N."),
          k_max: int = typer.Option(15, "--k-max", help="Largest K tried by BIC."),
          restarts: int = typer.Option(3, "--restarts", help="Baum-Welch restarts per K."),
          classifier: str = typer.Option("logistic", "--classifier", help="logistic or knn."),
          seed: int = typer.Option(0, "--seed")) -> None:
    """Learn a skill from the demonstrations in FILE."""
    from rich.console import Console

    from lfdkit.data.store import load

    if method not in METHODS:
        raise LfdkitError(f"unknown method {method!r}; use one of {METHODS}")
    demos = load(file)
    if len(demos) == 0:
        raise LfdkitError(f"{file}: no demonstrations")
    con = Console(stderr=True)
    n_states = None
    if k != "auto":
        try:
            n = int(k)
        except ValueError:
            raise LfdkitError(f"--k must be 'auto' or an integer, got {k!r}") from None
        n_states = {"position": n}
    from lfdkit.structure.learn import learn_sequence_graph

    def report(entity, hmm, segmentation):
        con.print(f"  {entity}: K = {hmm.n_states_} (BIC over {sorted(hmm.bic_)})")

    with con.status(f"learning from {len(demos)} demos (DND-HMM per entity, BIC)..."):
        skill = learn_sequence_graph(list(demos), k_range=(1, k_max), n_states=n_states,
                                     n_restarts=restarts, classifier=classifier,
                                     random_state=seed, progress=report)
    skill.save(out)
    g = skill.structure
    typer.echo(f"learned {skill.task}: {len(g['nodes'])} nodes, "
               + ", ".join(f"{len(v)} {e} MPs" for e, v in skill.primitives.items())
               + f"; wrote {out}")


def replay(skill_dir: Path = typer.Argument(..., help="Skill directory."),
           trials: int = typer.Option(10, "--trials"),
           seed: int = typer.Option(1000, "--seed", help="First layout seed."),
           workers: int = typer.Option(1, "--workers", help="Worker processes."),
           video: Path = typer.Option(None, "--video", help="Render the first trial (.mp4, "
                                      ".gif or .png)."),
           max_seconds: float = typer.Option(None, "--max-seconds"),
           as_json: bool = typer.Option(False, "--json")) -> None:
    """Replay a skill on new layouts of its task; success rate, 95% CI, failure reasons."""
    from rich.progress import Progress

    from lfdkit.eval.replay import evaluate_skill, replay_once
    from lfdkit.structure.skill import Skill

    skill = Skill.load(skill_dir)
    with Progress(transient=True, disable=as_json) as bar:
        job = bar.add_task(f"replaying {skill.task}", total=trials)
        summary = evaluate_skill(skill, trials, seed, workers=workers, max_seconds=max_seconds,
                                 progress=lambda r: bar.advance(job))
    if video is not None:
        from lfdkit.sim.render import choose_backend

        choose_backend()
        from lfdkit.sim.render import render_demo, write_frames

        r = replay_once(skill, summary["seeds"][0], max_seconds=max_seconds, record=True)
        write_frames(render_demo(r.demo, every=4), video)
        summary["video"] = str(video)
    if as_json:
        keys = ("task", "trials", "successes", "success_rate", "ci95", "failures")
        typer.echo(json.dumps({k: summary[k] for k in keys}))
        return
    lo, hi = summary["ci95"]
    typer.echo(f"{summary['task']}: {summary['successes']}/{summary['trials']} succeeded "
               f"({100 * summary['success_rate']:.0f}%, 95% CI {100 * lo:.0f}-{100 * hi:.0f}%)")
    for reason, n in sorted(summary["failures"].items()):
        typer.echo(f"  {reason}: {n}")


def graph(skill_dir: Path = typer.Argument(..., help="Skill directory."),
          out: Path = typer.Option(..., "-o", "--output", help="Image to write (.png).")) -> None:
    """Draw a skill's sequence graph: nodes with their primitives and frames."""
    from lfdkit.structure.skill import Skill
    from lfdkit.viz.graph import draw_sequence_graph

    skill = Skill.load(skill_dir)
    if skill.kind != "sequence_graph":
        raise LfdkitError(f"{skill_dir}: drawing {skill.kind!r} skills is not supported yet")
    draw_sequence_graph(skill, out)
    typer.echo(f"wrote {out}")


def register(app: typer.Typer) -> None:
    app.command()(learn)
    app.command()(replay)
    app.command()(graph)
