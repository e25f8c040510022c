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
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from musclerun.bodymap import BodyMap
from musclerun.errors import ModelError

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
