"""What a walking run's log says of its environment, over the whole run: the log's world
and events records, and the torso against the floor (its height, its up axis, a flip or a
collapse), shared by the headline window (:mod:`musclerun.analysis.headline`) and the
robustness part."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
import numpy.typing as npt

from musclerun import gait
from musclerun.analysis.part import Run
from musclerun.errors import LogFormatError
from musclerun.record import Log

FloatArray = npt.NDArray[np.float64]

ENVIRONMENT_RECORD = "musclerun.environment"  # as musclerun.simulate writes it
EVENTS_RECORD = "musclerun.events"  # as musclerun.events writes it
# Collapse: the torso below this fraction of its nominal height (the start height above
# the ground); a flip: the torso's up axis pointing below the horizon (up_z <= 0).
COLLAPSE_HEIGHT_FRACTION = 0.5
# Obstacle contact: the robot's normal force on it above this fraction of its body weight.
OBSTACLE_CONTACT_FRACTION = 0.05


def json_record(log: Log, record: str, default: Any) -> Any:
    """The parsed ``json`` entry of a metadata record (``default`` when the log lacks it)."""
    text = log.metadata.get(record, {}).get("json")
    if text is None:
        return default
    try:
        return json.loads(text)
    except ValueError:
        raise LogFormatError(f"{log.path}: metadata {record}.json is not JSON") from None


def torso_up_z(body_quat_wxyz: npt.ArrayLike) -> FloatArray:
    """World z component of the torso's local +z axis, ``1 - 2 (x^2 + y^2)`` of the unit
    quaternion (w, x, y, z): 1 upright, 0 on its side, -1 upside down; shape (n,)."""
    q = np.asarray(body_quat_wxyz, dtype=float)
    _, x, y, _ = (q / np.linalg.norm(q, axis=1, keepdims=True)).T
    return np.asarray(1.0 - 2.0 * (x * x + y * y), dtype=float)


def ground_level(x_m: npt.ArrayLike, world: Mapping[str, Any]) -> FloatArray:
    """The floor level under ``x_m`` [m]: ``ground_z_m + tan(slope_deg) (x - pivot_x_m)``
    from the log's world record (0 without one); the bumps of rough or stepped terrain are
    not included."""
    x = np.asarray(x_m, dtype=float)
    ground = float(world.get("ground_z_m") or 0.0)
    slope = math.tan(math.radians(float(world.get("slope_deg") or 0.0)))
    pivot = float((world.get("terrain") or {}).get("pivot_x_m") or 0.0)
    return np.asarray(ground + slope * (x - pivot), dtype=float)


def sliding_speed(time_s: FloatArray, position_m: FloatArray, half: int) -> FloatArray:
    """Horizontal torso speed [m/s] over a centred window of ``2 half`` samples:
    ``|xy(i + half) - xy(i - half)| / (t(i + half) - t(i - half))``; NaN where the window
    leaves the run; shape (n,)."""
    n = time_s.size
    out = np.full(n, np.nan)
    if half < 1 or n <= 2 * half:
        return out
    d = position_m[2 * half :, :2] - position_m[: -2 * half, :2]
    out[half:-half] = np.linalg.norm(d, axis=1) / (time_s[2 * half :] - time_s[: -2 * half])
    return out


@dataclass
class Torso:
    """The torso over the whole run (not only the window) and the run's timing.

    Attributes:
        time_s: sample times [s], shape (n,).
        position_m: torso position [m], shape (n, 3).
        heading_rad: unwrapped heading [rad], shape (n,).
        up_z: world z of the torso's up axis, shape (n,).
        height_m: torso height above the floor level under it [m], shape (n,).
        nominal_height_m: the start height above the floor [m].
        failure: index of the first failed sample, or None.
        failure_kind: "flip", "collapse" or None.
        stride_period_s: the gait's stride period [s] (NaN when nothing oscillates).
        half: half a stride period in samples (0 when the stride period is unknown).
        body_length_m: body length [m].
    """

    time_s: FloatArray
    position_m: FloatArray
    heading_rad: FloatArray
    up_z: FloatArray
    height_m: FloatArray
    nominal_height_m: float
    failure: int | None
    failure_kind: str | None
    stride_period_s: float
    half: int
    body_length_m: float

    @cached_property
    def speed(self) -> FloatArray:
        """Horizontal speed over one stride, centred [m/s] (NaN without a stride period)."""
        if self.half < 1:
            return np.full(self.time_s.size, np.nan)
        return sliding_speed(self.time_s, self.position_m, self.half)

    @property
    def end(self) -> int:
        """One past the last sample before the failure (n when the robot survived)."""
        return self.time_s.size if self.failure is None else self.failure

    def index(self, time_s: float) -> int:
        """The first sample at or after ``time_s`` (n when none)."""
        return int(np.searchsorted(self.time_s, time_s - 1e-9))

    def strides(self, k: float) -> float:
        """``k`` stride periods [s] (NaN when the stride period is unknown)."""
        return k * self.stride_period_s


def torso(run: Run, world: Mapping[str, Any]) -> Torso:
    body = run.streams["/body"]
    t, pos, quat = run.time_s, body.fields["position"], body.fields["orientation"]
    up = torso_up_z(quat)
    height = pos[:, 2] - ground_level(pos[:, 0], world)
    start = world.get("start_height_m")
    nominal = float(start) if start is not None else float(height[0])
    bad = (up <= 0.0) | (height < COLLAPSE_HEIGHT_FRACTION * nominal)
    failure = int(np.argmax(bad)) if bad.any() else None
    kind = None if failure is None else ("flip" if up[failure] <= 0.0 else "collapse")
    period = run.walk.analysis.metrics.get("stride_period_s")
    period = float(period) if period is not None else math.nan
    dt = float(np.median(np.diff(t)))
    half = int(round(period / 2.0 / dt)) if math.isfinite(period) else 0
    return Torso(
        t,
        pos,
        gait.heading_rad(quat),
        up,
        height,
        nominal,
        failure,
        kind,
        period,
        half,
        run.walk.body_length_m,
    )
