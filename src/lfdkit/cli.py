"""The ``lfdkit`` command.

Each sub-command group lives in its own module under :mod:`lfdkit.commands` and exposes
``register(app: typer.Typer) -> None``; this module finds them, so adding a command never edits
another command's file. Errors a user can cause (:class:`lfdkit.LfdkitError`) are printed to
stderr without a traceback, with exit status 1.
"""

from __future__ import annotations

import importlib
import pkgutil
import sys

import typer

from lfdkit._version import __version__
from lfdkit.errors import LfdkitError

app = typer.Typer(
    name="lfdkit",
    help="Teach a robot a multi-step task from a handful of unsegmented demonstrations.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"lfdkit {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(False, "--version", callback=_version, is_eager=True,
                                 help="Print the version and exit."),
) -> None:
    """lfdkit: learning from demonstration, end to end."""


def _register_commands() -> None:
    import lfdkit.commands as pkg

    for mod in sorted(pkgutil.iter_modules(pkg.__path__), key=lambda m: m.name):
        if mod.name.startswith("_"):
            continue
        module = importlib.import_module(f"lfdkit.commands.{mod.name}")
        register = getattr(module, "register", None)
        if register is not None:
            register(app)


_register_commands()


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status."""
    try:
        rv = app(args=argv, standalone_mode=False)
        if isinstance(rv, int):  # typer.Exit(code) comes back as the return value here
            return rv
    except LfdkitError as err:
        typer.echo(f"error: {err}", err=True)
        return 1
    except typer.Exit as ex:
        return int(ex.exit_code or 0)
    except typer.Abort:
        typer.echo("aborted", err=True)
        return 1
    except Exception as err:
        # Usage errors of the click core typer runs on (vendored in recent typer releases).
        if hasattr(err, "show") and hasattr(err, "exit_code"):
            err.show()
            return int(err.exit_code)
        raise
    return 0


if __name__ == "__main__":
    sys.exit(main())
