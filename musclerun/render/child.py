"""Rendering in a child process, for when ``mujoco`` was already imported here with
another backend: the child has the right ``MUJOCO_GL`` and reports on its stdout."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from dataclasses import asdict
from pathlib import Path
from typing import Any

from musclerun.errors import LogFormatError, MusclerunError, one_line
from musclerun.render.errors import GLBackendError, RenderError
from musclerun.render.inprocess import Progress, RenderResult, render_in_process

_CHILD = "from musclerun.render.child import child_main; child_main()"

_ERRORS: dict[str, type[MusclerunError]] = {
    "GLBackendError": GLBackendError,
    "RenderError": RenderError,
    "LogFormatError": LogFormatError,
}


def render_in_child(
    params: dict[str, Any], backend: str, progress: Progress | None
) -> RenderResult:
    env = dict(os.environ, MUJOCO_GL=backend)
    if backend in ("egl", "osmesa"):
        env["PYOPENGL_PLATFORM"] = backend
    result: dict[str, Any] | None = None
    error: tuple[str, str] | None = None
    with tempfile.TemporaryFile("w+") as err_file:
        proc = subprocess.Popen(
            [sys.executable, "-c", _CHILD, json.dumps(params)],
            env=env,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=err_file,
            text=True,
        )
        assert proc.stdout is not None
        try:
            for line in proc.stdout:
                kind, _, rest = line.rstrip("\n").partition(" ")
                if kind == "progress" and progress is not None:
                    progress(float(rest))
                elif kind == "result":
                    result = json.loads(rest)
                elif kind == "error":
                    cls, _, message = rest.partition(" ")
                    error = (cls, message)
        except BaseException:  # e.g. Ctrl-C: do not leave the child rendering
            proc.kill()
            raise
        finally:
            rc = proc.wait()
            proc.stdout.close()
        err_file.seek(0)
        stderr = err_file.read()
    if error is not None:
        raise _ERRORS.get(error[0], RenderError)(error[1])
    if rc != 0 or result is None:
        tail = " ".join(stderr.strip().splitlines()[-3:])
        raise RuntimeError(f"rendering subprocess failed (exit code {rc}): {tail}")
    result["path"] = Path(result["path"])
    result["gif_path"] = None if result["gif_path"] is None else Path(result["gif_path"])
    result["size"] = tuple(result["size"])
    return RenderResult(**result)


def child_main() -> None:
    """Entry point of the child process: render, report progress and result on stdout."""
    params = json.loads(sys.argv[1])

    def report(fraction: float) -> None:
        print(f"progress {fraction:.6f}", flush=True)

    try:
        res = render_in_process(**params, backend=os.environ["MUJOCO_GL"], progress=report)
    except MusclerunError as err:
        print(f"error {type(err).__name__} {one_line(err)}", flush=True)
        raise SystemExit(2) from None
    out = asdict(res)
    out["path"] = str(res.path)
    out["gif_path"] = None if res.gif_path is None else str(res.gif_path)
    print(f"result {json.dumps(out)}", flush=True)
