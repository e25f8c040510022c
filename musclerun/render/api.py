"""The entry point, :func:`render_log`: check the arguments and the writer packages,
choose the backend, and render here or in a child process."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from musclerun.errors import LogFormatError
from musclerun.render.backend import ensure_gl_backend, mujoco_backend
from musclerun.render.child import render_in_child
from musclerun.render.errors import RenderError
from musclerun.render.inprocess import Progress, RenderResult, render_in_process
from musclerun.render.video import check_writer_packages


def render_log(
    log_path: Path | str,
    out_path: Path | str,
    *,
    fps: float = 30,
    size: tuple[int, int] = (640, 480),
    start_s: float | None = None,
    end_s: float | None = None,
    camera: str | None = None,
    gif: bool = False,
    progress: Progress | None = None,
) -> RenderResult:
    """Render a musclerun log as an H.264 MP4 (and a GIF next to it with ``gif=True``).

    Args:
        log_path: the MCAP log (with its ``model.xml`` attachment).
        out_path: the ``.mp4`` file to write (parent folders are created).
        fps: video frame rate [frames/s]; the log is resampled (previous sample).
        size: ``(width, height)`` [px], both even (H.264 with yuv420p).
        start_s, end_s: the span of log time to render [s]; default: all of it.
        camera: a camera of the model by name; default: the first camera that tracks the
            torso (``track`` in the hexapod), else the model's first camera, else a free
            camera framing the model.
        gif: also write ``out_path`` with suffix ``.gif``: at most ``GIF_MAX_S`` seconds,
            ``GIF_FPS`` frames/s, half the size.
        progress: called with the fraction of frames done (0..1), ~100 times.

    Raises:
        GLBackendError: no OpenGL backend works (the message names the package).
        RenderError, LogFormatError: bad arguments, or the file is not a renderable log.
    """
    params: dict[str, Any] = {
        "log_path": str(log_path),
        "out_path": str(out_path),
        "fps": float(fps),
        "size": [int(size[0]), int(size[1])],
        "start_s": start_s,
        "end_s": end_s,
        "camera": camera,
        "gif": bool(gif),
    }
    _check_args(params)
    check_writer_packages(["imageio_ffmpeg", "PIL"] if gif else ["imageio_ffmpeg"])
    backend = ensure_gl_backend()
    imported = mujoco_backend()
    if imported is None or imported == backend:
        return render_in_process(**params, backend=backend, progress=progress)
    return render_in_child(params, backend, progress)


def _check_args(p: dict[str, Any]) -> None:
    """Argument errors that need no log or OpenGL."""
    width, height = p["size"]
    if width < 2 or height < 2 or width % 2 or height % 2:
        raise RenderError(
            f"video size {width}x{height}: width and height must be even and >= 2 "
            "(H.264 with yuv420p)"
        )
    if not (p["fps"] > 0 and math.isfinite(p["fps"])):
        raise RenderError(f"fps must be a positive number, got {p['fps']}")
    if Path(p["out_path"]).suffix.lower() != ".mp4":
        raise RenderError(f"{p['out_path']}: the video file must end in .mp4")
    if not Path(p["log_path"]).is_file():
        raise LogFormatError(f"{p['log_path']}: no such file")
