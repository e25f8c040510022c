"""The whole body: heading, torso displacement and drift, positive muscle work and the cost
of transport."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from musclerun.gait.settings import GRAVITY_M_PER_S2
from musclerun.gait.signals import FloatArray, check_shape, check_time


def heading_rad(body_quat_wxyz: npt.ArrayLike) -> FloatArray:
    """Heading (yaw of the body's local +x axis in the world x-y plane) [rad], unwrapped.

    Args:
        body_quat_wxyz: torso orientation quaternions (w, x, y, z), shape (n, 4); they need
            not be normalised.

    Returns:
        Shape (n,).
    """
    q = np.asarray(body_quat_wxyz, dtype=float)
    if q.ndim != 2 or q.shape[1] != 4:
        raise ValueError(f"body_quat_wxyz must have shape (n, 4), got shape {q.shape}")
    w, x, y, z = (q / np.linalg.norm(q, axis=1, keepdims=True)).T
    # first column of the rotation matrix = the body's +x axis in world coordinates
    fx = 1.0 - 2.0 * (y * y + z * z)
    fy = 2.0 * (x * y + w * z)
    return np.asarray(np.unwrap(np.arctan2(fy, fx)), dtype=float)


def body_motion(
    time_s: npt.ArrayLike, body_position_m: npt.ArrayLike, body_quat_wxyz: npt.ArrayLike
) -> dict[str, float]:
    """Torso displacement along and across its mean heading, and heading drift.

    The mean heading h is the circular mean of the heading over the samples given.
    Forward distance = net horizontal displacement (last - first sample) projected on h;
    lateral drift = projection on h rotated +90 deg (positive = to the robot's left).
    Heading drift rate = least-squares slope of the unwrapped heading; heading change =
    last - first unwrapped heading.

    Args:
        time_s: sample times [s], shape (n,).
        body_position_m: torso position [m], shape (n, 3), z up.
        body_quat_wxyz: torso orientation (w, x, y, z), shape (n, 4).

    Returns:
        forward_distance_m, forward_speed_m_per_s, lateral_drift_m, heading_drift_deg_per_s,
        heading_change_deg, duration_s.
    """
    t = check_time(time_s)
    pos = check_shape("body_position_m", body_position_m, t.size, 3)
    psi = heading_rad(check_shape("body_quat_wxyz", body_quat_wxyz, t.size, 4))
    mean_psi = math.atan2(float(np.mean(np.sin(psi))), float(np.mean(np.cos(psi))))
    h = np.array([math.cos(mean_psi), math.sin(mean_psi)])
    h_left = np.array([-h[1], h[0]])
    disp = pos[-1, :2] - pos[0, :2]
    duration = float(t[-1] - t[0])
    forward = float(disp @ h)
    slope = float(np.polyfit(t - t[0], psi, 1)[0])
    return {
        "forward_distance_m": forward,
        "forward_speed_m_per_s": forward / duration,
        "lateral_drift_m": float(disp @ h_left),
        "heading_drift_deg_per_s": math.degrees(slope),
        "heading_change_deg": math.degrees(float(psi[-1] - psi[0])),
        "duration_s": duration,
    }


def muscle_positive_work(
    time_s: npt.ArrayLike, force_N: npt.ArrayLike, velocity_m_per_s: npt.ArrayLike
) -> float:
    """Positive mechanical work of all muscles [J].

    Sign convention: ``force_N`` is the muscle (tendon actuator) force, negative = pulling
    (it is never positive for a pull-only muscle); ``velocity_m_per_s`` is ds/dt of the
    muscle length, negative = shortening. The power the muscle delivers to the body is
    ``P = F * ds/dt`` [W] (MuJoCo's actuator power ``actuator_force * actuator_velocity``):
    positive when pulling while shortening, negative when pulling while being stretched.
    With the tension T = -F >= 0 this is ``T * (-ds/dt)``, the positive power of a muscle
    that shortens under tension (``docs/metrics.md``).
    The positive work is ``sum_m integral max(0, F_m ds_m/dt) dt`` (trapezoid rule), each
    muscle clipped separately (no credit for negative work).

    Args:
        time_s: sample times [s], shape (n,).
        force_N: muscle forces [N], shape (n, muscles).
        velocity_m_per_s: muscle length rates [m/s], shape (n, muscles).
    """
    t = check_time(time_s)
    f = check_shape("force_N", force_N, t.size, None)
    v = check_shape("velocity_m_per_s", velocity_m_per_s, t.size, f.shape[1])
    power = np.maximum(0.0, f * v).sum(axis=1)
    return float(np.trapezoid(power, t))


def cost_of_transport(
    work_J: float,
    mass_kg: float,
    distance_m: float,
    gravity_m_per_s2: float = GRAVITY_M_PER_S2,
    min_distance_m: float = 1e-6,
) -> float:
    """Dimensionless cost of transport ``work / (mass * g * |distance|)``.

    NaN if ``|distance|`` is below ``min_distance_m`` [m] (the robot has not travelled; the
    hexapod analysis uses ``GaitSettings.min_travel_body_lengths`` body lengths) or the work
    or the distance is NaN.
    """
    if not (math.isfinite(work_J) and math.isfinite(distance_m)) or abs(distance_m) < max(
        min_distance_m, 1e-12
    ):
        return math.nan
    return work_J / (mass_kg * gravity_m_per_s2 * abs(distance_m))
