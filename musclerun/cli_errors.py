"""The ``musclerun`` command group: usage errors as one line, option values without pydantic.

Typer prints a usage error (an unknown option, ``--fps 0`` outside its range, a missing
argument) as a box of several lines; :class:`OneLineErrors`, the command group of the
``musclerun`` app, prints it as the one ``error:`` line every other user error gets
(``error: musclerun CMD: <problem>``, exit code 2).

Start-up time. Typer (0.2x) converts every option value through a pydantic ``TypeAdapter``,
which imports pydantic and builds a validator per option: some 70 ms before a command
starts. The values of this CLI are plain (a path, a float, an int in a range, a string, a
list of those), so :class:`OneLineErrors` gives each option of the command it runs a
converter (:func:`plain_value`) that gives typer's result for the usual inputs (a number
written as digits, any path) and hands every other input, and every value it would reject,
to typer's own converter, so that what is accepted and each error message stay typer's.
A typer without these internals is used as it is.

Help. ``musclerun --help`` lists each command with the first sentence of its docstring,
whole and wrapped (:func:`command_summary`): click would cut it at the first period (in
"e.g.") or with "..." at the terminal's width.
"""

from __future__ import annotations

import importlib
import inspect
import math
import re
import sys
from pathlib import Path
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

try:  # typer's value conversion (typer >= 0.2x); without it, nothing to replace
    from typer._coercion import RuntimeParam as _RuntimeParam
    from typer._coercion import build_runtime_param as _build_runtime_param
    from typer._param_types import coerce_cli_path as _coerce_cli_path
except ImportError:  # pragma: no cover - another typer
    _RuntimeParam = None  # type: ignore[assignment,misc]

# words that end in a period and do not end a sentence
_ABBREVIATIONS = frozenset({"e.g.", "i.e.", "etc.", "cf.", "vs.", "w.r.t.", "approx."})
# numbers written so that float() and int() read them as pydantic does (no "_", no blanks)
_FLOAT = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")
_INT = re.compile(r"[+-]?\d{1,18}")
_UNSET: Any = object()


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


def plain_value(descriptor: Any, value: Any, param: Any = None, ctx: Any = None) -> Any:
    """``value`` converted as typer would for a plain option type, else ``_UNSET``.

    ``descriptor`` is the option's ``typer._coercion.TypeDescriptor``. Handled: ``str``;
    ``float`` and ``int`` (with ``min``/``max``, not ``clamp``) from digits; ``pathlib.Path``
    (typer's path checks included); a list of those. Any other case, and any value outside
    its range or failing a path check, is ``_UNSET``: typer's converter decides it.
    """
    info = descriptor.parameter_info
    if getattr(info, "parser", None) is not None or getattr(info, "click_type", None):
        return _UNSET
    if descriptor.file_annotation is not None or descriptor.is_choice:
        return _UNSET
    annotation = descriptor.annotation
    if descriptor.is_list:
        if not isinstance(value, list | tuple):
            return _UNSET
        items = [_plain_leaf(annotation.__args__[0], info, v, param, ctx) for v in value]
        return _UNSET if any(v is _UNSET for v in items) else items
    return _plain_leaf(annotation, info, value, param, ctx)


def _plain_leaf(annotation: Any, info: Any, value: Any, param: Any, ctx: Any) -> Any:
    if annotation is str:
        return value if type(value) is str else _UNSET
    if annotation is float or annotation is int:
        if getattr(info, "clamp", False):
            return _UNSET
        if type(value) is annotation:
            number = value
        elif type(value) is str and (_FLOAT if annotation is float else _INT).fullmatch(value):
            number = annotation(value)
        else:
            return _UNSET
        if annotation is float and not math.isfinite(number):
            return _UNSET
        low, high = info.min, info.max
        if (low is not None and not number >= low) or (high is not None and not number <= high):
            return _UNSET
        return number
    if annotation is Path and getattr(info, "path_type", None) in (None, Path):
        if type(value) is str:
            value = Path(value)
        elif not isinstance(value, Path):
            return _UNSET
        try:
            return _coerce_cli_path(value, info, path_type=Path, param=param, ctx=ctx)
        except Exception:  # typer's converter gives the message (it checks again)
            return _UNSET
    return _UNSET


if _RuntimeParam is not None:

    class _PlainRuntimeParam(_RuntimeParam):
        """An option's converter: :func:`plain_value`, else typer's own (built then)."""

        def _coerce_value(self, value: Any, param: Any, ctx: Any) -> Any:
            descriptor = param.type_descriptor
            result = plain_value(descriptor, value, param, ctx)
            if result is not _UNSET:
                return result
            full = _build_runtime_param(descriptor)  # typer's, with pydantic
            param._runtime_param = full
            return full._coerce_value(value, param=param, ctx=ctx)


def plain_conversion(params: list[Any]) -> list[Any]:
    """Give typer's options among ``params`` the converter of :func:`plain_value` (see the
    module docstring); returns ``params``."""
    if _RuntimeParam is None:
        return params  # pragma: no cover - another typer
    for param in params:
        descriptor = getattr(param, "type_descriptor", None)
        if descriptor is None or getattr(param, "_runtime_param", _UNSET) is not None:
            continue
        param._runtime_param = _PlainRuntimeParam(
            parameter_info=descriptor.parameter_info, annotation=descriptor.annotation
        )
    return params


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
    """A command of the app (``@app.command(cls=PlainCommand)``): its option values are
    converted without pydantic where they are plain (see the module docstring)."""

    def get_params(self, ctx: Any) -> list[Any]:
        return plain_conversion(super().get_params(ctx))


class OneLineErrors(TyperGroup):
    """The app's command group: usage errors become one ``error:`` line on stderr; its
    options, as those of a :class:`PlainCommand`, are converted without pydantic."""

    def get_params(self, ctx: Any) -> list[Any]:
        return plain_conversion(super().get_params(ctx))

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
