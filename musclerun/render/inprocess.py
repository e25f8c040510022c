"""Rendering in this process (``mujoco`` imported with the chosen backend): replay the
log, frame the robot, then pose, draw and encode each frame (:class:`RenderResult`)."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from musclerun.record import read_log
from musclerun.render import playback, scene
from musclerun.render.backend import fit_offscreen, open_renderer
from musclerun.render.frames import frame_indices
from musclerun.render.muscles import force_scale, joint_muscle_radius_m, scene_option
from musclerun.render.overlay import Overlay
from musclerun.render.pose import Poser
from musclerun.render.video import GifClip, open_video, write_gif

Progress = Callable[[float], None]


@dataclass(frozen=True)
class RenderResult:
    """What :func:`render_log` wrote.

    Attributes:
        path: the MP4 file.
        frames: number of video frames.
        seconds: video duration [s] (``frames / fps``), equal to the log time it covers.
        fps: video frame rate [frames/s].
        size: ``(width, height)`` [px].
        gif_path: the GIF file, or ``None``.
        backend: the OpenGL backend used (``MUJOCO_GL``).
        wall_time_s: rendering and encoding time [s].
    """

    path: Path
    frames: int
    seconds: float
    fps: float
    size: tuple[int, int]
    gif_path: Path | None
    backend: str
    wall_time_s: float


def render_in_process(
    *,
    log_path: str,
    out_path: str,
    fps: float,
    size: Sequence[int],
    start_s: float | None,
    end_s: float | None,
    camera: str | None,
    gif: bool,
    backend: str,
    progress: Progress | None,
) -> RenderResult:
    """Render in this process (``mujoco`` uses ``backend``): replay the log, frame the
    robot, then pose, draw and encode each frame (and keep the GIF's)."""
    t_wall = time.perf_counter()
    log = read_log(log_path)
    replay = playback.replay(log)
    times, idx = frame_indices(replay.time_s, fps, start_s, end_s)
    replay = force_scale(replay, idx)
    body = playback.load_body(log)
    poser = Poser(body, replay, log.path)
    model, data = body.model, body.data
    samples = idx[np.linspace(0, len(idx) - 1, min(len(idx), scene.EXTENT_SAMPLES)).astype(int)]
    framing = scene.framing(poser, samples)
    cam = scene.camera(model, data, camera, log.path, framing)
    width, height = int(size[0]), int(size[1])
    scene.size_to_robot(model, framing, poser.tendon_ids, cam, width / height)
    poser.joint_muscle_m = joint_muscle_radius_m(framing.radius_m)
    fit_offscreen(model, width, height)
    overlay = Overlay(height, replay.key)
    option = scene_option()
    out = Path(out_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    clip = GifClip.for_video(out, fps, float(times[0])) if gif else None
    report_every = max(1, len(idx) // 100)
    renderer = open_renderer(model, width, height, backend)
    writer = open_video(out, width, height, fps)
    try:
        writer.send(None)  # start ffmpeg
        for k, i in enumerate(idx):
            poser.pose(int(i))
            renderer.update_scene(data, camera=cam, scene_option=option)
            poser.draw_joint_muscles(renderer.scene)
            frame = overlay.draw(renderer.render(), float(replay.time_s[int(i)]))
            writer.send(frame)
            if clip is not None:
                clip.offer(k, float(times[k]), frame)
            if progress is not None and k % report_every == 0:
                progress(k / len(idx))
    finally:
        renderer.close()  # an unclosed Renderer raises at interpreter exit under OSMesa
        writer.close()
    if clip is not None:
        write_gif(clip.path, clip.frames, fps / clip.step)
    if progress is not None:
        progress(1.0)
    return RenderResult(
        path=out,
        frames=len(idx),
        seconds=len(idx) / fps,
        fps=fps,
        size=(width, height),
        gif_path=None if clip is None else clip.path,
        backend=backend,
        wall_time_s=time.perf_counter() - t_wall,
    )
