"""Start-up cost of ``musclerun analyze``: what it does not import, and that the command line
uses no private API of typer or click."""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

import typer.main

from musclerun import cli, cli_errors

PACKAGE = Path(__file__).resolve().parents[1] / "musclerun"


def test_analyze_without_figures_imports_no_matplotlib_or_mujoco(
    tmp_path: Path, single_joint_yaml: Path
) -> None:
    log = tmp_path / "sj.mcap"
    env = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"}
    subprocess.run(
        [sys.executable, "-m", "musclerun.cli", "simulate", str(single_joint_yaml), "-o",
         str(log), "-q", "--duration", "2"],
        check=True, capture_output=True, env=env,
    )  # fmt: skip
    probe = (
        "import sys\n"
        "from musclerun.cli import app\n"
        "try:\n"
        "    app(sys.argv[1:])\n"
        "except SystemExit as e:\n"
        "    assert not e.code, e.code\n"
        "heavy = ('matplotlib', 'mujoco')\n"
        "heavy = [m for m in heavy if m in sys.modules]\n"
        "print('HEAVY', heavy, file=sys.stderr)\n"
    )
    run = subprocess.run(
        [sys.executable, "-c", probe, "analyze", str(log), "--no-figures", "-o",
         str(tmp_path / "a")],
        capture_output=True, text=True, env=env,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr
    assert "HEAVY []" in run.stderr, run.stderr
    assert (tmp_path / "a" / "metrics.json").is_file()


def test_every_command_is_the_apps_kind() -> None:
    group = typer.main.get_command(cli.app)
    assert isinstance(group, cli_errors.OneLineErrors)
    for name, command in group.commands.items():  # type: ignore[attr-defined]
        assert isinstance(command, cli_errors.PlainCommand), name


def test_the_package_imports_no_private_module_of_typer_or_click() -> None:
    """Only public modules of the CLI libraries (no ``typer._coercion`` and the like)."""
    private = []
    for path in sorted(PACKAGE.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            for name in names:
                parts = name.split(".")
                if parts[0] in ("typer", "click") and any(p.startswith("_") for p in parts):
                    private.append(f"{path.name}: {name}")
    assert private == []
