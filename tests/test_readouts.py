"""The registry of logged quantities (musclerun.readouts.READOUTS) drives the log.

- every quantity a topic logs has one registry entry (or is the controller's), and each
  entry is read one way: a gather or a Python read;
- a gather reads a view of the run's MjData, never a copy, and its values are the named
  readouts' (leg angles with their signs);
- a readout whose values per sample are not its field's width is refused before the run;
- the named look-ups find what MuJoCo's named access finds.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pytest

from musclerun import readouts, streams
from musclerun.provenance import load_run
from musclerun.readouts import READOUTS, Readout, Readouts
from musclerun.simulate import controller
from musclerun.streams import TOPICS, Sampler

ROOT = Path(__file__).resolve().parents[1]


class _Rows:
    """A writer that keeps nothing (the sampler is only built and filled here)."""

    def write_rows(self, *args: Any) -> None:
        pass


def _hexapod() -> Any:
    return load_run(ROOT / "experiments" / "hexapod_tripod.yaml", duration_s=0.1)


def test_every_logged_quantity_has_one_way_to_be_read() -> None:
    for t in TOPICS:
        for q in t.quantities:
            if q in streams.CONTROLLER_QUANTITIES or q == "length":
                continue
            r = READOUTS[q]
            assert r.width >= 1
            assert r.array or r.read is not None, q
            assert (r.start is None) == (not r.array), q
    assert streams.APPLIED == {"force", "foot_force", "obstacle_force"}


def test_gathers_are_views_of_the_data_and_equal_the_readouts() -> None:
    run = _hexapod()
    body = run.body
    d = body.data
    mujoco.mj_resetData(body.model, d)
    d.qpos[body.joint_qpos] = np.linspace(-0.3, 0.3, len(body.joint_qpos))
    mujoco.mj_step(body.model, d, 3)
    gathers, reads = body.readouts.plan(list(READOUTS))
    assert [q for q, _, _ in reads] == ["obstacle_force", "obstacle_position"]  # no obstacles
    got: dict[str, np.ndarray] = {}
    for g in gathers:
        owner = getattr(d, READOUTS[g.parts[0][0]].array)
        assert np.shares_memory(g.source, owner)  # a view: the values as they are now
        values, start = g.source[g.index], 0
        for q, n in g.parts:
            got[q] = values[start : start + n] * g.signs.get(q, 1.0)
            start += n
    np.testing.assert_array_equal(got["joint_position"], body.joint_positions())
    np.testing.assert_array_equal(got["protraction"], body.protraction())
    np.testing.assert_array_equal(got["lift"], body.lift())
    np.testing.assert_array_equal(got["torso_position"], body.torso_position())
    np.testing.assert_array_equal(got["torso_quat"], body.torso_quat())
    np.testing.assert_array_equal(got["velocity"], body.muscle_velocities())
    np.testing.assert_array_equal(got["force"], body.muscle_forces())
    np.testing.assert_array_equal(got["foot_force"], body.foot_forces())


def test_a_readout_of_the_wrong_width_is_refused(monkeypatch) -> None:
    """An entry whose indices give other than its field's values per sample (here the
    quaternion gathered twice: 8 values for a field of 4) stops the run before it starts."""
    run = _hexapod()
    twice = dataclasses.replace(
        READOUTS["torso_quat"], start=lambda b: [b.free_qpos + 3, b.free_qpos + 3]
    )
    monkeypatch.setitem(READOUTS, "torso_quat", twice)
    with pytest.raises(
        ValueError, match="readout torso_quat: 8 values per sample, its field has 4"
    ):
        Sampler(run.body, controller(run), _Rows(), 4)  # type: ignore[arg-type]


def test_a_new_readout_is_one_entry(monkeypatch) -> None:
    """A registry entry of a new quantity (foot positions from the foot sites' frames) is
    gathered from site_xpos: three values per foot, a view of the data."""
    run = _hexapod()
    body = run.body
    sites = [readouts.find(body.model, "site", f"{leg}_foot_site") for leg in body.foot_names]
    if min(sites, default=-1) < 0:
        pytest.skip("the hexapod's feet have no sites of their names")
    entry = Readout("foot_position", 3, array="site_xpos", start=lambda b: [3 * s for s in sites])
    monkeypatch.setitem(READOUTS, "foot_position", entry)
    mujoco.mj_forward(body.model, body.data)
    (g,), _ = Readouts(body, body.data).plan(["foot_position"])
    assert g.parts == (("foot_position", 3 * len(sites)),)
    np.testing.assert_array_equal(g.source[g.index], body.data.site_xpos[sites].ravel())


def test_named_look_ups_agree_with_mujoco_s_named_access() -> None:
    model = _hexapod().body.model
    assert readouts.find(model, "joint", "L1_lift") == model.joint("L1_lift").id
    assert readouts.find(model, "joint", "nope") == -1
    assert readouts.name_of(model, "body", model.body("torso").id) == "torso"
    assert readouts.body_name(model, 0) == "world"
    assert readouts.sensor_address(model, "L1_foot") == int(model.sensor("L1_foot").adr[0])
    lo, hi = readouts.joint_range_deg(model, "L1_lift") or (0.0, 0.0)
    np.testing.assert_allclose([lo, hi], np.degrees(model.joint("L1_lift").range))
    assert readouts.free_start(model) is not None
