"""Muscles from joints: an antagonistic pair of pull-only muscles on each matched joint.

The experiment's ``body.auto_muscles`` (:class:`~musclerun.config.AutoMuscles`) names hinge
and slide joints by glob. For each matched joint ``j`` (in the model's joint order)
:func:`add_auto_muscles` adds to the run's ``mujoco.MjSpec`` two fixed tendons and
musclerun's pull-only actuator on each (:func:`musclerun.model_file.add_pull_only_actuator`):

- ``<j>_flex``: length ``-r q`` (coefficient -r): it shortens as the joint angle ``q``
  grows, so its pull (a negative tendon force) turns the joint towards positive angles;
- ``<j>_ext``: length ``+r q`` (coefficient +r): its pull turns the joint towards negative
  angles.

The analysis pairs ``<j>_flex`` with ``<j>_ext`` as antagonists
(:func:`musclerun.analysis.antagonist_pairs`). ``r`` is ``moment_arm_m`` [m/rad on a hinge,
m/m on a slide], or with ``auto``: on a hinge, ``AUTO_REACH_FRACTION`` of the reach of the
joint's child bodies (the largest distance from the joint's anchor to a point of a geom of
the joint's body or a body below it, at ``qpos0``: a leg's hip gets a tenth of the leg's
length, its knee a tenth of the shank's); on a slide, ``SLIDE_RATIO`` (the tendon's length
changes as much as the slide moves).

The muscle length range is swept over the joint range (:mod:`musclerun.muscles`): a
hinge without a range is swept over a full turn (-180 to 180 degrees), a slide needs a
range. Errors (ModelError, naming the model file and ``body.auto_muscles``): a glob that
matches no joint; a ball or free joint matched; a slide without a range; a tendon of that
name already in the model; ``auto`` on a hinge whose child bodies have no extent.
"""

from __future__ import annotations

import fnmatch

import mujoco
import numpy as np

from musclerun import model_names as ro
from musclerun.config import AutoMuscles
from musclerun.errors import ModelError
from musclerun.model_file import add_pull_only_actuator

AUTO_REACH_FRACTION = 0.1  # moment arm ``auto`` on a hinge: this fraction of its reach
SLIDE_RATIO = 1.0  # moment arm ``auto`` on a slide [m of tendon per m of slide]
FIELD = "body.auto_muscles"
_HINGE_OR_SLIDE = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
_KIND = {
    int(mujoco.mjtJoint.mjJNT_FREE): "free",
    int(mujoco.mjtJoint.mjJNT_BALL): "ball",
    int(mujoco.mjtJoint.mjJNT_SLIDE): "slide",
    int(mujoco.mjtJoint.mjJNT_HINGE): "hinge",
}


def add_auto_muscles(
    spec: mujoco.MjSpec, model: mujoco.MjModel, cfg: AutoMuscles | None, label: str
) -> list[str]:
    """Add the tendon pair and their pull-only actuators of every joint ``cfg`` matches to
    ``spec`` (``model`` is ``spec`` compiled; ``label`` names the model file in errors).

    Returns the tendon names in muscle order (``<j>_flex``, ``<j>_ext`` per joint); none
    without ``cfg``. Raises ModelError for the cases of the module docstring.
    """
    if cfg is None:
        return []
    joints = matched_joints(model, cfg, label)
    tendons = set(ro.names(model, "tendon"))
    actuators = set(ro.names(model, "actuator"))
    added: list[str] = []
    for j in joints:
        r = moment_arm(model, j, cfg, label)
        joint = ro.name_of(model, "joint", j)
        for name, coef in zip(cfg.tendon_names([joint]), (-r, r), strict=True):
            if name in tendons:
                raise ModelError(
                    f"{label}: {FIELD}: the model already has a tendon '{name}'; valid: joints "
                    "whose <joint>_flex and <joint>_ext are free names"
                )
            tendon = spec.add_tendon()
            tendon.name = name
            tendon.wrap_joint(joint, coef)
            add_pull_only_actuator(spec, name, actuators)
            added.append(name)
    return added


def matched_joints(model: mujoco.MjModel, cfg: AutoMuscles, label: str) -> list[int]:
    """Ids of the joints ``cfg.joints`` matches, in model order; ModelError for a glob that
    matches none, a ball or free joint matched, or a slide without a range."""
    names = ro.names(model, "joint")
    movable = [n for j, n in enumerate(names) if n and model.jnt_type[j] in _HINGE_OR_SLIDE]
    for glob in cfg.joints:
        hits = [j for j, n in enumerate(names) if n and fnmatch.fnmatchcase(n, glob)]
        if not hits:
            raise ModelError(
                f"{label}: {FIELD}.joints: no joint matches '{glob}'; valid: hinge and slide "
                f"joints: {', '.join(movable) or 'none'}"
            )
        for j in hits:
            if model.jnt_type[j] not in _HINGE_OR_SLIDE:
                raise ModelError(
                    f"{label}: {FIELD}.joints: '{glob}' matches the "
                    f"{_KIND[int(model.jnt_type[j])]} joint '{names[j]}'; valid: hinge and "
                    f"slide joints: {', '.join(movable) or 'none'}"
                )
    matched = set(cfg.matched(names))
    chosen = [j for j, n in enumerate(names) if n in matched]
    for j in chosen:
        slide = model.jnt_type[j] == int(mujoco.mjtJoint.mjJNT_SLIDE)
        if slide and not model.jnt_limited[j]:
            raise ModelError(
                f"{label}: {FIELD}.joints: the slide joint '{names[j]}' has no range; valid: "
                "a slide with range= (its muscles' length range is swept over it)"
            )
    return chosen


def moment_arm(model: mujoco.MjModel, joint: int, cfg: AutoMuscles, label: str) -> float:
    """The tendon coefficient r of ``joint`` [m/rad on a hinge, m/m on a slide] (see the
    module docstring for ``auto``)."""
    if cfg.moment_arm_m != "auto":
        return float(cfg.moment_arm_m)
    if model.jnt_type[joint] == int(mujoco.mjtJoint.mjJNT_SLIDE):
        return SLIDE_RATIO
    reach = child_reach(model, joint)
    if not reach > 0:
        name = ro.name_of(model, "joint", joint)
        raise ModelError(
            f"{label}: {FIELD}.moment_arm_m: auto: the bodies moved by '{name}' have no geoms "
            "away from its axis; valid: a number > 0 [m]"
        )
    return AUTO_REACH_FRACTION * reach


def child_reach(model: mujoco.MjModel, joint: int) -> float:
    """The largest distance [m] from ``joint``'s anchor to a point of a geom of its body or
    a body below it (each geom as its bounding sphere), at ``qpos0``."""
    d = mujoco.MjData(model)
    mujoco.mj_kinematics(model, d)
    root = int(model.jnt_bodyid[joint])
    below = np.zeros(model.nbody, dtype=bool)
    below[root] = True
    for b in range(root + 1, model.nbody):  # a parent's id is below its children's
        below[b] = below[model.body_parentid[b]]
    geoms = np.flatnonzero(below[model.geom_bodyid])
    if not geoms.size:
        return 0.0
    distance = np.linalg.norm(d.geom_xpos[geoms] - d.xanchor[joint], axis=1)
    return float(np.max(distance + model.geom_rbound[geoms]))
