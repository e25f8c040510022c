"""Every package the code imports is declared where it is used: the package's imports in
pyproject.toml's dependencies (or an optional extra), the tests', benchmarks' and studies'
in the dev extra; and ``musclerun render`` names a missing writer package in one line."""

from __future__ import annotations

import ast
import re
import sys
import tomllib
from importlib.metadata import packages_distributions
from pathlib import Path

import pytest

from musclerun import render
from musclerun.render import RenderError, check_writer_packages

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = ("tests", "benchmarks", "studies")
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]


def _name(requirement: str) -> str:
    """The normalised distribution name of ``"dask[distributed]>=2026.11"``: ``dask``."""
    return re.sub(r"[-_.]+", "-", re.split(r"[\s\[<>=!~;]", requirement, maxsplit=1)[0]).lower()


def _imports(folder: Path) -> dict[str, str]:
    """Top-level modules imported anywhere in the ``.py`` files under ``folder`` (inside
    functions too) that are neither the standard library, musclerun, nor a script of the
    repository (the benchmarks import the studies' scripts): module -> the first file that
    imports it."""
    local = {p.stem for d in SCRIPTS for p in (ROOT / d).rglob("*.py")}
    local |= {p.name for p in folder.iterdir()}
    found: dict[str, str] = {}
    for path in sorted(folder.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
                names = [node.module]
            else:
                continue
            for name in names:
                top = name.split(".")[0]
                if top in sys.stdlib_module_names or top in local or top == "musclerun":
                    continue
                found.setdefault(top, str(path.relative_to(ROOT)))
    return found


def _undeclared(imports: dict[str, str], declared: set[str]) -> list[str]:
    dists = packages_distributions()
    missing = []
    for module, where in sorted(imports.items()):
        names = {_name(d) for d in dists.get(module, [module])}
        if not names & declared:
            missing.append(f"{where}: import {module} ({' or '.join(sorted(names))})")
    return missing


RUNTIME = {_name(r) for r in PYPROJECT["dependencies"]}
EXTRAS = {_name(r) for key, reqs in PYPROJECT["optional-dependencies"].items() for r in reqs}
DEV = {_name(r) for r in PYPROJECT["optional-dependencies"]["dev"]}


def test_the_package_imports_only_declared_dependencies() -> None:
    imports = _imports(ROOT / "musclerun")
    assert {"PIL", "imageio_ffmpeg", "typer", "lz4"} <= set(imports)  # the scan sees them
    optional = {m: w for m, w in imports.items() if m == "dask"}  # the dask extra
    assert _undeclared({m: w for m, w in imports.items() if m not in optional}, RUNTIME) == []
    assert _undeclared(optional, EXTRAS) == []


@pytest.mark.parametrize("folder", SCRIPTS)
def test_tests_benchmarks_and_studies_import_declared_dev_dependencies(folder: str) -> None:
    assert _undeclared(_imports(ROOT / folder), RUNTIME | DEV) == []


def test_imageio_is_for_the_tests_only() -> None:
    assert "imageio" not in _imports(ROOT / "musclerun")
    assert "imageio" in _imports(ROOT / "tests") and "imageio" in DEV
    assert "imageio" not in RUNTIME


def test_render_writer_packages_are_runtime_dependencies_and_installed() -> None:
    for module, (package, _what) in render.WRITER_PACKAGES.items():
        assert _name(package) in RUNTIME, package
        assert module in _imports(ROOT / "musclerun"), module
    check_writer_packages(list(render.WRITER_PACKAGES))  # installed here: no error


def test_a_missing_writer_package_is_one_line_naming_it(monkeypatch: pytest.MonkeyPatch) -> None:
    module = "musclerun_test_no_such_module"
    monkeypatch.setitem(render.WRITER_PACKAGES, module, ("no-such-writer", "the MP4"))
    with pytest.raises(RenderError) as caught:
        check_writer_packages(["PIL", module])
    message = str(caught.value)
    assert "\n" not in message
    assert "needs the package no-such-writer to write the MP4" in message
    assert message.endswith("pip install no-such-writer")
