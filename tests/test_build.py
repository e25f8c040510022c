"""A compiled extension older than its C source is refused, never run (musclerun.extensions)."""

from __future__ import annotations

import importlib
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import pytest

from musclerun import extensions, scene, steploop

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "musclerun"
EXTENSIONS = ("_steploop", "_tfencode")

STATUS = (
    "from musclerun import scene, steploop; "
    "print(steploop.__file__); print(steploop.compiled_status()); print(scene.tf_encoder_status())"
)


def _built(name: str) -> ModuleType:
    try:
        return importlib.import_module(f"musclerun.{name}")
    except ImportError:
        pytest.skip(f"the extension musclerun.{name} is not built (no C compiler?)")


def _package_copy(tmp_path: Path, edit: bool) -> Path:
    """The package with its compiled extensions in ``tmp_path/tree/musclerun``; with
    ``edit``, a comment appended to each C source (the builds are then older)."""
    target = tmp_path / "tree" / "musclerun"
    shutil.copytree(PACKAGE, target, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "setup.py", target.parent)
    for name in EXTENSIONS:  # the builds imported here (a copy of the tree may have none)
        built = Path(_built(name).__file__ or "")
        if not (target / built.name).exists():
            shutil.copy(built, target / built.name)
    if edit:
        for name in EXTENSIONS:
            with (target / f"{name}.c").open("a") as f:
                f.write("/* an edit after the build */\n")
    return target


def _run(tree: Path, args: list[str], **env: str) -> subprocess.CompletedProcess[str]:
    """A Python process that imports musclerun from ``tree`` (ahead of the editable install)."""
    environ = {k: v for k, v in os.environ.items() if k != steploop.MODE_ENV}
    environ.update(PYTHONPATH=str(tree), **env)
    return subprocess.run(
        [sys.executable, *args], cwd=tree, env=environ, capture_output=True, text=True, timeout=60
    )


@pytest.mark.parametrize("name", EXTENSIONS)
def test_the_trees_extensions_are_built_from_their_sources(name: str) -> None:
    _built(name)
    loaded = extensions.load(name)
    assert loaded.why == "", loaded.why  # the message says how to rebuild
    assert loaded.module is not None and not loaded.stale


def test_the_tree_uses_its_compiled_loop_and_encoder() -> None:
    _built("_steploop")
    _built("_tfencode")
    assert steploop.compiled_status() == ""
    assert scene.tf_encoder_status() == "" and scene._tfencode is not None


def test_an_unchanged_copy_uses_the_compiled_loop(tmp_path: Path) -> None:
    _built("_steploop")
    _built("_tfencode")
    package = _package_copy(tmp_path, edit=False)
    proc = _run(package.parent, ["-c", STATUS])
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.splitlines() == [str(package / "steploop.py"), "", ""]


def test_a_build_older_than_its_source_is_refused(tmp_path: Path) -> None:
    _built("_steploop")
    _built("_tfencode")
    package = _package_copy(tmp_path, edit=True)
    proc = _run(package.parent, ["-c", STATUS])
    assert proc.returncode == 0, proc.stderr
    where, loop, encoder = proc.stdout.splitlines()
    assert where == str(package / "steploop.py")
    build = f"{sys.executable} setup.py build_ext --inplace --force"
    rebuild = f"rebuild it: cd {package.parent} && {build}"
    for name, why in (("_steploop", loop), ("_tfencode", encoder)):
        sources = " or ".join(str(package / f) for f in extensions.SOURCES[name])
        assert why.startswith(f"{sources} changed since musclerun.{name} was built")
        assert rebuild in why
    # the command the message names rebuilds both, and the compiled code runs again
    built = _run(package.parent, ["setup.py", "-q", "build_ext", "--inplace", "--force"])
    assert built.returncode == 0, built.stderr
    proc = _run(package.parent, ["-c", STATUS])
    assert proc.stdout.splitlines() == [where, "", ""], proc.stderr


