"""How muscles are drawn: their colour from the force they pull with (or the neuron
activity), slack grey to red at ``F_ref``; spatial tendons as coloured paths at least
``TENDON_WIDTH_FRACTION`` of the robot's radius wide; a muscle on a fixed tendon
(``body.auto_muscles``) as a ball beside its joint; sites and the tendons of a lost leg
hidden (see :mod:`musclerun.render`)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np
import numpy.typing as npt

from musclerun.render.playback import Replay

SLACK_RGBA = (0.62, 0.64, 0.68, 1.0)  # muscle colour without force
PULL_RGBA = (0.95, 0.05, 0.05, 1.0)  # muscle colour at F_ref (or y = 1)
FORCE_PERCENTILE = 95.0  # F_ref: this percentile of the log's pulling forces, rounded up
_NICE = (1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0)
HIDDEN_GROUP = 5  # tendons of a lost leg are moved to this group, which is not drawn
MIN_TENDON_WIDTH_M = 0.002  # thinner tendons are drawn this wide, so they show at 640x480
TENDON_WIDTH_FRACTION = 0.012  # ... and at least this fraction of the robot's radius
JOINT_MUSCLE_FRACTION = 0.03  # a fixed-tendon muscle: a ball this fraction of the radius


def force_scale(replay: Replay, idx: npt.NDArray[np.intp]) -> Replay:
    """``replay`` with the muscle colours of a force log: ``|F| / F_ref`` (0..1) with
    ``F_ref`` from the samples ``idx`` that are rendered (see :mod:`musclerun.render`)."""
    if replay.force is None or not replay.muscle_names:
        return replay
    shown = replay.force[idx]
    f_ref = nice_ceil(float(np.percentile(shown, FORCE_PERCENTILE)) if shown.size else 0.0)
    activity = np.clip(replay.force / f_ref, 0.0, 1.0)
    return replace(replay, activity=activity, key=("0 N", f"{f_ref:g} N"))


def nice_ceil(value: float) -> float:
    """The smallest of 1, 1.5, 2, 2.5, 3, 4, 5, 6, 8 times a power of ten >= ``value`` (1 if
    ``value`` <= 0)."""
    if not (value > 0 and math.isfinite(value)):
        return 1.0
    scale = 10.0 ** math.floor(math.log10(value))
    return next(n * scale for n in _NICE if n * scale >= value * (1 - 1e-12))


def widen_tendons(model: Any, tendons: npt.NDArray[np.intp], radius_m: float) -> None:
    """Draw the muscle tendons ``tendons`` at least ``MIN_TENDON_WIDTH_M`` and
    ``TENDON_WIDTH_FRACTION`` of the robot's radius ``radius_m`` [m] wide (the model in
    memory only)."""
    if tendons.size:
        width = max(MIN_TENDON_WIDTH_M, TENDON_WIDTH_FRACTION * radius_m)
        model.tendon_width[tendons] = np.maximum(model.tendon_width[tendons], width)


def joint_muscle_radius_m(radius_m: float) -> float:
    """The radius of a fixed-tendon muscle's ball [m] for a robot of radius ``radius_m`` [m]."""
    return max(MIN_TENDON_WIDTH_M, JOINT_MUSCLE_FRACTION * radius_m)


def joint_muscles(model: Any, tendons: npt.NDArray[np.intp]) -> list[tuple[int, int, float]]:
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


def draw_joint_muscles(
    scene: Any, model: Any, data: Any, balls: Sequence[tuple[int, int, float]], radius: float
) -> None:
    """Add a ball of ``radius`` [m] per fixed-tendon muscle of ``balls`` (:func:`joint_muscles`)
    to ``scene`` (after ``update_scene``; ``data`` posed), in its tendon's colour in ``model``
    (see :mod:`musclerun.render`); a muscle of a lost leg (tendon group ``HIDDEN_GROUP``) is
    left out."""
    import mujoco

    d = data
    size, mat = np.array([radius, 0.0, 0.0]), np.eye(3).ravel()
    for tendon, joint, side in balls:
        if scene.ngeom >= scene.maxgeom or model.tendon_group[tendon] == HIDDEN_GROUP:
            continue
        axis = d.xaxis[joint]
        across = np.cross(axis, (0.0, 0.0, 1.0))
        if np.linalg.norm(across) < 1e-6:
            across = np.cross(axis, (1.0, 0.0, 0.0))
        across /= np.linalg.norm(across)
        pos = d.xanchor[joint] + side * 1.5 * radius * across
        rgba = np.asarray(model.tendon_rgba[tendon], dtype=np.float32)
        mujoco.mjv_initGeom(
            scene.geoms[scene.ngeom], int(mujoco.mjtGeom.mjGEOM_SPHERE), size, pos, mat, rgba
        )
        scene.ngeom += 1


def scene_option() -> Any:
    """What a frame shows: no sites, no tendons of the hidden group (a lost leg's)."""
    import mujoco

    option = mujoco.MjvOption()
    option.sitegroup[:] = 0  # muscle origin/insertion sites would look like muscle colour
    option.tendongroup[HIDDEN_GROUP] = 0  # the muscles of a lost leg (see Poser)
    return option
