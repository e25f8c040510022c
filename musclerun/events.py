"""Scheduled events of a run: pushes on the torso and the loss of legs, and their log.

:class:`Schedule` is made from the experiment's ``environment`` and the body (leg, torso,
muscle and geom names are checked here: an unknown leg is a ConfigError naming the valid
ones). The step loop calls :meth:`Schedule.apply` at the start of every control period;
an event starts at the first control period at or after its ``time_s``.

- A push sets ``xfrc_applied`` of the torso (a force at its centre of mass) to
  ``impulse / (n * control_period)`` for ``n = max(1, round(duration_s /
  control_period))`` control periods, so the impulse is exact; then clears it.
- ``amputate``: the lower leg (the body the leg's lift joint moves, and everything below
  it, the foot included) stops colliding (``contype = conaffinity = 0``), becomes
  invisible and nearly massless (``AMPUTATED_MASS_KG`` and a matching inertia: a body
  with joints needs some), and the leg's muscles stop pulling (their actuators' gain and
  bias set to 0). ``paralyse``: only the muscles. A leg's muscles are those whose tendons
  move its lift or swing joint. Neurons keep running: they are never told.

Every event is written, as it happens, to the topic ``/events`` (``foxglove.Log``, shown by
Foxglove's Log panel) and listed in the metadata record ``musclerun.events`` (JSON: time,
kind and details of each, with the push forces and durations as applied).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from musclerun import readouts
from musclerun.config import EnvironmentConfig
from musclerun.errors import ConfigError

if TYPE_CHECKING:
    from musclerun.body import Body
    from musclerun.record import LogWriter

EVENTS_TOPIC = "/events"
EVENTS_RECORD = "musclerun.events"
AMPUTATED_MASS_KG = 1e-6
_INTERNAL = ("geoms", "bodies", "actuators")  # model ids: not part of the record


@dataclass
class Event:
    """One scheduled event (see the module docstring)."""

    time_s: float
    kind: str  # push | amputate | paralyse
    detail: dict[str, Any]
    started: bool = False
    ended: bool = False
    start_k: int = 0
    end_k: int = 0


@dataclass
class Schedule:
    """The events of one run, applied to the body's ``model``/``data`` as time passes."""

    body: Body
    control_dt_s: float
    events: list[Event] = field(default_factory=list)
    writer: LogWriter | None = None
    _channel: int | None = None
    _log: Any = None
    _saved: dict[str, np.ndarray] = field(default_factory=dict)

    @classmethod
    def of(cls, env: EnvironmentConfig, body: Body, control_dt_s: float, label: str) -> Schedule:
        """The schedule of an experiment; ConfigError names a leg the body lacks."""
        sched = cls(body, control_dt_s)
        if (env.pushes or env.damage) and body.torso_id is None and env.pushes:
            raise ConfigError(
                f"{label}: environment.pushes: the robot has no torso (a body with a free "
                "joint, or body.torso) to push"
            )
        for p in env.pushes:
            n = max(1, int(round(p.duration_s / control_dt_s)))
            force = [float(v) / (n * control_dt_s) for v in p.impulse_N_s]
            sched.events.append(
                Event(
                    p.time_s,
                    "push",
                    {
                        "impulse_N_s": [float(v) for v in p.impulse_N_s],
                        "force_N": force,
                        "duration_s": n * control_dt_s,
                        "periods": n,
                    },
                )
            )
        for i, d in enumerate(env.damage):
            if d.leg not in body.legs:
                valid = ", ".join(body.legs) or "none (the robot has no legs)"
                raise ConfigError(
                    f"{label}: environment.damage.{i}.leg: no leg '{d.leg}'; legs: {valid}"
                )
            sched.events.append(Event(d.time_s, d.kind, {"leg": d.leg, **leg_parts(body, d.leg)}))
        sched.events.sort(key=lambda e: (e.time_s, e.kind))
        return sched

    def open_log(self, writer: LogWriter) -> None:
        """Register ``/events`` on the log (call before the run starts)."""
        if not self.events:
            return
        from foxglove_schemas_protobuf.Log_pb2 import Log

        from musclerun.scene import file_descriptor_set

        self.writer, self._log = writer, Log
        self._channel = writer.add_raw_channel(
            EVENTS_TOPIC, Log.DESCRIPTOR.full_name, "protobuf", file_descriptor_set(Log), "protobuf"
        )

    def apply(self, k: int, time_s: float) -> None:
        """Start and end the events due at control period ``k`` (simulated time ``time_s``)."""
        for e in self.events:
            if not e.started and time_s >= e.time_s - 1e-9:
                e.started, e.start_k = True, k
                self._start(e, time_s)
            if (
                e.kind == "push"
                and e.started
                and not e.ended
                and k >= e.start_k + e.detail["periods"]
            ):
                e.ended, e.end_k = True, k
                self.body.readouts.push_torso((0.0, 0.0, 0.0))

    def next_change(self, k: int) -> int | None:
        """The first control period after ``k`` at which :meth:`apply` starts or ends an
        event (None: none will), once ``apply`` has run for period ``k``. Between the two,
        ``apply`` changes nothing, so a step loop may leave it out."""
        dt = self.control_dt_s
        due: list[int] = []
        for e in self.events:
            if not e.started:
                # the first j with j * dt >= time_s - 1e-9, as apply() tests it
                j = max(k + 1, int((e.time_s - 1e-9) / dt) - 2)
                while j * dt < e.time_s - 1e-9:
                    j += 1
                due.append(j)
            elif e.kind == "push" and not e.ended:
                due.append(max(k + 1, e.start_k + e.detail["periods"]))
        return min(due) if due else None

    @property
    def pending(self) -> bool:
        return any(not e.started or (e.kind == "push" and not e.ended) for e in self.events)

    def _save(self) -> None:
        m = self.body.model
        if not self._saved:
            for name in (
                "actuator_gainprm",
                "actuator_biasprm",
                "geom_contype",
                "geom_conaffinity",
                "geom_rgba",
                "body_mass",
                "body_inertia",
            ):
                self._saved[name] = np.array(getattr(m, name))

    def restore(self) -> None:
        """Undo what the events changed in the model, and clear the push force (so that the
        body can be simulated again from the start)."""
        m = self.body.model
        for name, values in self._saved.items():
            getattr(m, name)[...] = values
        self._saved = {}
        if self.body.torso_id is not None:
            self.body.readouts.push_torso(None)
        for e in self.events:
            e.started = e.ended = False

    def _start(self, e: Event, time_s: float) -> None:
        body, m = self.body, self.body.model
        self._save()
        if e.kind == "push":
            body.readouts.push_torso(e.detail["force_N"])
            text = (
                f"push {e.detail['impulse_N_s']} N s on the torso for {e.detail['duration_s']:g} s"
            )
        else:
            for a in e.detail["actuators"]:
                m.actuator_gainprm[a, :] = 0.0
                m.actuator_biasprm[a, :] = 0.0
            if e.kind == "amputate":
                for g in e.detail["geoms"]:
                    m.geom_contype[g] = 0
                    m.geom_conaffinity[g] = 0
                    m.geom_rgba[g, 3] = 0.0
                for b in e.detail["bodies"]:
                    m.body_mass[b] = AMPUTATED_MASS_KG
                    m.body_inertia[b] = AMPUTATED_MASS_KG * 1e-4
            text = f"{e.kind} leg {e.detail['leg']} ({', '.join(e.detail['muscles'])} off)"
        e.detail["applied_at_s"] = time_s
        self._write(time_s, text)

    def _write(self, time_s: float, text: str) -> None:
        if self._channel is None or self.writer is None:
            return
        msg = self._log()
        t_ns = int(round(time_s * 1e9))
        msg.timestamp.seconds, msg.timestamp.nanos = divmod(t_ns, 1_000_000_000)
        msg.level = self._log.WARNING
        msg.message = text
        msg.name = "musclerun.environment"
        self.writer.write_raw(self._channel, t_ns, msg.SerializeToString())

    def record(self) -> dict[str, str]:
        """The ``musclerun.events`` metadata record: every event as scheduled and applied."""
        rows = []
        for e in self.events:
            detail = {
                k: v for k, v in e.detail.items() if k not in ("geoms", "bodies", "actuators")
            }
            rows.append({"time_s": e.time_s, "kind": e.kind, "applied": e.started, **detail})
        return {"json": json.dumps(rows, allow_nan=False)}


def leg_parts(body: Body, leg: str) -> dict[str, Any]:
    """What losing ``leg`` touches: its muscles (names, actuator ids), and the bodies and
    geoms of its lower leg (the lift joint's body and its descendants;
    :func:`musclerun.readouts.leg_parts`)."""
    return readouts.leg_parts(body, leg, body.moment_arms())
