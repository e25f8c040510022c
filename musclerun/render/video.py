"""Writing the frames: the H.264 MP4 (yuv420p, so ordinary players open it) through the
ffmpeg binary of ``imageio-ffmpeg``, and the short GIF beside it (Pillow).

Packages: the MP4 is written by ``imageio-ffmpeg`` and the GIF by Pillow, both
dependencies of musclerun; :func:`check_writer_packages` names the one to install where
an environment lacks it, before anything is rendered.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from musclerun.render.errors import RenderError

GIF_FPS = 10.0  # GIF frame rate at most [frames/s]
GIF_MAX_S = 10.0  # the GIF covers at most this much of the rendered span [s]
GIF_SCALE = 2  # the GIF is this many times smaller than the video in each dimension

WRITER_PACKAGES = {"imageio_ffmpeg": ("imageio-ffmpeg", "the MP4"), "PIL": ("Pillow", "the GIF")}
"""The modules that write the video files: module -> (package to install, what it writes)."""


def check_writer_packages(modules: Sequence[str]) -> None:
    """Raise :class:`RenderError` naming the package to install for the first of ``modules``
    (keys of ``WRITER_PACKAGES``) that cannot be imported; nothing is imported."""
    from importlib.util import find_spec

    for module in modules:
        if find_spec(module) is None:
            package, what = WRITER_PACKAGES[module]
            raise RenderError(
                f"musclerun render needs the package {package} to write {what}, and it is "
                f"not installed here: pip install {package}"
            )


def open_video(out: Path, width: int, height: int, fps: float) -> Any:
    """An ffmpeg H.264 writer of RGB frames, shape (height, width, 3), to ``out`` (not
    started: send it None first)."""
    import imageio_ffmpeg

    return imageio_ffmpeg.write_frames(
        str(out),
        (width, height),
        fps=fps,
        codec="libx264",
        pix_fmt_in="rgb24",
        pix_fmt_out="yuv420p",
        quality=None,
        macro_block_size=1,
        ffmpeg_log_level="error",
        output_params=["-crf", "20", "-preset", "veryfast", "-movflags", "+faststart"],
    )


@dataclass
class GifClip:
    """The short GIF beside a video: every ``step``-th frame up to ``last_s`` [s] (the first
    ``GIF_MAX_S`` of the span), downscaled ``GIF_SCALE`` times; ``frames`` (h, w, 3) each."""

    path: Path
    step: int
    last_s: float
    frames: list[npt.NDArray[np.uint8]] = field(default_factory=list)

    @classmethod
    def for_video(cls, video: Path, fps: float, first_s: float) -> GifClip:
        """The clip of a video at ``fps`` [frames/s] whose first frame is at ``first_s`` [s]."""
        step = max(1, int(round(fps / GIF_FPS)))
        return cls(video.with_suffix(".gif"), step, first_s + GIF_MAX_S)

    def offer(self, k: int, time_s: float, frame: npt.NDArray[np.uint8]) -> None:
        """Keep video frame ``k`` (at ``time_s`` [s]) when it is one of the clip's."""
        if k % self.step == 0 and time_s <= self.last_s + 1e-9:
            self.frames.append(_downscale(frame, GIF_SCALE))


def _downscale(frame: npt.NDArray[np.uint8], k: int) -> npt.NDArray[np.uint8]:
    """Average ``k x k`` pixel blocks, (h, w, 3) -> (h // k, w // k, 3)."""
    h, w = frame.shape[0] // k * k, frame.shape[1] // k * k
    blocks = frame[:h, :w].reshape(h // k, k, w // k, k, 3).mean(axis=(1, 3))
    return np.asarray(blocks + 0.5, dtype=np.uint8)


def write_gif(path: Path, frames: list[npt.NDArray[np.uint8]], fps: float) -> None:
    from PIL import Image

    images = [Image.fromarray(f) for f in frames]
    images[0].save(
        path,
        save_all=True,
        append_images=images[1:],
        duration=int(round(1000.0 / fps)),
        loop=0,
    )
