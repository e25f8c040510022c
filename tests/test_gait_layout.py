"""The layout of ``musclerun.gait``: a module per concept, each importing only the modules
before it (no circles), and the package re-exporting every public name of its modules."""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

from musclerun import gait

# the package's modules, each allowed to import only those listed before it
ORDER = (
    "signals",
    "legs",
    "settings",
    "jsonable",
    "stance",
    "phases",
    "strides",
    "tripod",
    "classify",
    "motion",
    "analyse",
)
PACKAGE = Path(gait.__file__).parent


def _gait_imports(module: str) -> set[str]:
    """The ``musclerun.gait`` modules that ``module`` imports."""
    tree = ast.parse((PACKAGE / f"{module}.py").read_text())
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module:
            if node.level or node.module == "musclerun.gait":
                out.add(node.module or ".")
            elif node.module.startswith("musclerun.gait."):
                out.add(node.module.removeprefix("musclerun.gait."))
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.startswith("musclerun.gait"))
    return out


def test_every_module_is_in_the_order() -> None:
    on_disk = {p.stem for p in PACKAGE.glob("*.py")} - {"__init__"}
    assert on_disk == set(ORDER)


def test_modules_import_only_the_modules_before_them() -> None:
    for i, module in enumerate(ORDER):
        imported = _gait_imports(module)
        assert imported <= set(ORDER[:i]), (module, sorted(imported - set(ORDER[:i])))


def test_modules_import_no_file_io_plotting_or_mujoco() -> None:
    for module in ORDER:
        tree = ast.parse((PACKAGE / f"{module}.py").read_text())
        roots = {
            name.split(".")[0]
            for node in ast.walk(tree)
            if isinstance(node, ast.Import | ast.ImportFrom)
            for name in (
                [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module]
            )
            if name
        }
        assert roots <= {"__future__", "collections", "dataclasses", "functools", "heapq",
                         "itertools", "math", "numpy", "typing", "warnings", "musclerun"}, (
            module, roots)  # fmt: skip


def test_each_name_of_the_package_is_its_modules_own() -> None:
    """Every name ``musclerun.gait`` offers is defined in exactly one of its modules and is
    that module's object (no copy, no second definition)."""
    modules = [importlib.import_module(f"musclerun.gait.{m}") for m in ORDER]
    for name in gait.__all__:
        owners = [m for m in modules if name in vars(m) and _defines(m, name)]
        assert len(owners) == 1, (name, [m.__name__ for m in owners])
        assert getattr(gait, name) is vars(owners[0])[name], name


def _defines(module: object, name: str) -> bool:
    """Whether ``module``'s source assigns or defines ``name`` at the top level."""
    tree = ast.parse(Path(module.__file__).read_text())  # type: ignore[attr-defined]
    for node in tree.body:
        if isinstance(node, ast.FunctionDef | ast.ClassDef) and node.name == name:
            return True
        targets = node.targets if isinstance(node, ast.Assign) else (
            [node.target] if isinstance(node, ast.AnnAssign) else [])  # fmt: skip
        if any(isinstance(t, ast.Name) and t.id == name for t in targets):
            return True
    return False