def test_an_older_build_runs_the_python_loop_and_fails_when_compiled_is_asked(
    tmp_path: Path,
) -> None:
    _built("_steploop")
    package = _package_copy(tmp_path, edit=True)
    exp = ROOT / "experiments" / "single_joint.yaml"
    cli = ["-c", "from musclerun.cli import app; app()", "simulate", str(exp), "-q"]
    sets = ["--set", "duration_s=0.2"]
    auto = _run(package.parent, [*cli, "-o", str(tmp_path / "auto.mcap"), *sets])
    assert auto.returncode == 0, auto.stderr
    assert (tmp_path / "auto.mcap").is_file()
    compiled = _run(
        package.parent,
        [*cli, "-o", str(tmp_path / "compiled.mcap"), *sets],
        MUSCLERUN_STEP_LOOP="compiled",
    )
    assert compiled.returncode == 2
    assert "Traceback" not in compiled.stderr
    errors = [x for x in compiled.stderr.splitlines() if x.startswith("error:")]
    assert len(errors) == 1
    line = errors[0]
    assert re.fullmatch(
        r"error: MUSCLERUN_STEP_LOOP=compiled: the compiled step loop cannot run this: "
        rf"{re.escape(str(package / '_steploop.c'))} or "
        rf"{re.escape(str(package / 'neuron_parameters.py'))} changed since "
        r"musclerun\._steploop was built; rebuild it: .* setup\.py build_ext --inplace --force "
        r"\(or make venv\)",
        line,
    ), line


def test_an_edit_of_the_neuron_declaration_makes_the_compiled_loop_older(
    tmp_path: Path,
) -> None:
    """The compiled loop is built from the declaration of the neuron's parameters too (its
    header is written from it): an edit of the declaration alone refuses the build."""
    _built("_steploop")
    package = _package_copy(tmp_path, edit=False)
    with (package / "neuron_parameters.py").open("a") as f:
        f.write("# an edit after the build\n")
    proc = _run(package.parent, ["-c", STATUS])
    assert proc.returncode == 0, proc.stderr
    loop = proc.stdout.splitlines()[1]
    assert f"{package / 'neuron_parameters.py'} changed since musclerun._steploop" in loop


def test_the_header_is_written_from_the_declaration() -> None:
    """setup.py writes neuron_parameters.h from musclerun.neuron_parameters: one X(key)
    per parameter, in the declaration's order."""
    from musclerun import neuron_parameters

    _built("_steploop")
    header = ROOT / "build" / "generated" / neuron_parameters.HEADER
    assert header.read_text() == neuron_parameters.c_header()
    items = re.findall(r"X\((\w+)\)", header.read_text())
    assert tuple(items) == neuron_parameters.KEYS


def test_a_build_without_the_hash_is_refused_and_a_wheel_is_trusted(tmp_path: Path) -> None:
    source = tmp_path / "_steploop.c"
    source.write_text("/* a source */\n")
    unhashed = ModuleType("musclerun._steploop")
    why = extensions.mismatch(unhashed, source)
    assert why.startswith(f"musclerun._steploop was built without the hash of {source}")
    hashed = ModuleType("musclerun._steploop")
    setattr(hashed, extensions.HASH_ATTRIBUTE, extensions.source_sha256(source))
    assert extensions.mismatch(hashed, source) == ""
    source.write_text("/* a source, edited */\n")
    assert "changed since musclerun._steploop was built" in extensions.mismatch(hashed, source)
    # an installed wheel carries no C source: its build is trusted
    assert extensions.mismatch(unhashed, tmp_path / "absent" / "_steploop.c") == ""


def test_the_venv_is_rebuilt_after_an_edit_to_a_c_source() -> None:
    makefile = (ROOT / "Makefile").read_text()
    rule = re.search(r"^\$\(STAMP\):(.*)$", makefile, re.MULTILINE)
    assert rule is not None
    needs = rule.group(1).split()
    sources = sorted(p.relative_to(ROOT).as_posix() for p in PACKAGE.glob("*.c"))
    assert sources and set(sources) <= set(needs)
    assert {"pyproject.toml", "setup.py"} <= set(needs)
