"""The ``musclerun`` command group: usage errors as one line, whole command summaries.

Typer prints a usage error (an unknown option, ``--fps 0`` outside its range, a missing
argument) as a box of several lines; :class:`OneLineErrors`, the command group of the
``musclerun`` app, prints it as the one ``error:`` line every other user error gets
(``error: musclerun CMD: <problem>``, exit code 2).

Help. ``musclerun --help`` lists each command with the first sentence of its docstring,
whole and wrapped (:func:`command_summary`): click would cut it at the first period (in
"e.g.") or with "..." at the terminal's width.
"""

from __future__ import annotations

import importlib
import inspect
import sys
from typing import Any

import typer
from typer.core import TyperCommand, TyperGroup

from musclerun.errors import one_line

# the click that typer uses (typer carries its own copy): its exceptions module
_exceptions = importlib.import_module(typer.BadParameter.__module__)
UsageError: type[Exception] = _exceptions.UsageError
ClickException: type[Exception] = _exceptions.ClickException
NoArgsIsHelpError: type[Exception] = _exceptions.NoArgsIsHelpError
Abort: type[BaseException] = typer.Abort

# words that end in a period and do not end a sentence
_ABBREVIATIONS = frozenset({"e.g.", "i.e.", "etc.", "cf.", "vs.", "w.r.t.", "approx."})


def usage_line(err: Any) -> str:
    """A click usage error as ``error: <command>: <problem>; see '<command> --help'``."""
    names: list[str] = []
    ctx = getattr(err, "ctx", None)
    while ctx is not None and ctx.parent is not None:  # the program's own name is left out
        names.insert(0, ctx.info_name or "")
        ctx = ctx.parent
    command = " ".join(["musclerun", *names])
    problem = one_line(err.format_message()).rstrip(".")
    return f"error: {command}: {problem}; see '{command} --help'"


def command_summary(command: Any) -> str:
    """The line ``musclerun --help`` shows for a command: its ``short_help``, else the first
    sentence of its help (a period ends a sentence, except in an abbreviation such as
    "e.g."), whole: the help formatter wraps it."""
    if command.short_help:
        return str(inspect.cleandoc(command.short_help))
    paragraph = inspect.cleandoc(command.help or "").split("\n\n")[0]
    words = paragraph.split()
    for i, word in enumerate(words):
        bare = word.lstrip("(").lower()
        if word.endswith(".") and bare not in _ABBREVIATIONS:
            return " ".join(words[: i + 1])
    return " ".join(words)


class PlainCommand(TyperCommand):
    """A command of the app (``@app.command(cls=PlainCommand)``): typer's command, named so
    that every command of the app is declared the same way."""


class OneLineErrors(TyperGroup):
    """The app's command group: usage errors become one ``error:`` line on stderr."""

    def format_commands(self, ctx: Any, formatter: Any) -> None:
        """The commands, each with its whole first sentence (:func:`command_summary`)."""
        rows = []
        for name in self.list_commands(ctx):
            command = self.get_command(ctx, name)
            if command is not None and not command.hidden:
                rows.append((name, command_summary(command)))
        if rows:
            with formatter.section("Commands"):
                formatter.write_dl(rows)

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
            problem = one_line(err.format_message())  # type: ignore[attr-defined]
            typer.echo(f"error: {problem}", err=True)
            sys.exit(err.exit_code)  # type: ignore[attr-defined]
        except Abort:
            typer.echo("error: aborted", err=True)
            sys.exit(1)
        sys.exit(rv if isinstance(rv, int) else 0)
