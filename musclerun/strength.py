"""Muscle strength against gravity: can a run's muscles hold the body at its start pose?

The check, per muscled hinge joint (a hinge whose degree of freedom some muscle's tendon
moves), at the start pose (the model's ``qpos0``, where every run starts) and at rest
(``qvel = 0``):

- Needed torque [N m]: the generalized force the joint must supply to hold still,
  ``qfrc_bias - qfrc_passive`` on its degree of freedom after ``mj_forward``. At rest
  ``qfrc_bias`` is gravity alone: the torque of the weight of everything the joint carries
  (its subtree) about the joint axis; passive forces (joint springs, gravity compensation)
  help or hinder. Contacts are not counted, so a leg's share of the torso's weight carried
  through its foot is left out: the needed torque is a lower bound for a standing leg, and
  the check cannot miss a limb too weak to lift itself.
  A limited joint that starts at or beyond a limit that gravity presses it into is held
  by the limit and needs nothing.
- Available torque [N m]: what the joint's muscles give pulling the way gravity must be
  resisted. A muscle's tendon force ``F`` lies in ``[-F_max, 0]`` (pull only), so muscle
  ``i`` with moment arm ``r_i = ds_i/dq`` (the tendon Jacobian ``ten_J`` at the start pose)
  gives the joint a torque ``r_i F`` of sign ``-sign(r_i)``, at most ``|r_i| P_i``. Its
  largest pull is ``P_i = min(F_max, K_s)``: the force law ``K_s (s - s_t)/span`` reaches
  ``K_s`` when the length is a whole span above its target, so ``K_s`` must reach
  ``F_max`` for the cap to count. The available torque is the sum over the muscles
  pulling the needed way (each counted at its full pull on every joint it spans).

The rule: a joint is too weak where its available torque is less than ``MARGIN`` times the
needed one (``MARGIN = 1``: the muscles must at least balance gravity), joints needing less
than ``NEGLIGIBLE_N_M`` are skipped (a fixed-base robot without gravity load never warns).
:func:`strength_warning` gives one line naming the weakest joint (the largest ratio needed
/ available), or None.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from musclerun.expand import ResolvedRun
from musclerun.model_names import name_of

FloatArray = NDArray[np.float64]
MARGIN = 1.0  # available torque must reach MARGIN x the needed torque
NEGLIGIBLE_N_M = 1e-6  # needed torques below this [N m] are no load
ARM_TOL_M = 1e-12  # moment arms below this [m] do not move the joint


@dataclass(frozen=True)
class JointLoad:
    """One muscled hinge joint at the start pose.

    needed_N_m: torque the joint must supply against gravity (signed, in the joint's
    direction); available_N_m: the most its muscles give that way (>= 0); muscles: the
    names of the muscles pulling that way; moment_arms_m, pulls_N: their |moment arms| [m]
    and largest pulls at the start pose [N], shape (len(muscles),).
    """

    joint: str
    needed_N_m: float
    available_N_m: float
    muscles: list[str]
    moment_arms_m: FloatArray
    pulls_N: FloatArray

    @property
    def ratio(self) -> float:
        """needed / available (0 without load, inf where no muscle pulls the needed way)."""
        if abs(self.needed_N_m) < NEGLIGIBLE_N_M:
            return 0.0
        if self.available_N_m <= 0:
            return float("inf")
        return abs(self.needed_N_m) / self.available_N_m


def gravity_torques(model: mujoco.MjModel) -> FloatArray:
    """Generalized force [N m or N] holding the model still at ``qpos0``, shape (nv,):
    ``qfrc_bias - qfrc_passive`` with ``qvel = 0`` (a fresh MjData: nothing else changes)."""
    d = mujoco.MjData(model)
    d.qpos[:] = model.qpos0
    d.qvel[:] = 0
    mujoco.mj_forward(model, d)
    return np.asarray(d.qfrc_bias - d.qfrc_passive)


def largest_pulls(run: ResolvedRun) -> FloatArray:
    """Largest pull of each muscle [N], shape (n_muscles,): ``min(F_max, K_s)``."""
    return np.asarray(np.minimum(run.muscle.F_max_N, run.muscle.K_s_N), dtype=float)


def held_by_limit(model: mujoco.MjModel, joint: int, needed: float) -> bool:
    """Whether joint ``joint`` starts (``qpos0``) at or beyond the limit that its gravity
    load presses it into: the needed torque ``needed`` [N m] points away from that limit."""
    if not model.jnt_limited[joint]:
        return False
    q0 = float(model.qpos0[model.jnt_qposadr[joint]])
    lo, hi = model.jnt_range[joint]
    return bool((q0 <= lo and needed > 0) or (q0 >= hi and needed < 0))


def joint_loads(run: ResolvedRun) -> list[JointLoad]:
    """The load of every muscled hinge joint at the start pose, in joint id order."""
    m = run.body.model
    needed = gravity_torques(m)
    arms = run.body.moment_arms()  # (n_muscles, nv) at qpos0
    pulls = largest_pulls(run)
    names = run.muscle_names
    loads = []
    for j in range(m.njnt):
        if m.jnt_type[j] != mujoco.mjtJoint.mjJNT_HINGE:
            continue
        dof = int(m.jnt_dofadr[j])
        r = arms[:, dof]
        if not np.any(np.abs(r) > ARM_TOL_M):
            continue
        tau = 0.0 if held_by_limit(m, j, float(needed[dof])) else float(needed[dof])
        # muscle i gives a torque of sign -sign(r_i): those with -r_i tau > 0 resist gravity
        helping = np.flatnonzero(-r * np.sign(tau) > ARM_TOL_M)
        loads.append(
            JointLoad(
                joint=name_of(m, "joint", j) or f"joint {j}",
                needed_N_m=tau,
                available_N_m=float(np.sum(np.abs(r[helping]) * pulls[helping])),
                muscles=[names[i] for i in helping],
                moment_arms_m=np.abs(r[helping]),
                pulls_N=pulls[helping],
            )
        )
    return loads


def weakest_joint(loads: list[JointLoad], margin: float = MARGIN) -> JointLoad | None:
    """The joint whose muscles fall shortest of ``margin`` x its needed torque, or None."""
    short = [
        load
        for load in loads
        if abs(load.needed_N_m) >= NEGLIGIBLE_N_M
        and load.available_N_m < margin * abs(load.needed_N_m)
    ]
    return max(short, key=lambda load: load.ratio) if short else None


def _muscle_terms(load: JointLoad, run: ResolvedRun) -> str:
    """``muscle.F_max_N 50 N x moment arm 0.01 m`` (several muscles: their arms summed
    as ``0.01+0.02``), with muscle.K_s_N where it caps the pull below F_max."""
    names = run.muscle_names
    idx = [names.index(n) for n in load.muscles]
    by_k_s = run.muscle.K_s_N[idx] < run.muscle.F_max_N[idx]
    arm = "moment arm" if len(idx) == 1 else "moment arms"
    arms = "+".join(f"{a:.3g}" for a in load.moment_arms_m)
    if not by_k_s.any():
        forces = "/".join(sorted({f"{f:g}" for f in run.muscle.F_max_N[idx]}))
        return f"muscle.F_max_N {forces} N x {arm} {arms} m"
    pulls = "/".join(sorted({f"{p:g}" for p in load.pulls_N}))
    return f"pull {pulls} N, muscle.K_s_N below muscle.F_max_N, x {arm} {arms} m"


def strength_warning(run: ResolvedRun, margin: float = MARGIN) -> str | None:
    """One line (without the ``warning:`` prefix) where a muscled joint cannot hold its
    gravity torque at the start pose (module docstring), else None."""
    weak = weakest_joint(joint_loads(run), margin)
    if weak is None:
        return None
    head = (
        f"{run.source}: the muscles cannot hold the body up: joint '{weak.joint}' needs "
        f"{abs(weak.needed_N_m):.3g} N m against gravity at the start pose, "
    )
    if not weak.muscles:
        return head + "and none of its muscles pulls that way; give it an antagonist"
    head += f"its muscles give at most {weak.available_N_m:.3g} N m ({_muscle_terms(weak, run)})"
    factor = margin * weak.ratio
    return head + f"; raise muscle.F_max_N (and muscle.K_s_N) about {factor:.2g}x"
