"""The offscreen OpenGL backend and the renderer made with it.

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
:func:`~musclerun.render.render_log` renders in a child process that has the right
``MUJOCO_GL``; the result is the same.

:func:`open_renderer` makes the ``mujoco.Renderer`` (without reflections) and
:func:`fit_offscreen` sizes the model's offscreen buffer and shadow map for it.
"""

from __future__ import annotations

import os
import subprocess
import sys
from typing import Any

from musclerun.errors import one_line
from musclerun.render.errors import GLBackendError

GL_CANDIDATES = ("egl", "osmesa")
"""Backends tried, in order, when ``MUJOCO_GL`` is unset (see :func:`gl_candidates`)."""
GL_BACKENDS_ENV = "MUSCLERUN_GL_BACKENDS"
"""Environment variable: comma-separated backends to try instead of ``GL_CANDIDATES``."""

SHADOW_SIZE = 1024  # shadow map [px]; MuJoCo's 4096 costs ~2x the frame time on llvmpipe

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
_INSTALL_HINT = (
    "install Debian's libosmesa6 (apt-get install -y libosmesa6) for OSMesa, or libegl1 "
    "with a Mesa or NVIDIA driver for EGL"
)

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


def mujoco_backend() -> str | None:
    """The backend of an already imported ``mujoco`` (``"egl"``, ``"glfw"``, ...), else None."""
    mj = sys.modules.get("mujoco")
    if mj is None:
        return None
    context = getattr(mj, "GLContext", None)
    module = getattr(context, "__module__", "") or ""
    return module.rsplit(".", 1)[-1] or "unknown"


def fit_offscreen(model: Any, width: int, height: int) -> None:
    """Grow the model's offscreen buffer to a ``width`` x ``height`` [px] frame and cap its
    shadow map at ``SHADOW_SIZE`` [px]."""
    model.vis.global_.offwidth = max(int(model.vis.global_.offwidth), width)
    model.vis.global_.offheight = max(int(model.vis.global_.offheight), height)
    model.vis.quality.shadowsize = min(int(model.vis.quality.shadowsize), SHADOW_SIZE)


def open_renderer(model: Any, width: int, height: int, backend: str) -> Any:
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
