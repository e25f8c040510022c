"""Replay a log as a video: the logged poses drawn offscreen by MuJoCo, without simulating.

The model is rebuilt from the log's ``model.xml`` attachment; every frame sets the free
joint from ``/body`` (position, orientation w x y z) and the hinges from ``/joints``
(position, by joint name), runs ``mj_fwdPosition`` (kinematics, tendon paths, tracking
cameras) and draws the scene with :class:`mujoco.Renderer`. Muscles (tendons) are coloured
from grey (slack) to red by the force they pull with, ``sqrt(|F| / F_max)`` (``/muscles``
force; ``F_max`` from the ``musclerun.resolved`` metadata), or by the neuron activity ``y``
(``/neurons``) when the log has no forces. Frame ``k`` shows the last logged sample at or
before ``start + k / fps``. Output: H.264 MP4 (yuv420p, so ordinary players open it) via
the ffmpeg binary of ``imageio-ffmpeg``, and optionally a short GIF (Pillow).

Drawing choices (the model file is not changed): sites are hidden (the red origin and
insertion dots would read as muscle activity), tendons are at least 2 mm wide, floor
reflections are off and the shadow map is 1024 px (each costs ~2x the frame time in
software rendering), and directional lights of the world follow the torso horizontally
(their shadow map covers only ``shadowclip * extent`` around the light: a robot that walked
away would lose its shadow and leave shadow-map streaks on the floor).

OpenGL: MuJoCo picks its backend from ``MUJOCO_GL`` once, when ``mujoco`` is first
imported. :func:`ensure_gl_backend` chooses one when the variable is unset (``egl``, then
``osmesa``, each tried by creating a tiny renderer in a subprocess) and sets it in
``os.environ``; call it before anything imports ``mujoco`` (the CLI's ``render`` command
does nothing else first). When ``mujoco`` was already imported with another backend (a
Python session, the test suite), :func:`render_log` renders in a child process that has
the right ``MUJOCO_GL``; the result is the same.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from musclerun.errors import LogFormatError, MusclerunError
from musclerun.record import Log, read_log

__all__ = [
    "GLBackendError",
    "RenderError",
    "RenderResult",
    "ensure_gl_backend",
    "frame_indices",
    "render_log",
]

GL_CANDIDATES = ("egl", "osmesa")
"""Backends tried, in order, when ``MUJOCO_GL`` is unset."""

GIF_FPS = 10.0  # GIF frame rate at most [frames/s]
GIF_MAX_S = 10.0  # the GIF covers at most this much of the rendered span [s]
GIF_SCALE = 2  # the GIF is this many times smaller than the video in each dimension

SHADOW_SIZE = 1024  # shadow map [px]; MuJoCo's 4096 costs ~2x the frame time on llvmpipe
SLACK_RGBA = (0.62, 0.64, 0.68, 1.0)  # muscle colour without force
PULL_RGBA = (0.95, 0.05, 0.05, 1.0)  # muscle colour at F_max (or y = 1)
MIN_TENDON_WIDTH_M = 0.002  # thinner tendons are drawn this wide, so they show at 640x480

_PROBE = """
import mujoco
m = mujoco.MjModel.from_xml_string(
    '<mujoco><worldbody><light pos="0 0 1"/><geom size=".1"/></worldbody></mujoco>')
d = mujoco.MjData(m)
mujoco.mj_forward(m, d)
r = mujoco.Renderer(m, 8, 8)
try:
    r.update_scene(d)
    assert r.render().shape == (8, 8, 3)
finally:
    r.close()
