"""The install: a wheel built without a C compiler holds every package and the bundled
examples, and ``musclerun examples`` copies them into a folder where they run.

The whole install (a fresh virtual environment, the dependencies from the package index,
simulate/analyze/sweep/optimize outside the repository) is ``.ci/wheel-smoke``, run by CI.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from musclerun.examples import SOURCE_PATTERNS, bundled_files

ROOT = Path(__file__).resolve().parents[1]


def _cli(
    *args: str | Path, env: dict[str, str] | None = None, cwd: Path | None = None
) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "musclerun.cli", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
        cwd=cwd,
    )


def _one_error_line(proc: subprocess.CompletedProcess[str]) -> str:
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, proc.stderr
    return lines[0]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The wheel of a copy of the source (what a build reads), built with CC=false."""
    work = tmp_path_factory.mktemp("wheel")
    src = work / "src"
    skip = shutil.ignore_patterns("__pycache__", "*.so", "*.pyc", "_bundled")
    for folder in ("musclerun", "models", "experiments"):
        shutil.copytree(ROOT / folder, src / folder, ignore=skip)
    for name in ("pyproject.toml", "setup.py", "MANIFEST.in", "README.md"):
        shutil.copy2(ROOT / name, src / name)
    env = {**os.environ, "CC": "false", "CXX": "false"}
    # pip's isolated build environment, as a user's pip builds (its build requirements come
    # from the package index or pip's cache, as for `make`)
    proc = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "--disable-pip-version-check"]
        + ["-w", str(work / "dist"), str(src)],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    (found,) = (work / "dist").glob("musclerun-*.whl")
    return found


def test_wheel_holds_every_package_module_and_bundled_example(wheel: Path) -> None:
    names = set(zipfile.ZipFile(wheel).namelist())
    source = ROOT / "musclerun"
    packages = sorted(p.parent.relative_to(ROOT) for p in source.rglob("__init__.py"))
    assert {str(p) for p in packages} >= {
        "musclerun",
        "musclerun/analysis",
        "musclerun/sweep",
        "musclerun/optimize",
    }
    modules = {str(p.relative_to(ROOT)) for p in source.rglob("*.py") if "_bundled" not in p.parts}
    assert not modules - names, f"modules missing from {wheel.name}"
    # the bundled files are the repository's models and experiments, every one of them
    bundled = {f"musclerun/_bundled/{f.relative}" for f in bundled_files()}
    assert {n for n in names if n.startswith("musclerun/_bundled/")} == bundled
    for folder, patterns in SOURCE_PATTERNS.items():
        for pattern in patterns:
            for path in (ROOT / folder).glob(pattern):
                assert f"musclerun/_bundled/{folder}/{path.name}" in names
    assert "musclerun/_bundled/models/hexapod.xml" in names
    assert "musclerun/_bundled/experiments/hexapod_tripod.yaml" in names
    # without a compiler the wheel has no compiled module: the step loop runs in Python
    assert not [n for n in names if n.endswith((".so", ".pyd", ".c"))]


def test_unpacked_wheel_copies_its_own_examples(wheel: Path, tmp_path: Path) -> None:
    """The examples come from the installed package data, not from a repository."""
    site = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(site)
    marked = site / "musclerun" / "_bundled" / "experiments" / "arm.yaml"
    marked.write_text(marked.read_text() + "# the installed copy\n")
    env = {**os.environ, "PYTHONPATH": str(site)}
    where = subprocess.run(  # from tmp_path: the repository's musclerun is not on the path
        [sys.executable, "-c", "import musclerun.examples as e; print(e.__file__)"],
        capture_output=True,
        text=True,
        env=env,
        timeout=60,
        cwd=tmp_path,
    )
    assert Path(where.stdout.strip()).is_relative_to(site), where.stdout + where.stderr
    out = tmp_path / "ex"
    proc = _cli("examples", "-o", out, env=env, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    for example in bundled_files():
        data = (site / "musclerun" / "_bundled" / example.relative).read_bytes()
        assert (out / example.relative).read_bytes() == data
    assert (out / "experiments" / "arm.yaml").read_text().endswith("# the installed copy\n")


def test_examples_command_copies_refuses_overwrite_and_validates(tmp_path: Path) -> None:
    out = tmp_path / "ex"
    proc = _cli("examples", "-o", out)
    assert proc.returncode == 0, proc.stderr
    expected = {f.relative for f in bundled_files()}
    copied = {str(p.relative_to(out)) for p in out.rglob("*") if p.is_file()}
    assert copied == expected
    assert {"models/hexapod.xml", "experiments/hexapod_tripod.yaml"} <= copied
    for name in expected:
        assert (out / name).read_bytes() == (ROOT / name).read_bytes()
        assert f"wrote {out / name}" in proc.stdout
    assert f"{len(expected)} files" in proc.stdout.splitlines()[-1]

    # a second copy writes nothing: the edited file stays as it is
    edited = out / "experiments" / "single_joint.yaml"
    edited.write_text(edited.read_text().replace("duration_s: 20.0", "duration_s: 3.0"))
    line = _one_error_line(_cli("examples", "-o", out))
    assert str(out / "experiments" / "arm.yaml") in line and "--force" in line
    assert "duration_s: 3.0" in edited.read_text()

    # the copied experiment finds its model in the copy
    proc = _cli("validate", edited, "--no-matrix")
    assert proc.returncode == 0, proc.stderr
    assert f"model: {(out / 'models' / 'single_joint.xml').resolve()}" in proc.stdout
    assert "duration 3.0 s" in proc.stdout

    proc = _cli("examples", "-o", out, "--force")
    assert proc.returncode == 0, proc.stderr
    assert edited.read_bytes() == (ROOT / "experiments" / "single_joint.yaml").read_bytes()


def test_examples_command_bad_output(tmp_path: Path) -> None:
    a_file = tmp_path / "file.txt"
    a_file.write_text("x")
    assert "is a file" in _one_error_line(_cli("examples", "-o", a_file))
    folder = tmp_path / "ex"
    folder.mkdir()
    (folder / "models").write_text("not a folder")
    line = _one_error_line(_cli("examples", "-o", folder, "--force"))
    assert f"{folder / 'models'} is a file" in line
    assert not (folder / "experiments").exists()  # nothing written
    assert "--output" in _one_error_line(_cli("examples"))
