"""Replay a log as a video: the logged poses drawn offscreen by MuJoCo, without simulating.

The model is rebuilt from the log's ``model.xml`` attachment; every frame sets the free
joint from ``/body`` (position, orientation w x y z) and the hinges from ``/joints``
(position, by joint name), runs ``mj_fwdPosition`` (kinematics, tendon paths, tracking
cameras) and draws the scene with :class:`mujoco.Renderer`. Muscles (tendons) are coloured
from grey (slack) to red in proportion to the force they pull with (``/muscles`` force),
full red at ``F_ref``: the 95th percentile of the pulling forces in the frames rendered,
rounded up to 1, 1.5, 2, 2.5, 3, 4, 5, 6 or 8 times a power of ten (``F_max`` is a cap the
muscles seldom reach, and most of them pull a little all the time, so a scale up to it
leaves every muscle the same pale red); or by the neuron activity ``y``
(``/neurons``) when the log has no forces. Frame ``k`` shows the last logged sample at or
before ``start + k / fps``. Output: H.264 MP4 (yuv420p, so ordinary players open it) via
the ffmpeg binary of ``imageio-ffmpeg``, and optionally a short GIF (Pillow).

Drawing choices (the model file is not changed): the default camera is framed on the
robot: it looks from the direction of the model's own camera (at least
``-CAMERA_ELEVATION_DEG`` downwards) from the distance at which the sphere around the
robot's geoms (over the rendered frames, relative to the tracked torso) spans about
``FRAME_FILL`` of the frame height, and it follows a free-moving torso (``--camera NAME``
picks a camera of the model instead). Sites are hidden (the red origin and insertion dots
would read as muscle activity); tendons are drawn at least ``TENDON_WIDTH_FRACTION`` of
that radius wide. A muscle on a fixed tendon (``body.auto_muscles``: ``<joint>_flex``,
``<joint>_ext``) has no path to draw: it is a ball ``JOINT_MUSCLE_FRACTION`` of that radius
across beside its (first) joint's anchor, coloured as the other muscles, on one side of the
joint for a negative coefficient (a flexor) and on the other for a positive one, along a
line across the joint's axis (horizontal where it can be). Each frame carries the simulated time
(``t = 24.50 s``, the time of the sample shown) in its top-left corner and a colour key of
the muscle force (``0 N`` slack grey to ``F_ref`` red) in its bottom-left corner, stamped
into the pixels with a built-in 5 x 7 bitmap font (``mujoco.Renderer`` draws no text
offscreen). Floor reflections are off and the shadow map is 1024 px (each costs ~2x the
frame time in software rendering); directional lights of the world follow the torso
horizontally. With the framed camera, their shadow map spans ``SHADOW_COVER`` robot radii
around the torso (finer shadows than the model's ``shadowclip * extent``), and the far
clipping plane is pulled in to just beyond the floor in view (see :func:`_size_to_robot`:
the model's 50 m depth range left dark specks of false shadow on the far floor that read
as objects lying there).

The world of ``musclerun.world`` is drawn as the log's ``model.xml`` has it: MuJoCo draws
the heightfield terrain itself, and the floor in view is found from every upward plane
of the world (a tilted one as it lies) and each heightfield's lowest level, not only the
highest plane (musclerun.world puts the floor just below a terrain patch, so the two
never z-fight). A free box obstacle
is placed from ``/obstacles`` (its centre); its orientation is not logged, so it is drawn
in its initial orientation (a box that tipped or turned is shown upright and unturned).
A lower leg lost in the run (``musclerun.events``, ``amputate``) is hidden from the sample
at its ``applied_at_s`` on, with the muscles attached to it. The framed camera frames the
robot only (not a box it pushes or leaves behind), and over a tilted floor it looks down by
the floor's incline more.

OpenGL: MuJoCo picks its backend from ``MUJOCO_GL`` once, when ``mujoco`` is first
imported. :func:`ensure_gl_backend` chooses one when the variable is unset (``egl``, then
``osmesa``, each tried by creating a tiny renderer in a subprocess; the variable
``MUSCLERUN_GL_BACKENDS``, a comma-separated list, replaces that list, and an empty list
tries none, as on a machine without offscreen OpenGL) and sets it in ``os.environ``; call
it before anything imports ``mujoco`` (the CLI's ``render`` command does nothing else
first). :func:`available_gl_backend` answers whether rendering can work at all (it also
tries a ``MUJOCO_GL`` that is set), and :func:`no_gl_line` is the one line to print
instead of a video when it cannot (``musclerun render --if-available``). When ``mujoco``
was already imported with another backend (a Python session, the test suite),
:func:`render_log` renders in a child process that has the right ``MUJOCO_GL``; the
result is the same.

Packages: the MP4 is written by ``imageio-ffmpeg`` and the GIF by Pillow, both
dependencies of musclerun; :func:`check_writer_packages` names the one to install where
an environment lacks it, before anything is rendered.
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
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from musclerun.errors import LogFormatError, MusclerunError, one_line
from musclerun.record import Log, read_log

__all__ = [
    "GLBackendError",
    "RenderError",
    "RenderResult",
    "available_gl_backend",
    "check_writer_packages",
    "ensure_gl_backend",
    "frame_indices",
    "gl_candidates",
    "no_gl_line",
    "render_log",
]

GL_CANDIDATES = ("egl", "osmesa")
"""Backends tried, in order, when ``MUJOCO_GL`` is unset (see :func:`gl_candidates`)."""
GL_BACKENDS_ENV = "MUSCLERUN_GL_BACKENDS"
"""Environment variable: comma-separated backends to try instead of ``GL_CANDIDATES``."""

GIF_FPS = 10.0  # GIF frame rate at most [frames/s]
GIF_MAX_S = 10.0  # the GIF covers at most this much of the rendered span [s]
GIF_SCALE = 2  # the GIF is this many times smaller than the video in each dimension

SHADOW_SIZE = 1024  # shadow map [px]; MuJoCo's 4096 costs ~2x the frame time on llvmpipe
SHADOW_COVER = 4.0  # the shadow map of a directional light spans 4 robot radii each way
DEPTH_MARGIN = 1.5  # far clipping plane: 1.5 x the farthest floor in view or light height
SLACK_RGBA = (0.62, 0.64, 0.68, 1.0)  # muscle colour without force
PULL_RGBA = (0.95, 0.05, 0.05, 1.0)  # muscle colour at F_ref (or y = 1)
FORCE_PERCENTILE = 95.0  # F_ref: this percentile of the log's pulling forces, rounded up
_NICE = (1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0)
HIDDEN_GROUP = 5  # tendons of a lost leg are moved to this group, which is not drawn
MIN_TENDON_WIDTH_M = 0.002  # thinner tendons are drawn this wide, so they show at 640x480
TENDON_WIDTH_FRACTION = 0.012  # ... and at least this fraction of the robot's radius
JOINT_MUSCLE_FRACTION = 0.03  # a fixed-tendon muscle: a ball this fraction of the radius
CAMERA_AZIMUTH_DEG = 115.0  # framed camera without a model camera: from the front right
CAMERA_ELEVATION_DEG = -35.0  # ... looking down at least this much (no horizon in view)
FIXED_ELEVATION_DEG = -50.0  # ... and this much at a robot fixed to the world (over its stand)
FRAME_FILL = 1.4  # the robot's bounding sphere spans this fraction of the frame height
EXTENT_SAMPLES = 25  # frames posed to measure the robot's extent for the camera
TEXT_RGB = (255, 255, 255)  # overlay text
TEXT_BOX_ALPHA = 0.6  # darkening of the box behind the overlay text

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


def gl_candidates() -> tuple[str, ...]:
    """The backends to try when ``MUJOCO_GL`` is unset: ``MUSCLERUN_GL_BACKENDS`` if set
    (comma-separated; empty or ``none``: none at all), else ``GL_CANDIDATES``."""
    value = os.environ.get(GL_BACKENDS_ENV)
    if value is None:
        return tuple(GL_CANDIDATES)
    names = [v.strip().lower() for v in value.split(",")]
    return tuple(n for n in names if n and n != "none")


def available_gl_backend() -> str | None:
    """The OpenGL backend rendering would use, or None where none works.

    Unlike :func:`ensure_gl_backend`, a ``MUJOCO_GL`` that is set is tried too (a broken
    one gives None). Without ``MUJOCO_GL``, the first working candidate is set in it.
    """
    chosen = os.environ.get("MUJOCO_GL", "").strip().lower()
    if chosen:
        return chosen if _probe(chosen) else None
    try:
        return ensure_gl_backend()
    except GLBackendError:
        return None


def no_gl_line(command: str = "musclerun render") -> str:
    """The one line printed instead of a video where no OpenGL backend works."""
    chosen = os.environ.get("MUJOCO_GL", "").strip()
    candidates = gl_candidates()
    if chosen:
        tried = f"MUJOCO_GL={chosen} does not work"
    elif candidates:
        tried = f"tried MUJOCO_GL={', '.join(candidates)}"
    else:
        tried = f"no backend to try: {GL_BACKENDS_ENV} is empty"
    return (
        f"video skipped: no offscreen OpenGL here ({tried}); for the video, install "
        f"libosmesa6 (Debian: apt-get install -y libosmesa6) and run: {command}"
    )


def ensure_gl_backend() -> str:
    """The OpenGL backend for offscreen rendering; sets ``MUJOCO_GL`` when it was unset.

    A ``MUJOCO_GL`` already set is kept as it is (it is the user's choice; rendering reports
    it if it fails). Otherwise ``egl``, then ``osmesa`` are tried, each by rendering a tiny
    model in a subprocess (~1 s, once per process), and the first that works is written to
    ``os.environ["MUJOCO_GL"]`` (the list: :func:`gl_candidates`). Takes effect in this
    process only if ``mujoco`` has not been imported yet: call it first thing (the CLI
    ``render`` command does).

    Raises:
        GLBackendError: no candidate works; the message names the package to install.
    """
    chosen = os.environ.get("MUJOCO_GL", "").strip().lower()
    if chosen:
        return chosen
    candidates = gl_candidates()
    for backend in candidates:
        if _probe(backend):
            os.environ["MUJOCO_GL"] = backend
            return backend
    raise GLBackendError(
        "no OpenGL backend for offscreen rendering works here (tried MUJOCO_GL="
        f"{', '.join(candidates) or 'none'}): {_INSTALL_HINT}"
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
    check_writer_packages(["imageio_ffmpeg", "PIL"] if gif else ["imageio_ffmpeg"])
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
    force: FloatArray | None = None  # (n, n_muscles), |F| [N], when the log has /muscles
    key: tuple[str, str] | None = None  # colour key labels at activity 0 and 1
    obstacle_names: list[str] = field(default_factory=list)  # /obstacles (geom names)
    obstacle_pos: FloatArray | None = None  # (n, 3 n_obstacles), geom centres [m]
    amputations: list[tuple[float, list[str]]] = field(default_factory=list)  # (t [s], bodies)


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
    activity, force, muscle_names, key = None, None, [], None
    if "/muscles" in streams:
        muscles = streams["/muscles"]
        muscle_names = muscles.names
        force = _held(muscles.time_s, np.abs(np.nan_to_num(muscles.fields["force"])), t)
    elif "/neurons" in streams:
        neurons = streams["/neurons"]
        muscle_names = neurons.names
        activity = _held(neurons.time_s, np.clip(neurons.fields["y"], 0.0, 1.0), t)
        key = ("y 0", "1")
    obstacles = streams.get("/obstacles")
    return _Replay(
        time_s=t,
        body_pos=None if body is None else _held(body.time_s, body.fields["position"], t),
        body_quat=None if body is None else _held(body.time_s, body.fields["orientation"], t),
        joint_names=[] if joints is None else joints.names,
        joint_pos=None if joints is None else _held(joints.time_s, joints.fields["position"], t),
        muscle_names=muscle_names,
        activity=activity,
        force=force,
        key=key,
        obstacle_names=[] if obstacles is None else obstacles.names,
        obstacle_pos=None
        if obstacles is None
        else _held(obstacles.time_s, obstacles.fields["position"], t),
        amputations=_amputations(log),
    )


def _amputations(log: Log) -> list[tuple[float, list[str]]]:
    """The legs lost during the run (``musclerun.events``, kind ``amputate``): the time it
    happened (``applied_at_s``) [s] and the bodies of the lower leg, for each; events that
    never happened (a run shorter than their time) are left out."""
    record = log.metadata.get("musclerun.events")
    if record is None:
        return []
    try:
        events = json.loads(record.get("json", "[]"))
    except ValueError as err:
        raise LogFormatError(f"{log.path}: musclerun.events is not JSON: {err}") from None
    return [
        (float(e["applied_at_s"]), [str(b) for b in e.get("lower_leg", [])])
        for e in events
        if isinstance(e, dict) and e.get("kind") == "amputate" and "applied_at_s" in e
    ]


def _force_scale(replay: _Replay, idx: npt.NDArray[np.intp]) -> _Replay:
    """``replay`` with the muscle colours of a force log: ``|F| / F_ref`` (0..1) with
    ``F_ref`` from the samples ``idx`` that are rendered (see the module docstring)."""
    if replay.force is None or not replay.muscle_names:
        return replay
    shown = replay.force[idx]
    f_ref = _nice_ceil(float(np.percentile(shown, FORCE_PERCENTILE)) if shown.size else 0.0)
    activity = np.clip(replay.force / f_ref, 0.0, 1.0)
    return replace(replay, activity=activity, key=("0 N", f"{f_ref:g} N"))


def _nice_ceil(value: float) -> float:
    """The smallest of 1, 1.5, 2, 2.5, 3, 4, 5, 6, 8 times a power of ten >= ``value`` (1 if
    ``value`` <= 0)."""
    if not (value > 0 and math.isfinite(value)):
        return 1.0
    scale = 10.0 ** math.floor(math.log10(value))
    return next(n * scale for n in _NICE if n * scale >= value * (1 - 1e-12))


def _load_body(log: Log) -> Any:
    """The body the run simulated (:func:`musclerun.provenance.body_of`): the log's
    ``model.xml`` with its ``assets/`` files, mapped by the logged ``body:`` section."""
    from musclerun.errors import ModelError
    from musclerun.provenance import body_of

    try:
        return body_of(log.path, log.metadata, log.attachments)
    except ModelError as err:
        raise RenderError(str(err)) from None


def _camera(model: Any, data: Any, name: str | None, log_path: Path, framing: _Framing) -> Any:
    """The camera to draw from: a model camera's id (``name``), else a framed ``MjvCamera``.

    The framed camera looks at the robot from the direction of the model's own view (its
    first camera that tracks the torso, else its first camera, else ``CAMERA_AZIMUTH_DEG``),
    at least ``-CAMERA_ELEVATION_DEG`` downwards (``-FIXED_ELEVATION_DEG`` at a robot
    without a free joint, so that a stand does not hide the limb; plus the incline of a
    tilted floor under the robot, so that looking downhill shows no horizon either; see
    :func:`_floor_tilt_deg`), at the distance at which
    the robot's bounding sphere spans about ``FRAME_FILL`` of the frame height. It tracks
    the torso of a free-moving robot (``mjCAMERA_TRACKING``: looks at the torso's subtree
    centre of mass) and stays put for a robot fixed to the world, turned round when it
    would look at the moving limbs across the parts fixed to the world. ``data``: posed
    (``cam_xmat`` is read).
    """
    import mujoco

    from musclerun import readouts

    if name is not None:
        names = readouts.names(model, "camera")
        if name not in names:
            valid = ", ".join(n for n in names if n) or "none"
            raise RenderError(f"{log_path}: the model has no camera {name!r}; cameras: {valid}")
        return names.index(name)
    azimuth, elevation = CAMERA_AZIMUTH_DEG, CAMERA_ELEVATION_DEG
    model_cam = readouts.tracking_camera(model, framing.torso)
    if model_cam is not None:
        forward = -np.asarray(data.cam_xmat[model_cam]).reshape(3, 3)[:, 2]  # looks along -z
        if math.hypot(forward[0], forward[1]) > 1e-6:
            azimuth = math.degrees(math.atan2(forward[1], forward[0]))
        elevation = math.degrees(math.asin(np.clip(forward[2], -1, 1)))
    steepest = CAMERA_ELEVATION_DEG if framing.torso is not None else FIXED_ELEVATION_DEG
    elevation = min(elevation, steepest - _floor_tilt_deg(framing))
    if framing.torso is None and framing.moving_side is not None:
        a = math.radians(azimuth)
        if math.cos(a) * framing.moving_side[0] + math.sin(a) * framing.moving_side[1] > 0:
            azimuth += 180.0  # the camera would see the limbs behind the stand
    cam = mujoco.MjvCamera()
    mujoco.mjv_defaultFreeCamera(model, cam)
    half_fovy = math.radians(float(model.vis.global_.fovy)) / 2.0
    cam.distance = framing.radius_m / math.tan(half_fovy) / FRAME_FILL
    cam.azimuth = azimuth
    cam.elevation = elevation
    if framing.torso is not None:
        cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        cam.trackbodyid = framing.torso
    else:
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.lookat[:] = framing.centre_m
    return cam


@dataclass(frozen=True)
class _Framing:
    """Where the robot is and how big: what the default camera and the shadows are sized by.

    Attributes:
        torso: the body the camera tracks (the free joint's), or None (a fixed robot).
        centre_m: the centre of the robot's geoms over the sampled frames [m], shape (3,):
            relative to the torso's subtree centre of mass when ``torso`` is set, else in
            world coordinates.
        radius_m: the radius of the sphere around that centre that holds them [m].
        lookat_m: the looked-at points of the sampled frames [m], shape (k, 3).
        floors: the ground surfaces, each a plane (point [m] (3,), upward unit normal (3,)):
            the world's planes that face up (tilted ones too) and the lowest level of each
            heightfield (which the floor of ``musclerun.world`` continues).
        moving_side: horizontal direction, fixed parts -> moving ones (a fixed robot).
    """

    torso: int | None
    centre_m: FloatArray
    radius_m: float
    lookat_m: FloatArray = field(default_factory=lambda: np.zeros((0, 3)))
    floors: tuple[tuple[FloatArray, FloatArray], ...] = ()
    moving_side: FloatArray | None = None


def _floors(model: Any, data: Any) -> tuple[tuple[FloatArray, FloatArray], ...]:
    """The ground planes of the world (see :class:`_Framing`); ``data``: kinematics done."""
    import mujoco

    kinds = {int(mujoco.mjtGeom.mjGEOM_PLANE), int(mujoco.mjtGeom.mjGEOM_HFIELD)}
    out = []
    for g in range(model.ngeom):
        if int(model.geom_type[g]) not in kinds or int(model.geom_bodyid[g]) != 0:
            continue
        normal = np.asarray(data.geom_xmat[g]).reshape(3, 3)[:, 2].copy()
        if normal[2] > 0.1:  # facing up: a floor, not a wall
            out.append((np.array(data.geom_xpos[g]), normal))
    return tuple(out)


def _framing(poser: _Poser, samples: npt.NDArray[np.intp]) -> _Framing:
    """Measure the robot's extent: every geom of the robot (not the floor, the terrain, scene
    decorations or obstacles), bounding spheres included, posed at the sample indices
    ``samples``."""
    from musclerun import readouts

    model, data = poser.model, poser.data
    torso = poser.body.root_id
    robot = readouts.robot_geoms(model, torso)
    if robot.size == 0:  # nothing moves: frame every geom
        robot = np.arange(model.ngeom)
    rbound = np.asarray(model.geom_rbound)[robot]
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    lookat = []
    for i in samples:
        poser.pose(int(i))
        pos = np.asarray(data.geom_xpos)[robot]
        if torso is not None:
            lookat.append(np.array(data.subtree_com[torso]))
            pos = pos - np.asarray(data.subtree_com[torso])
        lo = np.minimum(lo, (pos - rbound[:, None]).min(axis=0))
        hi = np.maximum(hi, (pos + rbound[:, None]).max(axis=0))
    floors = _floors(model, data)
    if not np.all(np.isfinite(lo) & np.isfinite(hi)):
        return _Framing(torso, np.zeros(3), max(float(model.stat.extent), 1e-3), floors=floors)
    if torso is not None:  # the camera looks at the centre of mass: a sphere around it
        centre = np.zeros(3)
        radius = float(np.linalg.norm(np.maximum(np.abs(lo), np.abs(hi))))
        points = np.array(lookat)
    else:
        centre = 0.5 * (lo + hi)
        radius = float(0.5 * np.linalg.norm(hi - lo))
        points = centre[None, :]
    weld = np.asarray(model.body_weldid)[np.asarray(model.geom_bodyid)[robot]]
    side = None
    if torso is None and np.any(weld == 0) and np.any(weld != 0):
        pos = np.asarray(data.geom_xpos)[robot]
        d = pos[weld != 0, :2].mean(axis=0) - pos[weld == 0, :2].mean(axis=0)
        side = d / np.linalg.norm(d) if np.linalg.norm(d) > 1e-9 else None
    return _Framing(torso, centre, max(radius, 1e-3), points, floors, side)


def _floor_tilt_deg(framing: _Framing) -> float:
    """Incline of the floor plane under the first looked-at point [deg] (0: level, or none)."""
    if not len(framing.lookat_m):
        return 0.0
    point = framing.lookat_m[0]
    best, tilt = None, 0.0
    for p, n in framing.floors:
        z = float(p[2] - (n[0] * (point[0] - p[0]) + n[1] * (point[1] - p[1])) / n[2])
        if z <= point[2] and (best is None or z > best):
            best, tilt = z, math.degrees(math.acos(min(1.0, float(n[2]))))
    return tilt


def _first_floor_hit(
    floors: Sequence[tuple[FloatArray, FloatArray]], eye: FloatArray, ray: FloatArray
) -> float | None:
    """Distance along ``ray`` (unit) from ``eye`` to the first floor plane it meets from
    above [m], or None where it meets none (the horizon)."""
    best = None
    for point, normal in floors:
        height = float(np.dot(eye - point, normal))
        toward = float(np.dot(ray, normal))
        if height > 0 and toward < -1e-3:
            t = height / -toward
            best = t if best is None else min(best, t)
    return best


def _visible_floor_m(framing: _Framing, cam: Any, fovy_deg: float, aspect: float) -> float | None:
    """How far the framed camera ``cam`` sees the floor: the largest distance from the
    camera to the floor seen in a corner of the frame, over the sampled looked-at points
    [m]; None when the horizon (or no floor) is in view. The floor in a corner is the first
    of the floor planes the corner's ray meets (a tilted one as it is; a heightfield at its
    lowest level, the farthest its surface can be)."""
    if not framing.floors or not len(framing.lookat_m):
        return None
    az, el = math.radians(cam.azimuth), math.radians(cam.elevation)
    forward = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    up = np.array([-math.sin(el) * math.cos(az), -math.sin(el) * math.sin(az), math.cos(el)])
    right = np.cross(forward, up)
    t = math.tan(math.radians(fovy_deg) / 2.0)
    rays = [forward + su * t * up + sr * t * aspect * right for su in (-1, 1) for sr in (-1, 1)]
    longest = 0.0
    for lookat in framing.lookat_m:
        eye = lookat - float(cam.distance) * forward
        for ray in rays:
            norm = float(np.linalg.norm(ray))
            hit = _first_floor_hit(framing.floors, eye, ray / norm)
            if hit is None:
                return None
            longest = max(longest, hit)
    return longest


def _floor_below(framing: _Framing, point: FloatArray) -> float | None:
    """Height of the highest floor plane below ``point`` at its x, y [m], or None."""
    zs = []
    for p, n in framing.floors:
        z = float(p[2] - (n[0] * (point[0] - p[0]) + n[1] * (point[1] - p[1])) / n[2])
        if z <= point[2]:
            zs.append(z)
    return max(zs) if zs else None


def _size_to_robot(
    model: Any, framing: _Framing, tendons: npt.NDArray[np.intp], cam: Any, aspect: float
) -> None:
    """Muscle widths, the shadow map and the depth range sized to the robot (the model in
    memory only; call before the renderer is made: MuJoCo copies them into its GL context).

    With the framed camera (``cam`` an ``MjvCamera``), the shadow map of the directional
    lights (which follow the torso) spans ``SHADOW_COVER`` robot radii each way, and where
    it sees no horizon the far clipping plane is ``DEPTH_MARGIN`` times the farther of the
    floor in view (:func:`_visible_floor_m`) and the lights' height above the floor under
    the looked-at point: MuJoCo's shadow pass uses the camera's depth range, and the model's
    (``zfar * extent``, 50 m for the hexapod) was too coarse for the floor's depth test,
    leaving dark specks of false shadow on the far floor.
    """
    import mujoco

    if tendons.size:
        width = max(MIN_TENDON_WIDTH_M, TENDON_WIDTH_FRACTION * framing.radius_m)
        model.tendon_width[tendons] = np.maximum(model.tendon_width[tendons], width)
    extent = float(model.stat.extent)
    if isinstance(cam, int) or extent <= 0:
        return
    model.vis.map.shadowclip = SHADOW_COVER * framing.radius_m / extent
    floor = _visible_floor_m(framing, cam, float(model.vis.global_.fovy), aspect)
    if floor is None:
        return
    directional = int(mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
    below = [_floor_below(framing, p) for p in framing.lookat_m]
    ground = min((z for z in below if z is not None), default=None)
    heights = [
        float(model.light_pos[i][2]) - ground
        for i in range(model.nlight)
        if int(model.light_type[i]) == directional and ground is not None
    ]
    far = DEPTH_MARGIN * max([floor, *heights])
    model.vis.map.zfar = min(float(model.vis.map.zfar), far / extent)


class _Poser:
    """Sets a logged sample on the body (:meth:`~musclerun.body.Body.set_pose`), the muscle
    colours in its model, the free obstacles' positions and the lost legs' visibility.

    A free obstacle (a box of ``musclerun.world``) is moved so that its geom's centre is the
    logged ``/obstacles`` position; its orientation is not logged and stays the initial one
    (``qpos0``), so a box that tips or turns is drawn upright and unturned. A lower leg lost
    at ``t`` (``musclerun.events``) is hidden (geom alpha 0, as the run did) in the samples at
    or after ``t``, and so are the muscles (tendons) with a site on it.
    """

    def __init__(self, body: Any, replay: _Replay, log_path: Path) -> None:
        from musclerun import readouts

        self.body, self.model, self.data, self.replay = body, body.model, body.data, replay
        model = body.model
        if replay.joint_pos is not None and list(replay.joint_names) != list(body.joint_names):
            raise LogFormatError(
                f"{log_path}: /joints names {list(replay.joint_names)}, but model.xml has the "
                f"joints {list(body.joint_names)}"
            )
        tendons = body.muscle_tendon_ids(replay.muscle_names)
        self.tendon_mask = np.array([t is not None for t in tendons], dtype=bool)
        self.tendon_ids = np.array([t for t in tendons if t is not None], dtype=int)
        if len(self.tendon_ids):
            model.tendon_matid[self.tendon_ids] = -1  # colour by rgba, not by a material
        self.slack = np.array(SLACK_RGBA)
        self.pull = np.array(PULL_RGBA)
        self.obstacles = readouts.free_obstacles(model, replay.obstacle_names)
        self.lost = [_lost_parts(model, bodies, log_path) for _, bodies in replay.amputations]
        self.lost_at = np.array([t for t, _ in replay.amputations], dtype=float)
        self.geom_alpha = np.array(model.geom_rgba[:, 3])
        self.tendon_group = np.array(model.tendon_group)
        self.joint_muscles = _joint_muscles(model, self.tendon_ids)
        self.joint_muscle_m = 0.0  # the balls' radius [m], set once the robot is framed
        # directional lights of the world follow the torso (see the module docstring)
        self.suns = readouts.world_suns(model)

    def pose(self, i: int) -> None:
        """Set sample ``i`` (positions, orientation, muscle colours); then mj_fwdPosition."""
        import mujoco

        from musclerun import readouts

        r, data = self.replay, self.data
        self.body.set_pose(
            None if r.joint_pos is None else r.joint_pos[i],
            None if r.body_pos is None else r.body_pos[i],
            None if r.body_quat is None else r.body_quat[i],
        )
        if r.activity is not None and len(self.tendon_ids):
            a = r.activity[i][self.tendon_mask][:, None]
            self.model.tendon_rgba[self.tendon_ids] = (1.0 - a) * self.slack + a * self.pull
        if r.obstacle_pos is not None:
            for k, adr, offset in self.obstacles:
                readouts.place_free_body(data, adr, r.obstacle_pos[i, 3 * k : 3 * k + 3] - offset)
        if len(self.lost):
            self._hide_lost(float(r.time_s[i]))
        mujoco.mj_fwdPosition(self.model, data)
        root = self.body.root_id
        if root is not None and len(self.suns):
            readouts.follow_root(data, self.suns, root)

    def draw_joint_muscles(self, scene: Any) -> None:
        """Add a ball per fixed-tendon muscle to ``scene`` (after ``update_scene``), in the
        colour :meth:`pose` gave its tendon (see the module docstring)."""
        import mujoco

        radius, d = self.joint_muscle_m, self.data
        size, mat = np.array([radius, 0.0, 0.0]), np.eye(3).ravel()
        for tendon, joint, side in self.joint_muscles:
            if scene.ngeom >= scene.maxgeom or self.model.tendon_group[tendon] == HIDDEN_GROUP:
                continue
            axis = d.xaxis[joint]
            across = np.cross(axis, (0.0, 0.0, 1.0))
            if np.linalg.norm(across) < 1e-6:
                across = np.cross(axis, (1.0, 0.0, 0.0))
            across /= np.linalg.norm(across)
            pos = d.xanchor[joint] + side * 1.5 * radius * across
            rgba = np.asarray(self.model.tendon_rgba[tendon], dtype=np.float32)
            mujoco.mjv_initGeom(
                scene.geoms[scene.ngeom], int(mujoco.mjtGeom.mjGEOM_SPHERE), size, pos, mat, rgba
            )
            scene.ngeom += 1

    def _hide_lost(self, time_s: float) -> None:
        """Geoms and tendons of the legs lost by ``time_s`` invisible, the others as built:
        geoms by alpha 0 (MuJoCo leaves them out), tendons by moving them to the group
        ``HIDDEN_GROUP``, which MuJoCo's default options (and the video's) do not draw (a
        tendon of alpha 0 is still drawn)."""
        m = self.model
        m.geom_rgba[:, 3] = self.geom_alpha
        m.tendon_group[:] = self.tendon_group
        for (geoms, tendons), at in zip(self.lost, self.lost_at, strict=True):
            if time_s >= at - 1e-9:
                m.geom_rgba[geoms, 3] = 0.0
                m.tendon_group[tendons] = HIDDEN_GROUP


def _joint_muscles(model: Any, tendons: npt.NDArray[np.intp]) -> list[tuple[int, int, float]]:
    """(tendon, joint, side) of each fixed-tendon muscle among ``tendons``: the first joint
    it spans, and +1 for a negative coefficient there (a flexor), -1 for a positive one."""
    import mujoco

    found = []
    for t in tendons:
        adr = int(model.tendon_adr[t])
        if int(model.wrap_type[adr]) == int(mujoco.mjtWrap.mjWRAP_JOINT):
            side = 1.0 if model.wrap_prm[adr] < 0 else -1.0
            found.append((int(t), int(model.wrap_objid[adr]), side))
    return found


def _lost_parts(
    model: Any, bodies: Sequence[str], log_path: Path
) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.intp]]:
    """Geoms of the named bodies and the tendons with a site on one of them
    (:func:`musclerun.readouts.lost_parts`); LogFormatError for a body the model lacks."""
    from musclerun import readouts

    parts = readouts.lost_parts(model, bodies)
    if isinstance(parts, str):
        raise LogFormatError(
            f"{log_path}: musclerun.events names the body {parts!r}, which model.xml lacks"
        )
    return parts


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
    """Render in this process (``mujoco`` uses ``backend``): replay the log, frame the
    robot, then pose, draw and encode each frame (and keep the GIF's)."""
    t_wall = time.perf_counter()
    log = read_log(log_path)
    replay = _replay(log)
    times, idx = frame_indices(replay.time_s, fps, start_s, end_s)
    replay = _force_scale(replay, idx)
    body = _load_body(log)
    poser = _Poser(body, replay, log.path)
    model, data = body.model, body.data
    samples = idx[np.linspace(0, len(idx) - 1, min(len(idx), EXTENT_SAMPLES)).astype(int)]
    framing = _framing(poser, samples)
    cam = _camera(model, data, camera, log.path, framing)
    width, height = int(size[0]), int(size[1])
    _size_to_robot(model, framing, poser.tendon_ids, cam, width / height)
    poser.joint_muscle_m = max(MIN_TENDON_WIDTH_M, JOINT_MUSCLE_FRACTION * framing.radius_m)
    _fit_offscreen(model, width, height)
    overlay = _Overlay(height, replay.key)
    option = _scene_option()
    out = Path(out_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    clip = _GifClip.for_video(out, fps, float(times[0])) if gif else None
    report_every = max(1, len(idx) // 100)
    renderer = _open_renderer(model, width, height, backend)
    writer = _open_video(out, width, height, fps)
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
        _write_gif(clip.path, clip.frames, fps / clip.step)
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


def _fit_offscreen(model: Any, width: int, height: int) -> None:
    """Grow the model's offscreen buffer to a ``width`` x ``height`` [px] frame and cap its
    shadow map at ``SHADOW_SIZE`` [px]."""
    model.vis.global_.offwidth = max(int(model.vis.global_.offwidth), width)
    model.vis.global_.offheight = max(int(model.vis.global_.offheight), height)
    model.vis.quality.shadowsize = min(int(model.vis.quality.shadowsize), SHADOW_SIZE)


def _scene_option() -> Any:
    """What a frame shows: no sites, no tendons of the hidden group (a lost leg's)."""
    import mujoco

    option = mujoco.MjvOption()
    option.sitegroup[:] = 0  # muscle origin/insertion sites would look like muscle colour
    option.tendongroup[HIDDEN_GROUP] = 0  # the muscles of a lost leg (see _Poser)
    return option


def _open_renderer(model: Any, width: int, height: int, backend: str) -> Any:
    """A ``mujoco.Renderer`` of ``width`` x ``height`` [px] frames, without reflections.

    Raises:
        GLBackendError: no offscreen OpenGL context with ``backend`` (libraries missing or
            broken).
    """
    import mujoco

    try:
        renderer = mujoco.Renderer(model, height, width)
    except Exception as err:  # the GL context: backend libraries missing or broken
        detail = one_line(err)[:200]
        raise GLBackendError(
            f"cannot create an offscreen OpenGL context with MUJOCO_GL={backend} ({detail}); "
            f"unset MUJOCO_GL to choose one automatically, or {_INSTALL_HINT}"
        ) from None
    renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0  # 2x the cost, barely seen
    return renderer


def _open_video(out: Path, width: int, height: int, fps: float) -> Any:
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
class _GifClip:
    """The short GIF beside a video: every ``step``-th frame up to ``last_s`` [s] (the first
    ``GIF_MAX_S`` of the span), downscaled ``GIF_SCALE`` times; ``frames`` (h, w, 3) each."""

    path: Path
    step: int
    last_s: float
    frames: list[npt.NDArray[np.uint8]] = field(default_factory=list)

    @classmethod
    def for_video(cls, video: Path, fps: float, first_s: float) -> _GifClip:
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
# Text overlay (a 5 x 7 bitmap font: mujoco.Renderer draws no text offscreen)
# --------------------------------------------------------------------------------------

_GLYPHS: dict[str, tuple[str, ...]] = {
    "0": (".###.", "#...#", "#..##", "#.#.#", "##..#", "#...#", ".###."),
    "1": ("..#..", ".##..", "..#..", "..#..", "..#..", "..#..", ".###."),
    "2": (".###.", "#...#", "....#", "...#.", "..#..", ".#...", "#####"),
    "3": ("#####", "...#.", "..#..", "...#.", "....#", "#...#", ".###."),
    "4": ("...#.", "..##.", ".#.#.", "#..#.", "#####", "...#.", "...#."),
    "5": ("#####", "#....", "####.", "....#", "....#", "#...#", ".###."),
    "6": ("..##.", ".#...", "#....", "####.", "#...#", "#...#", ".###."),
    "7": ("#####", "....#", "...#.", "..#..", ".#...", ".#...", ".#..."),
    "8": (".###.", "#...#", "#...#", ".###.", "#...#", "#...#", ".###."),
    "9": (".###.", "#...#", "#...#", ".####", "....#", "...#.", ".##.."),
    ".": (".....", ".....", ".....", ".....", ".....", ".##..", ".##.."),
    "-": (".....", ".....", ".....", "#####", ".....", ".....", "....."),
    "=": (".....", ".....", "#####", ".....", "#####", ".....", "....."),
    " ": (".....",) * 7,
    "t": (".#...", ".#...", "####.", ".#...", ".#...", ".#..#", "..##."),
    "s": (".....", ".....", ".###.", "#....", ".###.", "....#", "####."),
    "N": ("#...#", "##..#", "#.#.#", "#..##", "#...#", "#...#", "#...#"),
    "F": ("#####", "#....", "#....", "####.", "#....", "#....", "#...."),
    "a": (".....", ".....", ".###.", "....#", ".####", "#...#", ".####"),
    "m": (".....", ".....", "##.#.", "#.#.#", "#.#.#", "#.#.#", "#.#.#"),
    "x": (".....", ".....", "#...#", ".#.#.", "..#..", ".#.#.", "#...#"),
    "y": (".....", ".....", "#...#", "#...#", ".####", "....#", ".###."),
}
_GLYPH_H, _GLYPH_W = 7, 5


def _text_mask(text: str, scale: int) -> npt.NDArray[np.bool_]:
    """The pixels of ``text`` in the bitmap font, ``scale`` px per font pixel, shape
    (7 scale, (6 len - 1) scale); characters without a glyph are blanks."""
    blank = np.zeros((_GLYPH_H, _GLYPH_W), dtype=bool)
    gap = np.zeros((_GLYPH_H, 1), dtype=bool)
    parts: list[npt.NDArray[np.bool_]] = []
    for ch in text:
        rows = _GLYPHS.get(ch)
        glyph = blank if rows is None else np.array([[c == "#" for c in r] for r in rows])
        parts += [glyph, gap]
    mask = np.concatenate(parts[:-1], axis=1) if parts else blank[:, :0]
    return np.kron(mask, np.ones((scale, scale), dtype=bool)).astype(bool)


def _clip_box(
    frame: npt.NDArray[np.uint8], x: int, y: int, h: int, w: int
) -> tuple[slice, slice, slice, slice] | None:
    """Frame and patch slices of an (h, w) patch at (x, y), clipped to the frame."""
    fh, fw = frame.shape[:2]
    x0, y0, x1, y1 = max(x, 0), max(y, 0), min(x + w, fw), min(y + h, fh)
    if x1 <= x0 or y1 <= y0:
        return None
    return slice(y0, y1), slice(x0, x1), slice(y0 - y, y1 - y), slice(x0 - x, x1 - x)


class _Overlay:
    """Stamps the simulated time (top left) and the muscle colour key (bottom left).

    Sizes scale with the frame height (1 font pixel per 160 px of height, at least 1).
    """

    def __init__(self, height: int, key: tuple[str, str] | None) -> None:
        self.scale = max(1, height // 160)
        self.pad = 2 * self.scale
        self.key = None if key is None else self._key_patch(key)

    def _key_patch(
        self, key: tuple[str, str]
    ) -> tuple[npt.NDArray[np.uint8], npt.NDArray[np.bool_]]:
        """The colour key as an RGB patch and the mask of its pixels (boxed labels, bar)."""
        k, pad = self.scale, self.pad
        left, right = _text_mask(key[0], k), _text_mask(key[1], k)
        bar_w, bar_h = 40 * k, _GLYPH_H * k
        h = _GLYPH_H * k + 2 * pad
        w = left.shape[1] + right.shape[1] + bar_w + 4 * pad + 2 * pad
        rgb = np.zeros((h, w, 3), dtype=np.float64)
        inside = np.ones((h, w), dtype=bool)
        x = pad
        for part in (left, None, right):
            if part is None:  # the bar: slack (activity 0) to pulling with F_ref (1)
                a = np.linspace(0.0, 1.0, bar_w)[:, None]
                colours = (1.0 - a) * np.array(SLACK_RGBA[:3]) + a * np.array(PULL_RGBA[:3])
                rgb[pad : pad + bar_h, x : x + bar_w] = 255.0 * colours[None, :, :]
                x += bar_w + 2 * pad
                continue
            ph, pw = part.shape
            rgb[pad : pad + ph, x : x + pw][part] = TEXT_RGB
            x += pw + 2 * pad
        return rgb.astype(np.uint8), inside

    def _stamp(self, frame: npt.NDArray[np.uint8], x: int, y: int, text: str) -> None:
        mask = _text_mask(text, self.scale)
        h, w = mask.shape[0] + 2 * self.pad, mask.shape[1] + 2 * self.pad
        box = _clip_box(frame, x, y, h, w)
        if box is None:
            return
        fy, fx, py, px = box
        region = frame[fy, fx]
        region[:] = (region * (1.0 - TEXT_BOX_ALPHA)).astype(np.uint8)
        full = np.zeros((h, w), dtype=bool)
        full[self.pad : self.pad + mask.shape[0], self.pad : self.pad + mask.shape[1]] = mask
        region[full[py, px]] = TEXT_RGB

    def draw(self, frame: npt.NDArray[np.uint8], time_s: float) -> npt.NDArray[np.uint8]:
        """``frame`` (h, w, 3) with the overlay, changed in place and returned."""
        out = np.ascontiguousarray(frame)
        self._stamp(out, self.pad, self.pad, f"t = {time_s:.2f} s")
        if self.key is not None:
            rgb, _ = self.key
            y = out.shape[0] - rgb.shape[0] - self.pad
            box = _clip_box(out, self.pad, y, rgb.shape[0], rgb.shape[1])
            if box is not None:
                fy, fx, py, px = box
                region = out[fy, fx]
                patch = rgb[py, px]
                dark = (region * (1.0 - TEXT_BOX_ALPHA)).astype(np.uint8)
                region[:] = np.where(patch.any(axis=-1, keepdims=True), patch, dark)
        return out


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
        print(f"error {type(err).__name__} {one_line(err)}", flush=True)
        raise SystemExit(2) from None
    out = asdict(res)
    out["path"] = str(res.path)
    out["gif_path"] = None if res.gif_path is None else str(res.gif_path)
    print(f"result {json.dumps(out)}", flush=True)
