"""Muscle set-up: the length range of each muscle, its moment arms and effective mass, and
the paper's force law written into its actuator.

Muscle length range ``s_min``/``s_max``: every joint that moves a tendon is swept over its
range with ``mj_fwdPosition`` (a grid over the joints the tendon spans, 41 points each)
and the tendon length extremes are taken. This is kinematic only: gravity and contacts
play no part, unlike MuJoCo's simulation-based ``mj_setLengthRange``.

The force law (:func:`configure_muscles`): MuJoCo evaluates
``F = K_s/span * ctrl - K_s/span * s - gamma ds/dt``, clamped to ``[-F_max, 0]``
(pull-only: a negative tendon force shortens the tendon), with ``ctrl = s_t``, at every
physics step.

Which of a model's own actuators a run can keep (``body.actuators: keep``,
:func:`actuator_problems`): a muscle's actuator must have no activation state (dyntype none,
no ``act``), no plugin, no control delay, no actuator damping and gear 1, since
:func:`configure_muscles` rewrites its gain, bias, control and force ranges but not those;
its gain and bias types do not matter (they are rewritten). Every other actuator keeps
ctrl 0 and must exert no force there: no bias force (a position or velocity servo holds its
joint against the muscles), a ctrl range that holds 0, no plugin, and activation that stays
0 (filter or integrator dynamics within an activation range that holds 0). A motor passes.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from musclerun.bodymap import BodyMap
from musclerun.errors import ConfigError, ModelError

FloatArray = NDArray[np.float64]
SWEEP_POINTS = 41
LENGTH_RANGE_CACHE = 16  # models whose muscle length ranges a process keeps
_LENGTH_RANGES: dict[tuple[str, tuple[int, ...]], tuple[FloatArray, FloatArray]] = {}


@dataclass(frozen=True)
class MuscleSetup:
    """Per-muscle force-law parameters, arrays of shape (n_muscles,)."""

    K_s_N: FloatArray
    gamma_N_s_per_m: FloatArray
    F_max_N: FloatArray


def length_ranges() -> dict[tuple[str, tuple[int, ...]], tuple[FloatArray, FloatArray]]:
    """The muscle length ranges this process has swept (:func:`length_range`), for
    :func:`seed_length_ranges` in another process: a sweep's pool workers get the ranges
    its check already swept in the parent (a few hundred bytes; the sweep took about
    15 ms per model in each worker's first run)."""
    return dict(_LENGTH_RANGES)


def seed_length_ranges(
    ranges: Mapping[tuple[str, tuple[int, ...]], tuple[FloatArray, FloatArray]],
) -> None:
    """Adds another process's :func:`length_ranges` to this process's cache. A range is
    keyed by the compiled model's digest and the muscles' tendons, so it is used only for
    the model it was swept on; ranges already here stay."""
    for key, value in ranges.items():
        if key not in _LENGTH_RANGES and len(_LENGTH_RANGES) < LENGTH_RANGE_CACHE:
            _LENGTH_RANGES[key] = value


def _tendon_jacobian(body: BodyMap, d: mujoco.MjData) -> FloatArray:
    """Dense tendon Jacobian ds/dq of the muscles in ``d``, shape (n_muscles, nv)."""
    m = body.model
    dense = np.zeros((m.ntendon, m.nv))
    if d.ten_J.size == m.ntendon * m.nv and not hasattr(m, "ten_J_rownnz"):
        dense = d.ten_J.reshape(m.ntendon, m.nv).copy()
    else:
        for t in range(m.ntendon):
            adr, nnz = m.ten_J_rowadr[t], m.ten_J_rownnz[t]
            dense[t, m.ten_J_colind[adr : adr + nnz]] = d.ten_J[adr : adr + nnz]
    return np.asarray(dense[body.tendon_ids])


def length_range(body: BodyMap, digest: str) -> tuple[FloatArray, FloatArray]:
    """Kinematic muscle length range (s_min, s_max) [m], each of shape (n_muscles,).

    Kept per model and muscle set for the life of the process (a sweep or search worker
    runs many points of one model; the sweep takes about 20 ms for the hexapod).
    ``digest``: the model source's (:meth:`musclerun.model_file.ModelSource.digest`).
    """
    key = (digest, tuple(int(t) for t in body.tendon_ids))
    cached = _LENGTH_RANGES.get(key)
    if cached is None:
        cached = _sweep_lengths(body)
        if len(_LENGTH_RANGES) >= LENGTH_RANGE_CACHE:
            _LENGTH_RANGES.pop(next(iter(_LENGTH_RANGES)))
        _LENGTH_RANGES[key] = cached
    return cached[0].copy(), cached[1].copy()


def _sweep_lengths(body: BodyMap) -> tuple[FloatArray, FloatArray]:
    """The sweep of :func:`length_range` (see the module docstring)."""
    m = body.model
    d = mujoco.MjData(m)
    mujoco.mj_fwdPosition(m, d)
    jac = np.zeros((len(body.tendon_ids), m.nv))
    # Which joints move which tendon: probe each joint over its range.
    spans: dict[int, FloatArray] = {}
    for j, qadr in zip(body.joint_ids, body.joint_qpos, strict=True):
        lo, hi = m.jnt_range[j] if m.jnt_limited[j] else (-np.pi, np.pi)
        spans[int(j)] = np.linspace(lo, hi, SWEEP_POINTS)
        base = d.ten_length[body.tendon_ids].copy()
        for end in (lo, hi):
            d.qpos[qadr] = end
            mujoco.mj_fwdPosition(m, d)
            delta = np.abs(d.ten_length[body.tendon_ids] - base)
            jac[:, m.jnt_dofadr[j]] = np.maximum(jac[:, m.jnt_dofadr[j]], delta)
        d.qpos[:] = m.qpos0
        mujoco.mj_fwdPosition(m, d)
    s_min = np.empty(len(body.tendon_ids))
    s_max = np.empty(len(body.tendon_ids))
    for k in range(len(body.tendon_ids)):
        joints = [
            (int(qadr), spans[int(j)])
            for j, qadr in zip(body.joint_ids, body.joint_qpos, strict=True)
            if abs(jac[k, m.jnt_dofadr[j]]) > 1e-9
        ]
        if not joints:
            raise ModelError(
                f"{body.path}: muscle '{body.muscle_names[k]}' does not change length "
                "when any joint moves"
            )
        lengths = []
        for values in itertools.product(*(grid for _, grid in joints)):
            d.qpos[:] = m.qpos0
            for (qadr, _), v in zip(joints, values, strict=True):
                d.qpos[qadr] = v
            mujoco.mj_fwdPosition(m, d)
            lengths.append(d.ten_length[body.tendon_ids[k]])
        s_min[k], s_max[k] = min(lengths), max(lengths)
    return s_min, s_max


def moment_arms(body: BodyMap, d: mujoco.MjData) -> FloatArray:
    """ds/dq of each muscle at the reference pose ``qpos0``, shape (n_muscles, nv): which
    degrees of freedom a muscle moves (the state is reset afterwards)."""
    m = body.model
    d.qpos[:] = m.qpos0
    mujoco.mj_fwdPosition(m, d)
    jac = _tendon_jacobian(body, d)
    mujoco.mj_resetData(m, d)
    return jac


def effective_mass(body: BodyMap, d: mujoco.MjData) -> FloatArray:
    """Effective mass of each muscle's degree of freedom at qpos0 [kg], shape (n_muscles,).

    m_eff = 1 / (J M^-1 J^T) with J the tendon Jacobian and M the joint-space inertia
    (including armature) at the reference pose ``qpos0``.
    """
    m = body.model
    d.qpos[:] = m.qpos0
    d.qvel[:] = 0
    mujoco.mj_forward(m, d)
    jac = _tendon_jacobian(body, d)
    minv_jt = np.zeros((m.nv, jac.shape[0]))
    for k in range(jac.shape[0]):
        out = np.zeros(m.nv)
        mujoco.mj_solveM(m, d, out.reshape(1, -1), jac[k].reshape(1, -1).copy())
        minv_jt[:, k] = out
    inv_mass = np.einsum("kv,vk->k", jac, minv_jt)
    mujoco.mj_resetData(m, d)
    return np.asarray(1.0 / inv_mass)


def configure_muscles(
    body: BodyMap, setup: MuscleSetup, s_min: FloatArray, s_max: FloatArray
) -> None:
    """Write the force law into the actuators: gain, affine bias and pull-only force range."""
    m = body.model
    k = setup.K_s_N / (s_max - s_min)
    for i, a in enumerate(body.actuator_ids):
        m.actuator_gaintype[a] = mujoco.mjtGain.mjGAIN_FIXED
        m.actuator_biastype[a] = mujoco.mjtBias.mjBIAS_AFFINE
        m.actuator_gainprm[a, :] = 0
        m.actuator_gainprm[a, 0] = k[i]
        m.actuator_biasprm[a, :] = 0
        m.actuator_biasprm[a, 1] = -k[i]
        m.actuator_biasprm[a, 2] = -setup.gamma_N_s_per_m[i]
        m.actuator_forcelimited[a] = 1
        m.actuator_forcerange[a] = (-setup.F_max_N[i], 0.0)
        m.actuator_ctrllimited[a] = 0
        m.actuator_dyntype[a] = mujoco.mjtDyn.mjDYN_NONE


_STATEFREE = int(mujoco.mjtDyn.mjDYN_NONE)
_AT_REST = {int(mujoco.mjtDyn.mjDYN_FILTER), int(mujoco.mjtDyn.mjDYN_FILTEREXACT)}
_AT_REST |= {int(mujoco.mjtDyn.mjDYN_INTEGRATOR)}  # ctrl 0: their activation stays 0


def _enum_name(enum: type, value: int, prefix: str) -> str:
    """``mjDYN_FILTER`` -> ``filter``: the MJCF spelling of a MuJoCo enum value."""
    name = str(enum(int(value)).name)
    return name.removeprefix(prefix).lower()


def _target(m: mujoco.MjModel, a: int) -> str:
    """What actuator ``a`` drives, as ``joint 'hip'`` / ``tendon 'flexor'`` / ``site 's'``."""
    kinds = {
        int(mujoco.mjtTrn.mjTRN_JOINT): ("joint", mujoco.mjtObj.mjOBJ_JOINT),
        int(mujoco.mjtTrn.mjTRN_JOINTINPARENT): ("joint", mujoco.mjtObj.mjOBJ_JOINT),
        int(mujoco.mjtTrn.mjTRN_TENDON): ("tendon", mujoco.mjtObj.mjOBJ_TENDON),
        int(mujoco.mjtTrn.mjTRN_SITE): ("site", mujoco.mjtObj.mjOBJ_SITE),
        int(mujoco.mjtTrn.mjTRN_SLIDERCRANK): ("slider-crank", mujoco.mjtObj.mjOBJ_SITE),
        int(mujoco.mjtTrn.mjTRN_BODY): ("body", mujoco.mjtObj.mjOBJ_BODY),
    }
    kind, obj = kinds.get(int(m.actuator_trntype[a]), ("object", mujoco.mjtObj.mjOBJ_UNKNOWN))
    name = mujoco.mj_id2name(m, obj, int(m.actuator_trnid[a, 0])) or ""
    return f"{kind} '{name}'" if name else kind


def _has_activation(m: mujoco.MjModel, a: int) -> bool:
    return bool(m.actuator_dyntype[a] != _STATEFREE or m.actuator_actnum[a] > 0)


def muscle_actuator_problem(m: mujoco.MjModel, a: int) -> str | None:
    """Why muscle actuator ``a`` cannot be driven as the force law by rewriting its gain and
    bias (what it is, e.g. ``a MuJoCo muscle with activation dynamics``); None when it can."""
    dyn = _enum_name(mujoco.mjtDyn, m.actuator_dyntype[a], "mjDYN_")
    if _has_activation(m, a):
        if m.actuator_dyntype[a] == int(mujoco.mjtDyn.mjDYN_MUSCLE):
            return "a MuJoCo muscle with activation dynamics"
        return f"an actuator on {_target(m, a)} with activation dynamics, dyntype {dyn}"
    gear = np.asarray(m.actuator_gear[a])
    problems = (
        (m.actuator_plugin[a] >= 0, "a plugin actuator"),
        (m.actuator_delay[a] > 0, f"a control delay of {m.actuator_delay[a]:g} s"),
        (np.any(m.actuator_damping[a] != 0), "actuator damping"),
        (gear[0] != 1 or np.any(gear[1:] != 0), f"gear {gear[0]:g} on {_target(m, a)}"),
    )
    return next((what for bad, what in problems if bad), None)


def other_actuator_problem(m: mujoco.MjModel, a: int) -> str | None:
    """Why actuator ``a``, which drives no muscle and keeps ctrl 0, exerts a force (what it
    is, e.g. ``a position servo on joint 'hip'``); None when it is inert at ctrl 0."""
    bias = np.asarray(m.actuator_biasprm[a])
    affine = m.actuator_biastype[a] == int(mujoco.mjtBias.mjBIAS_AFFINE)
    where = _target(m, a)
    if affine and bias[1] != 0:
        return f"a position servo on {where}"
    if affine and bias[2] != 0:
        return f"a velocity servo on {where}"
    if m.actuator_biastype[a] != int(mujoco.mjtBias.mjBIAS_NONE) and np.any(bias != 0):
        kind = _enum_name(mujoco.mjtBias, m.actuator_biastype[a], "mjBIAS_")
        return f"an actuator with a {kind} bias force on {where}"
    lo, hi = m.actuator_ctrlrange[a]
    if m.actuator_ctrllimited[a] and not lo <= 0 <= hi:
        return f"an actuator on {where} whose ctrl range [{lo:g}, {hi:g}] excludes 0"
    if m.actuator_plugin[a] >= 0:
        return f"a plugin actuator on {where}"
    if _has_activation(m, a):
        lo, hi = m.actuator_actrange[a]
        rests = m.actuator_dyntype[a] in _AT_REST and (
            not m.actuator_actlimited[a] or lo <= 0 <= hi
        )
        if not rests:
            dyn = _enum_name(mujoco.mjtDyn, m.actuator_dyntype[a], "mjDYN_")
            return f"an actuator on {where} with activation dynamics, dyntype {dyn}"
    return None


def actuator_problems(body: BodyMap) -> list[str]:
    """Each actuator of the body's model that ``body.actuators: keep`` cannot run, as
    ``actuator '<name>' (<what it is>) <why>`` (:func:`muscle_actuator_problem`,
    :func:`other_actuator_problem`), in actuator order; empty when all can be kept."""
    m = body.model
    muscles = {int(a) for a in body.actuator_ids}
    out = []
    for a in range(m.nu):
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a) or f"#{a}"
        if a in muscles:
            what = muscle_actuator_problem(m, a)
            why = "cannot be driven as musclerun's pull-only force law"
        else:
            what = other_actuator_problem(m, a)
            why = "exerts a force with ctrl 0 and acts beside the muscles"
        if what is not None:
            out.append(f"actuator '{name}' ({what}) {why}")
    return out


def check_actuators(body: BodyMap, label: str) -> None:
    """ConfigError naming ``label`` (the experiment) for the first of
    :func:`actuator_problems`, on one line with how many more there are."""
    problems = actuator_problems(body)
    if problems:
        more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
        raise ConfigError(
            f"{label}: body.actuators: {problems[0]}{more}; set body.actuators: replace"
        )
