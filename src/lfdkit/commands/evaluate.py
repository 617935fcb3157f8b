"""``lfdkit evaluate ...``: experiments that reproduce the papers' tables.

Each experiment module adds its own sub-command to :data:`evaluate_app`::

    from lfdkit.commands.evaluate import evaluate_app

    @evaluate_app.command("mocap6")
    def mocap6(...): ...

and exposes ``register(app)`` (which may do nothing else); this module adds the group itself.
"""

from __future__ import annotations

import typer

evaluate_app = typer.Typer(help="Reproduce the papers' experiments.", no_args_is_help=True)


def register(app: typer.Typer) -> None:
    app.add_typer(evaluate_app, name="evaluate")
