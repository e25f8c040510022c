"""Command-line usage errors as one line (``error: musclerun CMD: <problem>``), exit code 2.

Typer prints a usage error (an unknown option, ``--fps 0`` outside its range, a missing
argument) as a box of several lines; :class:`OneLineErrors`, the command group of the
``musclerun`` app, prints it as the one ``error:`` line every other user error gets.
"""

from __future__ import annotations

import importlib
import sys
from typing import Any

import typer
from typer.core import TyperGroup

# the click that typer uses (typer carries its own copy): its exceptions module
_exceptions = importlib.import_module(typer.BadParameter.__module__)
UsageError: type[Exception] = _exceptions.UsageError
ClickException: type[Exception] = _exceptions.ClickException
NoArgsIsHelpError: type[Exception] = _exceptions.NoArgsIsHelpError
Abort: type[BaseException] = typer.Abort


def usage_line(err: Any) -> str:
    """A click usage error as ``error: <command>: <problem>; see '<command> --help'``."""
    names: list[str] = []
    ctx = getattr(err, "ctx", None)
    while ctx is not None and ctx.parent is not None:  # the program's own name is left out
        names.insert(0, ctx.info_name or "")
        ctx = ctx.parent
    command = " ".join(["musclerun", *names])
    problem = " ".join(err.format_message().split()).rstrip(".")
    return f"error: {command}: {problem}; see '{command} --help'"


class OneLineErrors(TyperGroup):
    """The app's command group: usage errors become one ``error:`` line on stderr."""

    def main(  # type: ignore[override]
        self,
        args: Any = None,
        prog_name: str | None = None,
        complete_var: str | None = None,
        standalone_mode: bool = True,
        **extra: Any,
    ) -> Any:
        if not standalone_mode:
            return super().main(args, prog_name, complete_var, standalone_mode, **extra)
        try:
            rv = super().main(args, prog_name, complete_var, False, **extra)
        except NoArgsIsHelpError as err:
            err.show()  # type: ignore[attr-defined]  # the help text, as without this class
            sys.exit(err.exit_code)  # type: ignore[attr-defined]
        except UsageError as err:
            typer.echo(usage_line(err), err=True)
            sys.exit(err.exit_code)  # type: ignore[attr-defined]
        except ClickException as err:
            problem = " ".join(err.format_message().split())  # type: ignore[attr-defined]
            typer.echo(f"error: {problem}", err=True)
            sys.exit(err.exit_code)  # type: ignore[attr-defined]
        except Abort:
            typer.echo("error: aborted", err=True)
            sys.exit(1)
        sys.exit(rv if isinstance(rv, int) else 0)