print("ok")
"""
_CHILD = "import musclerun.render as r; r._child_main()"
_INSTALL_HINT = (
    "install Debian's libosmesa6 (apt-get install -y libosmesa6) for OSMesa, or libegl1 "
    "with a Mesa or NVIDIA driver for EGL"
)

FloatArray = npt.NDArray[np.float64]
Progress = Callable[[float], None]


class RenderError(MusclerunError):
    """A log cannot be rendered as asked (bad size, camera, time range, model)."""


class GLBackendError(RenderError):
    """No OpenGL backend for offscreen rendering works on this machine."""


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


# --------------------------------------------------------------------------------------
# OpenGL backend
# --------------------------------------------------------------------------------------

_probed: dict[str, bool] = {}


def _probe(backend: str, timeout_s: float = 120.0) -> bool:
    """Whether a tiny offscreen renderer works with ``MUJOCO_GL=backend`` (in a subprocess)."""
    if backend not in _probed:
        env = dict(os.environ, MUJOCO_GL=backend, PYOPENGL_PLATFORM=backend)
        try:
            proc = subprocess.run(
                [sys.executable, "-c", _PROBE],
                env=env,
                capture_output=True,
                text=True,
                timeout=timeout_s,
            )
            _probed[backend] = proc.returncode == 0 and proc.stdout.strip().endswith("ok")
        except (OSError, subprocess.TimeoutExpired):
            _probed[backend] = False
    return _probed[backend]


def ensure_gl_backend() -> str:
    """The OpenGL backend for offscreen rendering; sets ``MUJOCO_GL`` when it was unset.

    A ``MUJOCO_GL`` already set is kept as it is (it is the user's choice; rendering reports
    it if it fails). Otherwise ``egl``, then ``osmesa`` are tried, each by rendering a tiny
    model in a subprocess (~1 s, once per process), and the first that works is written to
    ``os.environ["MUJOCO_GL"]``. Takes effect in this process only if ``mujoco`` has not been
    imported yet: call it first thing (the CLI ``render`` command does).

    Raises:
        GLBackendError: no candidate works; the message names the package to install.
    """
    chosen = os.environ.get("MUJOCO_GL", "").strip().lower()
    if chosen:
        return chosen
    for backend in GL_CANDIDATES:
        if _probe(backend):
            os.environ["MUJOCO_GL"] = backend
            return backend
    raise GLBackendError(
        "no OpenGL backend for offscreen rendering works here (tried MUJOCO_GL="
        f"{', '.join(GL_CANDIDATES)}): {_INSTALL_HINT}"
    )


def _mujoco_backend() -> str | None:
    """The backend of an already imported ``mujoco`` (``"egl"``, ``"glfw"``, ...), else None."""
    mj = sys.modules.get("mujoco")
    if mj is None:
        return None
    context = getattr(mj, "GLContext", None)
    module = getattr(context, "__module__", "") or ""
    return module.rsplit(".", 1)[-1] or "unknown"


# --------------------------------------------------------------------------------------
# Frame times
# --------------------------------------------------------------------------------------


def frame_indices(
    time_s: FloatArray, fps: float, start_s: float | None = None, end_s: float | None = None
) -> tuple[FloatArray, npt.NDArray[np.intp]]:
    """Video frame times and, for each, the index of the sample it shows.

    Frames are at ``t0 + k / fps`` for ``t0 + k / fps <= t1`` with ``t0 = max(start_s, first
    sample)`` and ``t1 = min(end_s, last sample)``; each shows the last sample at or before
    its time (the signal is held between samples). ``time_s``: ascending sample times [s],
    shape (n,). Returns ``(frame_times (m,), sample_indices (m,))``.

    Raises:
        RenderError: no samples, a bad fps, or a time range without samples.
    """
    if not (fps > 0 and math.isfinite(fps)):
        raise RenderError(f"fps must be a positive number, got {fps}")
    if len(time_s) == 0:
        raise RenderError("the log has no samples to render")
    first, last = float(time_s[0]), float(time_s[-1])
    t0 = first if start_s is None else max(first, float(start_s))
    t1 = last if end_s is None else min(last, float(end_s))
    if start_s is not None and end_s is not None and start_s > end_s:
        raise RenderError(f"--from ({start_s:g} s) is after --to ({end_s:g} s)")
    if t0 > t1:
        raise RenderError(
            f"no samples between {t0:g} s and {t1:g} s; the log spans {first:g} s to {last:g} s"
        )
    n = int(math.floor((t1 - t0) * fps + 1e-6)) + 1
    times = t0 + np.arange(n) / fps
    idx = np.searchsorted(time_s, times + 1e-9, side="right") - 1
    return times, np.clip(idx, 0, len(time_s) - 1)


# --------------------------------------------------------------------------------------
# Rendering
# --------------------------------------------------------------------------------------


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
    backend = ensure_gl_backend()
    imported = _mujoco_backend()
    if imported is None or imported == backend:
        return _render(**params, backend=backend, progress=progress)
    return _render_in_child(params, backend, progress)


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


@dataclass
class _Replay:
    """The logged state needed to pose the model, on the sample times of ``time_s``."""

    time_s: FloatArray  # (n,)
    body_pos: FloatArray | None  # (n, 3)
    body_quat: FloatArray | None  # (n, 4), w x y z
    joint_names: list[str]
    joint_pos: FloatArray | None  # (n, n_joints)
    muscle_names: list[str]
    activity: FloatArray | None  # (n, n_muscles), 0..1


def _held(stream_t: FloatArray, values: FloatArray, t: FloatArray) -> FloatArray:
    """``values`` (on ``stream_t``) at the times ``t``: the last sample at or before each."""
    idx = np.clip(np.searchsorted(stream_t, t + 1e-9, side="right") - 1, 0, len(stream_t) - 1)
    return values[idx]


def _replay(log: Log) -> _Replay:
    """The pose and muscle streams of a log, all on the time base of the pose stream."""
    streams = log.streams
    pose_topic = next((t for t in ("/joints", "/body") if t in streams), None)
    if pose_topic is None:
        raise LogFormatError(
            f"{log.path}: nothing to render: the log has neither /joints nor /body; "
            f"topics present: {sorted(streams) or 'none'}"
        )
    t = streams[pose_topic].time_s
    body = streams.get("/body")
    joints = streams.get("/joints")
    activity, muscle_names = None, []
    if "/muscles" in streams:
        muscles = streams["/muscles"]
        muscle_names = muscles.names
        force = np.abs(muscles.fields["force"])
        f_max = _f_max(log, muscle_names)
        if f_max is None:  # not a musclerun run record: scale by the largest force seen
            f_max = np.maximum(force.max(axis=0), 1e-12)
        activity = np.sqrt(np.clip(force / f_max, 0.0, 1.0))
        activity = _held(muscles.time_s, activity, t)
    elif "/neurons" in streams:
        neurons = streams["/neurons"]
        muscle_names = neurons.names
        activity = _held(neurons.time_s, np.clip(neurons.fields["y"], 0.0, 1.0), t)
    return _Replay(
        time_s=t,
        body_pos=None if body is None else _held(body.time_s, body.fields["position"], t),
        body_quat=None if body is None else _held(body.time_s, body.fields["orientation"], t),
        joint_names=[] if joints is None else joints.names,
        joint_pos=None if joints is None else _held(joints.time_s, joints.fields["position"], t),
        muscle_names=muscle_names,
        activity=activity,
    )


def _f_max(log: Log, muscle_names: Sequence[str]) -> FloatArray | None:
    """Per-muscle F_max [N] from the ``musclerun.resolved`` metadata, or None."""
    try:
        resolved = json.loads(log.metadata["musclerun.resolved"]["json"])
        by_name = dict(zip(resolved["muscles"], resolved["F_max_N"], strict=True))
        values = np.array([float(by_name[name]) for name in muscle_names])
    except (KeyError, ValueError, TypeError):
        return None
    return values if np.all(values > 0) else None


def _load_model(log: Log) -> Any:
    import mujoco

    xml = log.attachments.get("model.xml")
    if xml is None:
        raise LogFormatError(
            f"{log.path}: no model.xml attachment (not a musclerun log?); "
            f"attachments: {sorted(log.attachments) or 'none'}"
        )
    try:
        return mujoco.MjModel.from_xml_string(xml.decode())
    except (ValueError, UnicodeDecodeError) as err:
        msg = " ".join(str(err).split())
        raise RenderError(
            f"{log.path}: the attached model.xml does not compile on its own "
            f"(files it refers to are not in the log): {msg}"
        ) from None


def _free_joint(model: Any) -> int | None:
    """The id of the model's first free joint (the torso's), or None."""
    import mujoco

    free = int(mujoco.mjtJoint.mjJNT_FREE)
    return next((j for j in range(model.njnt) if int(model.jnt_type[j]) == free), None)


def _camera(model: Any, name: str | None, log_path: Path) -> Any:
    """The camera to draw from: a camera id, or an ``MjvCamera`` (free or tracking)."""
    import mujoco

    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_CAMERA, i) for i in range(model.ncam)]
    if name is not None:
        if name not in names:
            valid = ", ".join(n for n in names if n) or "none"
            raise RenderError(f"{log_path}: the model has no camera {name!r}; cameras: {valid}")
        return names.index(name)
    free = _free_joint(model)
    torso = -1 if free is None else int(model.jnt_bodyid[free])
    modes = mujoco.mjtCamLight
    tracking = {int(modes.mjCAMLIGHT_TRACKCOM), int(modes.mjCAMLIGHT_TRACK)}
    for i in range(model.ncam):
        if int(model.cam_mode[i]) in tracking and int(model.cam_bodyid[i]) == torso:
            return i
    if model.ncam and torso < 0:
        return 0
    cam = mujoco.MjvCamera()
    mujoco.mjv_defaultFreeCamera(model, cam)
    if torso >= 0:  # a free body without a tracking camera: follow it
        cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        cam.trackbodyid = torso
        cam.elevation = -25.0
    return cam


class _Poser:
    """Writes a logged sample into ``data.qpos`` and the muscle colours into the model."""

    def __init__(self, model: Any, replay: _Replay, log_path: Path) -> None:
        import mujoco

        self.model, self.replay = model, replay
        free = _free_joint(model)
        self.free_qpos = None if free is None else int(model.jnt_qposadr[free])
        adr = []
        for name in replay.joint_names:
            j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
            if j < 0:
                raise LogFormatError(f"{log_path}: /joints names joint {name!r}, not in model.xml")
            adr.append(int(model.jnt_qposadr[j]))
        self.joint_qpos = np.array(adr, dtype=int)
        tendons = []
        for name in replay.muscle_names:
            a = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
            if a >= 0 and int(model.actuator_trntype[a]) == int(mujoco.mjtTrn.mjTRN_TENDON):
                tendons.append(int(model.actuator_trnid[a, 0]))
            else:
                tendons.append(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TENDON, name))
        self.tendon_mask = np.array([t >= 0 for t in tendons], dtype=bool)
        self.tendon_ids = np.array([t for t in tendons if t >= 0], dtype=int)
        if len(self.tendon_ids):
            model.tendon_matid[self.tendon_ids] = -1  # colour by rgba, not by a material
            model.tendon_width[self.tendon_ids] = np.maximum(
                model.tendon_width[self.tendon_ids], MIN_TENDON_WIDTH_M
            )
        self.slack = np.array(SLACK_RGBA)
        self.pull = np.array(PULL_RGBA)
        # directional lights of the world follow the torso (see the module docstring)
        directional = int(mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
        self.torso = None if free is None else int(model.jnt_bodyid[free])
        self.sun_ids = np.array(
            [
                i
                for i in range(model.nlight)
                if int(model.light_type[i]) == directional and int(model.light_bodyid[i]) == 0
            ],
            dtype=int,
        )

    def pose(self, data: Any, i: int) -> None:
        """Set sample ``i`` (positions, orientation, muscle colours); then mj_fwdPosition."""
        import mujoco

        r = self.replay
        if self.free_qpos is not None and r.body_pos is not None and r.body_quat is not None:
            q = self.free_qpos
            data.qpos[q : q + 3] = r.body_pos[i]
            data.qpos[q + 3 : q + 7] = r.body_quat[i]
        if r.joint_pos is not None and len(self.joint_qpos):
            data.qpos[self.joint_qpos] = r.joint_pos[i]
        if r.activity is not None and len(self.tendon_ids):
            a = r.activity[i][self.tendon_mask][:, None]
            self.model.tendon_rgba[self.tendon_ids] = (1.0 - a) * self.slack + a * self.pull
        mujoco.mj_fwdPosition(self.model, data)
        if self.torso is not None and len(self.sun_ids):
            data.light_xpos[self.sun_ids, :2] = data.xpos[self.torso, :2]


def _render(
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
    """Render in this process (``mujoco`` uses ``backend``)."""
    import imageio_ffmpeg
    import mujoco

    t_wall = time.perf_counter()
    log = read_log(log_path)
    replay = _replay(log)
    times, idx = frame_indices(replay.time_s, fps, start_s, end_s)
    model = _load_model(log)
    poser = _Poser(model, replay, log.path)
    cam = _camera(model, camera, log.path)
    width, height = int(size[0]), int(size[1])
    model.vis.global_.offwidth = max(int(model.vis.global_.offwidth), width)
    model.vis.global_.offheight = max(int(model.vis.global_.offheight), height)
    model.vis.quality.shadowsize = min(int(model.vis.quality.shadowsize), SHADOW_SIZE)
    data = mujoco.MjData(model)
    option = mujoco.MjvOption()
    option.sitegroup[:] = 0  # muscle origin/insertion sites would look like muscle colour
    out = Path(out_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    gif_path = out.with_suffix(".gif") if gif else None
    gif_step = max(1, int(round(fps / GIF_FPS)))
    gif_last = times[0] + GIF_MAX_S
    gif_frames: list[npt.NDArray[np.uint8]] = []
    report_every = max(1, len(idx) // 100)
    try:
        renderer = mujoco.Renderer(model, height, width)
    except Exception as err:  # the GL context: backend libraries missing or broken
        detail = " ".join(str(err).split())[:200]
        raise GLBackendError(
            f"cannot create an offscreen OpenGL context with MUJOCO_GL={backend} ({detail}); "
            f"unset MUJOCO_GL to choose one automatically, or {_INSTALL_HINT}"
        ) from None
    renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0  # 2x the cost, barely seen
    writer = imageio_ffmpeg.write_frames(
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
    try:
        writer.send(None)  # start ffmpeg
        for k, i in enumerate(idx):
            poser.pose(data, int(i))
            renderer.update_scene(data, camera=cam, scene_option=option)
            frame = renderer.render()
            writer.send(frame)
            if gif_path is not None and k % gif_step == 0 and times[k] <= gif_last + 1e-9:
                gif_frames.append(_downscale(frame, GIF_SCALE))
            if progress is not None and k % report_every == 0:
                progress(k / len(idx))
    finally:
        renderer.close()  # an unclosed Renderer raises at interpreter exit under OSMesa
        writer.close()
    if gif_path is not None:
        _write_gif(gif_path, gif_frames, fps / gif_step)
    if progress is not None:
        progress(1.0)
    return RenderResult(
        path=out,
        frames=len(idx),
        seconds=len(idx) / fps,
        fps=fps,
        size=(width, height),
        gif_path=gif_path,
        backend=backend,
        wall_time_s=time.perf_counter() - t_wall,
    )


def _downscale(frame: npt.NDArray[np.uint8], k: int) -> npt.NDArray[np.uint8]:
    """Average ``k x k`` pixel blocks, (h, w, 3) -> (h // k, w // k, 3)."""
    h, w = frame.shape[0] // k * k, frame.shape[1] // k * k
    blocks = frame[:h, :w].reshape(h // k, k, w // k, k, 3).mean(axis=(1, 3))
    return np.asarray(blocks + 0.5, dtype=np.uint8)


def _write_gif(path: Path, frames: list[npt.NDArray[np.uint8]], fps: float) -> None:
    from PIL import Image

    images = [Image.fromarray(f) for f in frames]
    images[0].save(
        path,
        save_all=True,
        append_images=images[1:],
        duration=int(round(1000.0 / fps)),
        loop=0,
    )


# --------------------------------------------------------------------------------------
# Rendering in a child process (mujoco already imported here with another backend)
# --------------------------------------------------------------------------------------

_ERRORS: dict[str, type[MusclerunError]] = {
    "GLBackendError": GLBackendError,
    "RenderError": RenderError,
    "LogFormatError": LogFormatError,
}


def _render_in_child(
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


def _child_main() -> None:
    """Entry point of the child process: render, report progress and result on stdout."""
    params = json.loads(sys.argv[1])

    def report(fraction: float) -> None:
        print(f"progress {fraction:.6f}", flush=True)

    try:
        res = _render(**params, backend=os.environ["MUJOCO_GL"], progress=report)
    except MusclerunError as err:
        print(f"error {type(err).__name__} {' '.join(str(err).split())}", flush=True)
        raise SystemExit(2) from None
    out = asdict(res)
    out["path"] = str(res.path)
    out["gif_path"] = None if res.gif_path is None else str(res.gif_path)
    print(f"result {json.dumps(out)}", flush=True)
