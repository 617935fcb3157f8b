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


def table_console():
    """A rich Console for result tables: the terminal's width, or 160 columns when stdout is a
    file or a pipe (rich's default of 80 cuts the columns of a logged table to stubs)."""
    import sys

    from rich.console import Console

    return Console() if sys.stdout.isatty() else Console(width=160)


def register(app: typer.Typer) -> None:
    app.add_typer(evaluate_app, name="evaluate")
