"""The code trees bench.py compares, and running a measurement in one of them.

"before" is ``git archive <commit>`` of this repository unpacked into a temporary folder,
"after" is this working tree. Every measurement runs in a fresh process with
``PYTHONPATH=<tree>``, which puts that tree's ``musclerun`` ahead of the editable install
(checked: the process reports the ``musclerun.__file__`` it imported).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
MEASURE = Path(__file__).resolve().parent / "measure.py"
BASE_COMMIT = "7e477d0"


@dataclass
class Tree:
    label: str  # "before" or "after"
    root: Path
    commit: str

    def env(self) -> dict[str, str]:
        env = dict(os.environ)
        env["PYTHONPATH"] = str(self.root)
        env.pop("PYTHONSTARTUP", None)
        # as a user's Python does: compiled modules are cached in __pycache__ (a machine
        # that sets PYTHONDONTWRITEBYTECODE would otherwise recompile every module of the
        # tree in every process, and the start-up times would measure the compiler)
        env.pop("PYTHONDONTWRITEBYTECODE", None)
        return env

    def entry_point(self) -> tuple[str, str]:
        """(module, attribute) of the tree's ``musclerun`` console script."""
        scripts = tomllib.loads((self.root / "pyproject.toml").read_text())["project"]["scripts"]
        module, attr = scripts["musclerun"].split(":")
        return module, attr

    def command(self, *args: str) -> list[str]:
        """A whole ``musclerun ARGS`` process of this tree (what its console script runs)."""
        module, attr = self.entry_point()
        code = (
            f"import sys; sys.argv[0] = 'musclerun'; from {module} import {attr}; "
            f"sys.exit({attr}())"
        )
        return [sys.executable, "-c", code, *args]


def checkout_base(commit: str = BASE_COMMIT) -> Tree:
    folder = Path(tempfile.mkdtemp(prefix="musclerun-bench-base-"))
    archive = subprocess.run(
        ["git", "-C", str(ROOT), "archive", commit], capture_output=True, check=True
    ).stdout
    subprocess.run(["tar", "-x", "-C", str(folder)], input=archive, check=True)
    return Tree("before", folder, commit)


def working_tree() -> Tree:
    head = subprocess.run(
        ["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True, text=True
    ).stdout.strip()
    dirty = subprocess.run(
        ["git", "-C", str(ROOT), "status", "--porcelain", "--", "musclerun"],
        capture_output=True,
        text=True,
    ).stdout.strip()
    return Tree("after", ROOT, head + ("+uncommitted musclerun/ changes" if dirty else ""))


def remove(tree: Tree) -> None:
    if tree.root != ROOT:
        shutil.rmtree(tree.root, ignore_errors=True)


def measure(tree: Tree, kind: str, *args: str, timeout: float = 300) -> Any:
    """The result of ``measure.py KIND ARGS`` in ``tree``; None (n/a) when it fails."""
    cmd = [sys.executable, str(MEASURE), kind, *args]
    with tempfile.TemporaryDirectory() as cwd:
        try:
            proc = subprocess.run(
                cmd, env=tree.env(), cwd=cwd, capture_output=True, text=True, timeout=timeout
            )
        except subprocess.TimeoutExpired:
            print(f"  [{tree.label}] {kind}: timed out after {timeout:.0f} s", file=sys.stderr)
            return None
    out = _output(tree, kind, proc.returncode, proc.stdout, proc.stderr)
    if out is None:
        return None
    imported = Path(out["musclerun"]).resolve()
    if tree.root.resolve() not in imported.parents:
        raise RuntimeError(f"{tree.label}: imported {imported}, not the tree {tree.root}")
    return out["result"]


def measure_together(tree: Tree, n: int, kind: str, *args: str, timeout: float = 300) -> Any:
    """The results of ``n`` processes of ``measure.py KIND ARGS`` started at once (a list;
    None when any fails)."""
    cmd = [sys.executable, str(MEASURE), kind, *args]
    with tempfile.TemporaryDirectory() as cwd:
        procs = [
            subprocess.Popen(
                cmd,
                env=tree.env(),
                cwd=cwd,
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                text=True,
            )
            for _ in range(n)
        ]
        outs = [p.communicate(timeout=timeout) for p in procs]
    results = []
    for proc, (stdout, stderr) in zip(procs, outs, strict=True):
        out = _output(tree, f"{kind} x{n}", proc.returncode, stdout, stderr)
        if out is None:
            return None
        results.append(out["result"])
    return results


def _output(tree: Tree, kind: str, returncode: int, stdout: str, stderr: str) -> Any:
    """The ``BENCH-JSON`` record a measure.py process printed; None (said why) if it failed."""
    lines = [x for x in stdout.splitlines() if x.startswith("BENCH-JSON ")]
    if returncode != 0 or not lines:
        tail = (stderr or stdout).strip().splitlines()[-3:]
        print(f"  [{tree.label}] {kind} failed (n/a): {' | '.join(tail)}", file=sys.stderr)
        return None
    return json.loads(lines[-1].removeprefix("BENCH-JSON "))


def process_seconds(tree: Tree, cmd: list[str]) -> float | None:
    """Wall time of one whole process (start, imports, work, exit); None if it fails."""
    with tempfile.TemporaryDirectory() as cwd:
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, env=tree.env(), cwd=cwd, capture_output=True, text=True)
        wall = time.perf_counter() - t0
    if proc.returncode != 0:
        tail = (proc.stderr or proc.stdout).strip().splitlines()[-1:]
        print(f"  [{tree.label}] {' '.join(cmd[-3:])} failed: {tail}", file=sys.stderr)
        return None
    return wall
