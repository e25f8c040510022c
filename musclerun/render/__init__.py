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
clipping plane is pulled in to just beyond the floor in view (see
:func:`~musclerun.render.scene.size_to_robot`: the model's 50 m depth range left dark specks
of false shadow on the far floor that read as objects lying there).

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

OpenGL (:mod:`~musclerun.render.backend`) and the writers' packages
(:mod:`~musclerun.render.video`) are described in their modules. The modules, each on
the ones above it:

* :mod:`~musclerun.render.errors`: :class:`RenderError`, :class:`GLBackendError`;
* :mod:`~musclerun.render.backend`: choosing ``MUJOCO_GL`` (:func:`ensure_gl_backend`,
  :func:`available_gl_backend`, :func:`no_gl_line`) and making the renderer;
* :mod:`~musclerun.render.frames`: :func:`frame_indices`, the sample each frame shows;
* :mod:`~musclerun.render.playback`: the log's streams to play back (:class:`Replay`) and
  the body it simulated;
* :mod:`~musclerun.render.muscles`: muscle colours (``F_ref``), widths, the balls of
  fixed-tendon muscles, what a frame hides;
* :mod:`~musclerun.render.pose`: :class:`Poser`, a logged sample set on the model;
* :mod:`~musclerun.render.scene`: the robot's extent, the framed camera, shadows and depth;
* :mod:`~musclerun.render.overlay`: the time and colour key stamped into each frame;
* :mod:`~musclerun.render.video`: the MP4 and GIF writers, :func:`check_writer_packages`;
* :mod:`~musclerun.render.inprocess`: the frame loop in this process, :class:`RenderResult`;
* :mod:`~musclerun.render.child`: the same in a child process of another ``MUJOCO_GL``;
* :mod:`~musclerun.render.api`: :func:`render_log`.
"""

from musclerun.errors import LogFormatError
from musclerun.render.api import render_log
from musclerun.render.backend import (
    GL_BACKENDS_ENV,
    GL_CANDIDATES,
    available_gl_backend,
    ensure_gl_backend,
    gl_candidates,
    mujoco_backend,
    no_gl_line,
)
from musclerun.render.errors import GLBackendError, RenderError
from musclerun.render.frames import frame_indices
from musclerun.render.inprocess import RenderResult
from musclerun.render.muscles import nice_ceil
from musclerun.render.overlay import Overlay
from musclerun.render.playback import Replay, load_body, replay
from musclerun.render.pose import Poser
from musclerun.render.scene import Framing, camera, framing, visible_floor_m
from musclerun.render.video import WRITER_PACKAGES, check_writer_packages

__all__ = [
    "GL_BACKENDS_ENV",
    "GL_CANDIDATES",
    "WRITER_PACKAGES",
    "Framing",
    "GLBackendError",
    "LogFormatError",
    "Overlay",
    "Poser",
    "RenderError",
    "RenderResult",
    "Replay",
    "available_gl_backend",
    "camera",
    "check_writer_packages",
    "ensure_gl_backend",
    "frame_indices",
    "framing",
    "gl_candidates",
    "load_body",
    "mujoco_backend",
    "nice_ceil",
    "no_gl_line",
    "render_log",
    "replay",
    "visible_floor_m",
]
