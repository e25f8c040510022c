"""Robustness metrics (the analysis part ``robustness``): survival, pushes, damage and
obstacles, on short runs of experiments/hexapod_tripod.yaml in changed worlds.

The science checks: the undisturbed tripod survives; a huge lateral push flips it and a
heavy payload collapses it, at the time of the event; a moderate push is recovered, with a
deviation that a zero push (the same analysis, no force) does not show; losing a leg
slows and turns the robot; a wall is touched when the front of the robot reaches it, by
the undisturbed trajectory, and stops it; a light tall box is pushed forward.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from quadruped_model import SIX_LEG_RENAME, simulate_renamed_hexapod

from musclerun.analysis import (
    COLLAPSE_HEIGHT_FRACTION,
    METRIC_DIGITS,
    METRIC_KEYS,
    OBSTACLE_KEYS,
    PUSH_KEYS,
    ROBUSTNESS_KEYS,
    SEGMENT_KEYS,
    analyze_log,
    format_table,
    ground_level,
    phase_order,
    sliding_mean,
    sliding_speed,
    torso_up_z,
)
from musclerun.config import load_experiment
from musclerun.expand import resolve
from musclerun.record import read_log
from musclerun.simulate import simulate

ROOT = Path(__file__).resolve().parents[1]
EXPERIMENT = ROOT / "experiments" / "hexapod_tripod.yaml"
DOC = ROOT / "docs" / "metrics.md"
DURATION_S = 16.0  # window 5.3-16 s: the walk is steady from ~3 s
PUSH_S = 10.0  # 4.7 s (4.7 strides) after the window start: a full reference


def _run(folder: Path, name: str, sets: list[str], duration_s: float = DURATION_S) -> Path:
    log = folder / f"{name}.mcap"
    experiment = load_experiment(EXPERIMENT, [f"duration_s={duration_s}", *sets])
    simulate(resolve(experiment, EXPERIMENT), log)
    return log


def _push(impulse_y: float) -> str:
    return f"environment.pushes=[{{time_s: {PUSH_S}, impulse_N_s: [0, {impulse_y}, 0]}}]"


CASES: dict[str, tuple[list[str], float]] = {
    "flat": ([], DURATION_S),
    "zero_push": ([_push(0.0)], DURATION_S),
    "push": ([_push(2.0)], DURATION_S),
    "huge_push": ([_push(10.0)], 12.0),
    "payload": (["environment.payload_kg=20"], 9.0),
    "amputate": (["environment.damage=[{leg: R2, time_s: 8}]"], DURATION_S),
    "downhill": (["environment.terrain={kind: slope, slope_deg: -10}"], 12.0),
    "wall": (["environment.obstacles=[{kind: wall, distance_m: 0.6}]"], 12.0),
    "box": (
        [
            "environment.obstacles=[{kind: box, distance_m: 0.5, size_m: [0.05, 0.3, 0.1], "
            "mass_kg: 0.1}]"
        ],
        12.0,
    ),
}


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("robustness")
    return {name: _run(folder, name, sets, d) for name, (sets, d) in CASES.items()}


@pytest.fixture(scope="module")
def metrics(logs: dict[str, Path]) -> dict[str, dict[str, Any]]:
    return {
        name: analyze_log(log, figures=False, write=False).metrics for name, log in logs.items()
    }


# --------------------------------------------------------------------------------------------
# the signals, on arrays with known answers
# --------------------------------------------------------------------------------------------


def test_up_z_of_upright_rolled_and_upside_down_torsos() -> None:
    def roll(deg: float) -> list[float]:
        a = math.radians(deg) / 2
        return [math.cos(a), math.sin(a), 0.0, 0.0]

    up = torso_up_z(np.array([roll(0), roll(90), roll(180), [2.0, 0.0, 0.0, 0.0]]))
    np.testing.assert_allclose(up, [1.0, 0.0, -1.0, 1.0], atol=1e-12)


def test_ground_level_follows_the_slope_through_its_pivot() -> None:
    world = {"ground_z_m": 0.1, "slope_deg": 10.0, "terrain": {"pivot_x_m": 0.5}}
    np.testing.assert_allclose(
        ground_level([0.5, 1.5], world), [0.1, 0.1 + math.tan(math.radians(10))]
    )
    np.testing.assert_allclose(ground_level([3.0], {}), [0.0])  # a log without the record


def test_sliding_speed_and_mean_on_a_uniform_walk() -> None:
    t = np.arange(0.0, 5.0, 0.01)
    pos = np.stack([0.1 * t, 0.05 * t, np.zeros_like(t)], axis=1)
    v = sliding_speed(t, pos, 50)
    assert np.isnan(v[:50]).all() and np.isnan(v[-50:]).all()
    np.testing.assert_allclose(v[50:-50], math.hypot(0.1, 0.05))
    k = np.arange(t.size) % 4
    np.testing.assert_allclose(sliding_mean(np.where(k > 0, 1.0, np.nan), 10)[20:-20], 1.0)
    assert np.isnan(sliding_mean(np.where(k == 0, 1.0, np.nan), 10)).all()  # under half


def test_phase_order_is_one_for_the_pattern_and_low_off_it() -> None:
    t = np.linspace(0.0, 10.0, 1001)
    tripod = np.array([0.0, math.pi, 0.0, math.pi, 0.0, math.pi])  # L1 L2 L3 R1 R2 R3
    phase = 2 * math.pi * t[:, None] + tripod
    np.testing.assert_allclose(phase_order(phase, tripod), 1.0)
    wave = 2 * math.pi * np.arange(6) / 6  # a wave, measured against the tripod: 0
    np.testing.assert_allclose(
        phase_order(2 * math.pi * t[:, None] + wave, tripod), 0.0, atol=1e-12
    )


# --------------------------------------------------------------------------------------------
# survival
# --------------------------------------------------------------------------------------------


def test_the_flat_ground_tripod_survives(metrics) -> None:
    m = metrics["flat"]
    assert set(ROBUSTNESS_KEYS) <= set(m) and set(m) == set(METRIC_KEYS["hexapod"])
    assert m["survived"] is True and m["failure_kind"] is None and m["failure_time_s"] is None
    assert m["nominal_height_m"] == pytest.approx(0.09)  # the model's start height
    assert 0.8 * m["nominal_height_m"] < m["min_height_m"] < m["nominal_height_m"]
    assert m["min_up_z"] > 0.95
    # over the whole run from the start: ~0.11 m/s once walking, after ~2 s of transient
    assert m["distance_before_failure_m"] == pytest.approx(0.11 * (DURATION_S - 2.0), rel=0.2)
    assert m["pushes"] == [] and m["damage"] == [] and m["obstacles"] == []
    assert "robustness: survived" in format_table(m)


def test_a_huge_lateral_push_flips_the_robot_at_the_push(metrics, logs) -> None:
    m = metrics["huge_push"]
    assert m["survived"] is False and m["failure_kind"] == "flip" and m["min_up_z"] < 0
    assert PUSH_S < m["failure_time_s"] < PUSH_S + 0.5  # 10 N s on 1 kg: 10 m/s sideways
    # the distance is the walk up to the push (the undisturbed robot's ~0.11 m/s)
    flat = metrics["flat"]
    assert m["distance_before_failure_m"] == pytest.approx(
        flat["speed_before_failure_m_per_s"] * PUSH_S, rel=0.15
    )
    push = m["pushes"][0]
    assert push["recovered"] is False and push["recovery_time_s"] is None
    assert push["peak_tilt_deg"] > 90  # upside down
    assert "FAILED (flip)" in format_table(m)
    # survival is judged over the whole log, not the analysed window
    early = analyze_log(logs["huge_push"], end_s=PUSH_S - 1.0, figures=False, write=False)
    assert early.metrics["survived"] is False
    assert early.metrics["failure_time_s"] == m["failure_time_s"]


def test_a_heavy_payload_collapses_the_robot(metrics, logs) -> None:
    m = metrics["payload"]
    assert m["survived"] is False and m["failure_kind"] == "collapse"
    assert m["min_height_m"] < COLLAPSE_HEIGHT_FRACTION * m["nominal_height_m"]
    # the payload is there from the start: the legs give way within the first 3 s
    assert 0.0 < m["failure_time_s"] < 3.0
    body = read_log(logs["payload"], ["/body"]).stream("/body")
    i = int(np.searchsorted(body.time_s, m["failure_time_s"]))
    z = body.fields["position"][:, 2]
    assert z[i] < 0.045 <= z[i - 1]  # the first sample below half of the 0.09 m start


def test_walking_downhill_is_not_a_collapse(metrics, logs) -> None:
    """The height is measured above the slope under the torso: walking down a 10 deg slope
    takes the torso below the start's floor level, not below its walking height."""
    m = metrics["downhill"]
    z = read_log(logs["downhill"], ["/body"]).stream("/body").fields["position"][:, 2]
    assert z[-1] < 0.0  # a test on z alone would call this a collapse
    assert m["survived"] is True
    assert m["nominal_height_m"] == pytest.approx(0.09, abs=0.005)  # above the tilted floor
    assert m["min_height_m"] > 0.8 * m["nominal_height_m"]


# --------------------------------------------------------------------------------------------
# pushes
# --------------------------------------------------------------------------------------------


def test_a_moderate_push_is_recovered_and_deviates_more_than_no_push(metrics) -> None:
    push = metrics["push"]["pushes"][0]
    none = metrics["zero_push"]["pushes"][0]
    assert set(push) == set(PUSH_KEYS) and push["applied"] and push["coordination"] == "r_tri"
    assert metrics["push"]["survived"] is True
    # the reference is the same undisturbed walk in both runs (up to the stride period,
    # which is the whole window's)
    assert push["speed_before_m_per_s"] == pytest.approx(none["speed_before_m_per_s"], rel=1e-3)
    assert push["coordination_before"] == pytest.approx(none["coordination_before"], abs=0.01)
    assert push["coordination_before"] > 0.95
    # a zero push never leaves the band: recovered when it ends
    assert none["recovered"] is True and none["recovery_time_s"] == pytest.approx(0.1, abs=0.011)
    assert abs(none["peak_lateral_deviation_m"]) < 0.02  # the sway of the gait
    assert none["peak_speed_change_fraction"] < 0.05
    # 2 N s to the left (+y) on the 1 kg robot (20 N for 0.1 s, twice its weight; below
    # ~1 N s the feet's friction holds it): out of the band, back within a few strides
    assert push["peak_lateral_deviation_m"] > 0.1  # pushed to the left of its path
    assert push["peak_lateral_deviation_m"] > 5 * abs(none["peak_lateral_deviation_m"])
    assert push["peak_speed_change_fraction"] > 0.3
    assert push["min_coordination"] < push["coordination_before"] - push["coordination_band"]
    assert push["recovered"] is True
    assert 0.3 < push["recovery_time_s"] < 5.0
    assert push["recovery_time_s"] > none["recovery_time_s"]
    assert "recovered after" in format_table(metrics["push"])


def test_a_walker_push_measures_the_pattern_it_had(tmp_path, metrics) -> None:
    """The hexapod under other leg names is a walker: its coordination is the order of its
    own pre-push phase pattern, which for this tripod is at least its R_tri."""
    simulate_renamed_hexapod(tmp_path, 0.5)  # writes renamed_hexapod.yaml
    experiment = tmp_path / "renamed_hexapod.yaml"
    log = tmp_path / "renamed_push.mcap"
    run = load_experiment(experiment, [f"duration_s={DURATION_S}", _push(2.0)])
    simulate(resolve(run, experiment), log)
    m = analyze_log(log, figures=False, write=False).metrics
    assert m["kind"] == "walker" and set(m) == set(METRIC_KEYS["walker"])
    assert m["legs"] == [SIX_LEG_RENAME[leg] for leg in ("L1", "L2", "L3", "R1", "R2", "R3")]
    push, hexapod = m["pushes"][0], metrics["push"]["pushes"][0]
    assert push["coordination"] == "phase_pattern"
    # the same robot: the same pre-push walk and the same response
    assert push["speed_before_m_per_s"] == pytest.approx(hexapod["speed_before_m_per_s"])
    assert push["peak_lateral_deviation_m"] == pytest.approx(hexapod["peak_lateral_deviation_m"])
    # its measured pattern fits it at least as well as the ideal tripod does
    assert hexapod["coordination_before"] - 1e-9 <= push["coordination_before"] <= 1.0
    assert push["recovered"] is True
    assert push["recovery_time_s"] == pytest.approx(hexapod["recovery_time_s"], abs=1.0)
    assert "R_tri" not in format_table(m)


# --------------------------------------------------------------------------------------------
# damage
# --------------------------------------------------------------------------------------------


def test_amputating_a_leg_slows_and_turns_the_robot(metrics) -> None:
    m = metrics["amputate"]
    assert m["survived"] is True
    (d,) = m["damage"]
    assert d["kind"] == "amputate" and d["leg"] == "R2" and d["applied"] is True
    before, after = d["before"], d["after"]
    assert set(before) == set(after) == set(SEGMENT_KEYS)
    assert before["window_s"][1] == pytest.approx(8.0, abs=0.011)
    assert after["window_s"][0] == pytest.approx(8.0 + 2 * m["stride_period_s"], abs=0.011)
    # before: the tripod, straight ahead at ~0.11 m/s
    assert before["gait_label"] == "tripod" and before["r_tri"] > 0.95
    assert before["stepping_legs"] == m["legs"]
    assert before["forward_speed_m_per_s"] == pytest.approx(0.11, rel=0.1)
    assert abs(before["heading_drift_deg_per_s"]) < 1.0
    # after: R2 never steps again, the robot is slower and turns (to the damaged side)
    assert "R2" not in after["stepping_legs"] and after["gait_label"] == "none"
    assert after["forward_speed_m_per_s"] < 0.8 * before["forward_speed_m_per_s"]
    assert after["heading_drift_deg_per_s"] < -5.0
    assert d["speed_change_m_per_s"] == pytest.approx(
        after["forward_speed_m_per_s"] - before["forward_speed_m_per_s"]
    )
    assert "amputate R2" in format_table(m)


# --------------------------------------------------------------------------------------------
# obstacles
# --------------------------------------------------------------------------------------------


def test_a_wall_is_touched_when_the_robot_reaches_it_and_stops_it(metrics, logs) -> None:
    m = metrics["wall"]
    (o,) = m["obstacles"]
    assert set(o) == set(OBSTACLE_KEYS) and o["kind"] == "wall"
    assert o["near_face_x_m"] == pytest.approx(0.6)
    # by the undisturbed walk (the same run without the wall), the front of the robot
    # (the torso's centre + half a body length) reaches the wall's face at t_reach
    body = read_log(logs["flat"], ["/body"]).stream("/body")
    front = body.fields["position"][:, 0] + m["body_length_m"] / 2
    t_reach = float(body.time_s[np.argmax(front >= o["near_face_x_m"])])
    speed = metrics["flat"]["forward_speed_m_per_s"]
    assert abs(o["first_contact_s"] - t_reach) < 0.03 / speed  # within 3 cm of walking
    assert o["torso_x_at_contact_m"] == pytest.approx(0.6 - m["body_length_m"] / 2, abs=0.03)
    assert o["approach_speed_m_per_s"] == pytest.approx(speed, rel=0.1)
    assert o["stopped"] is True and o["reversed"] is False
    assert abs(o["speed_after_m_per_s"]) < 0.1 * o["approach_speed_m_per_s"]
    assert o["displacement_m"] == [0.0, 0.0, 0.0]  # a wall does not move
    assert m["survived"] is True
    assert "then stopped" in format_table(m)


def test_a_light_tall_box_is_pushed_forward(metrics) -> None:
    m = metrics["box"]
    (o,) = m["obstacles"]
    assert o["kind"] == "box" and o["mass_kg"] == pytest.approx(0.1)
    assert o["first_contact_s"] is not None and o["max_contact_force_N"] > o["contact_threshold_N"]
    dx, dy, _ = o["displacement_m"]
    assert dx > 0.05 and abs(dy) < dx  # forward, along the robot's path
    assert o["stopped"] is False  # the robot goes on
    assert "moved [+" in format_table(m)


def test_an_environment_free_log_has_empty_event_lists(metrics) -> None:
    for name in ("flat", "payload"):
        m = metrics[name]
        assert m["pushes"] == [] and m["damage"] == [] and m["obstacles"] == []


# --------------------------------------------------------------------------------------------
# the metrics reference
# --------------------------------------------------------------------------------------------


def _documented_fields(prefix: str) -> set[str]:
    return set(
        re.findall(rf"^\| `{re.escape(prefix)}\[\]\.([a-z_A-Z.]+)` \|", DOC.read_text(), re.M)
    )


def test_every_field_of_the_event_dicts_is_documented(metrics) -> None:
    from musclerun.analysis import LOST_LEG_KEYS, WINDOW_EVENT_KEYS

    assert _documented_fields("window_events") == set(WINDOW_EVENT_KEYS)
    assert set(metrics["amputate"]["window_events"][0]) == set(WINDOW_EVENT_KEYS)
    assert _documented_fields("lost_legs") == set(LOST_LEG_KEYS)
    assert set(metrics["amputate"]["lost_legs"][0]) == set(LOST_LEG_KEYS)
    assert _documented_fields("pushes") == set(PUSH_KEYS)
    assert _documented_fields("obstacles") == set(OBSTACLE_KEYS)
    damage = _documented_fields("damage")
    written = set(metrics["amputate"]["damage"][0])
    assert {f for f in damage if "." not in f} == written
    assert {f.split(".", 1)[1] for f in damage if f.startswith("before.")} == set(SEGMENT_KEYS)


# ---------------------------------------------------------------- the README's ladders


def test_the_readme_robustness_table_is_what_the_ladders_measured(tmp_path) -> None:
    """figures/robustness.json is what 'make robustness' measured. The README block is its
    table; its levels are the aggregate of its runs; and the physics gives the first run
    of each ladder again."""
    import importlib
    import sys

    root = Path(__file__).resolve().parents[1]
    sys.path.insert(0, str(root / "studies"))
    robustness = importlib.import_module("robustness")
    results = importlib.import_module("results")
    from musclerun.analysis import analyze_log
    from musclerun.expand import resolve
    from musclerun.simulate import simulate
    from musclerun.sweep import expand_study

    record = json.loads((root / "figures" / "robustness.json").read_text())
    block = results.read_block((root / "README.md").read_text(), robustness.BLOCK)
    assert block == robustness.table(record["levels"])
    for ladder in robustness.LADDERS:
        runs = record["runs"][ladder.name]
        again = [
            {
                "value": r["value"],
                "seed": r["seed"],
                "status": r["status"],
                "metrics": {
                    **{k: r[k] for k in robustness.RUN_KEYS},
                    "pushes": [{"recovery_time_s": r["recovery_time_s"]}],
                },
            }
            for r in runs
        ]
        assert robustness.aggregate(ladder, again) == record["levels"][ladder.name]
        first = runs[0]
        study = expand_study(ladder.file)
        spec = next(
            s
            for s in study.runs
            if s.overrides[ladder.key] == first["value"] and s.overrides["seed"] == first["seed"]
        )
        log = simulate(resolve(spec.experiment), tmp_path / f"{ladder.name}.mcap").log_path
        metrics = analyze_log(log, write=False).metrics
        for key in robustness.RUN_KEYS:
            if isinstance(first[key], float):
                assert metrics[key] == pytest.approx(first[key], abs=1e-12), (ladder.name, key)
            else:
                assert metrics[key] == first[key], (ladder.name, key)


# --------------------------------------------------------------------------------------------
# further checks: signals and rules on arrays with known answers, and two more runs
# --------------------------------------------------------------------------------------------


def test_up_z_ignores_the_heading_and_sees_pitch() -> None:
    def about(axis: int, deg: float) -> list[float]:
        a = math.radians(deg) / 2
        q = [math.cos(a), 0.0, 0.0, 0.0]
        q[1 + axis] = math.sin(a)
        return q

    yawed = [about(2, d) for d in (30.0, 90.0, 180.0)]  # turning: still upright
    pitched = [about(1, 60.0), about(1, 90.0), about(1, 180.0)]  # nose up / over
    np.testing.assert_allclose(torso_up_z(np.array(yawed)), 1.0, atol=1e-12)
    np.testing.assert_allclose(torso_up_z(np.array(pitched)), [0.5, 0.0, -1.0], atol=1e-12)


def _synthetic_torso(speed_after: float, pattern_after: np.ndarray, push_s: float):
    """A 20 s walk at 0.1 m/s with a 1 s stride in the tripod pattern, sampled at 100 Hz;
    from ``push_s`` on it walks at ``speed_after`` with ``pattern_after``."""
    from musclerun.analysis.environment import Torso

    t = np.arange(0.0, 20.0, 0.01)
    v = np.where(t < push_s, 0.1, speed_after)
    x = np.concatenate([[0.0], np.cumsum(v[:-1] * np.diff(t))])
    pos = np.stack([x, np.zeros_like(t), np.full_like(t, 0.09)], axis=1)
    tripod = np.array([0.0, math.pi, 0.0, math.pi, 0.0, math.pi])
    offsets = np.where(t[:, None] < push_s, tripod, pattern_after)
    phase = 2 * math.pi * t[:, None] + offsets
    n = t.size
    tor = Torso(t, pos, np.zeros(n), np.ones(n), pos[:, 2], 0.09, None, None, 1.0, 50, 0.2)
    return tor, phase, tripod


def test_a_push_is_recovered_only_when_speed_and_coordination_return() -> None:
    from musclerun.analysis.robustness import _push_response

    push_s, duration = 10.0, 0.1
    tripod = np.array([0.0, math.pi, 0.0, math.pi, 0.0, math.pi])
    wave = 2 * math.pi * np.arange(6) / 6  # order 0 against the tripod
    cases = {
        "nothing changes": (0.1, tripod, True),
        "the tripod is lost, the speed kept": (0.1, wave, False),
        "the speed halves, the tripod kept": (0.05, tripod, False),
    }
    for name, (speed, pattern, recovered) in cases.items():
        tor, phase, offsets = _synthetic_torso(speed, pattern, push_s)
        out = _push_response(tor, phase, offsets, push_s, duration, 0.0)
        assert out["coordination_before"] == pytest.approx(1.0), name
        assert out["speed_before_m_per_s"] == pytest.approx(0.1), name
        assert out["recovered"] is recovered, name
        if recovered:  # in the band from the push's end on
            assert out["recovery_time_s"] == pytest.approx(duration, abs=1e-9), name
        else:
            assert out["recovery_time_s"] is None, name


def test_the_gait_before_damage_starts_after_an_earlier_push(tmp_path) -> None:
    push_s, damage_s = 6.0, 10.0
    log = _run(
        tmp_path,
        "push_then_amputate",
        [
            f"environment.pushes=[{{time_s: {push_s}, impulse_N_s: [0, 0.5, 0]}}]",
            f"environment.damage=[{{leg: R2, time_s: {damage_s}}}]",
        ],
    )
    m = analyze_log(log, figures=False, write=False).metrics
    (push,) = m["pushes"]
    (d,) = m["damage"]
    push_end = push["applied_at_s"] + push["duration_s"]
    assert m["window_s"][0] < push_s  # the analysed window holds the push
    # the undisturbed gait before the damage: from the push's end to the damage
    assert d["before"]["window_s"][0] == pytest.approx(push_end, abs=0.011)
    assert d["before"]["window_s"][1] == pytest.approx(damage_s, abs=0.011)


def test_an_obstacle_is_touched_above_five_percent_of_the_robot_s_weight(metrics, logs) -> None:
    m = metrics["wall"]
    (o,) = m["obstacles"]
    weight = m["mass_kg"] * 9.81
    assert o["contact_threshold_N"] == pytest.approx(0.05 * weight, rel=1e-3)
    stream = read_log(logs["wall"], ["/obstacles"]).stream("/obstacles")
    force = stream.fields["contact_force"][:, 0]
    first = int(np.argmax(force > 0.05 * weight))
    assert force[first] > 0.05 * weight
    assert o["first_contact_s"] == pytest.approx(float(stream.time_s[first]), abs=1e-9)


def _speed_dip(v0: float, drop: float, dip_end_s: float, body_length_m: float):
    """A 20 s walk at ``v0`` [m/s] with a 1 s stride in the tripod pattern at 100 Hz, slowed
    to ``(1 - drop) v0`` from the push at 10 s until ``dip_end_s``, then at ``v0`` again."""
    from musclerun.analysis.environment import Torso

    t = np.arange(0.0, 20.0, 0.01)
    v = np.where((t >= 10.0 - 1e-9) & (t < dip_end_s - 1e-9), (1.0 - drop) * v0, v0)
    x = np.concatenate([[0.0], np.cumsum(v[:-1] * np.diff(t))])
    pos = np.stack([x, np.zeros_like(t), np.full_like(t, 0.09)], axis=1)
    tripod = np.array([0.0, math.pi, 0.0, math.pi, 0.0, math.pi])
    phase = 2 * math.pi * t[:, None] + tripod
    n = t.size
    tor = Torso(
        t, pos, np.zeros(n), np.ones(n), pos[:, 2], 0.09, None, None, 1.0, 50, body_length_m
    )
    return tor, phase, tripod


@pytest.mark.parametrize(
    ("v0", "drop", "body_length_m", "band"),
    [
        (0.1, 0.6, 0.2, 0.25 * 0.1),  # +-25 % of the speed before the push
        (0.02, 0.7, 0.2, 0.05 * 0.2),  # a slow robot: at least +-0.05 body lengths/s
    ],
    ids=["a-quarter-of-the-speed", "a-twentieth-body-length-per-s"],
)
def test_the_recovery_time_is_where_the_speed_re_enters_the_documented_band(
    v0, drop, body_length_m, band
) -> None:
    # The one-stride centred speed after the dip ends at 13 s is v0 - drop v0 (13.5 - c)/1 s
    # at the window centre c: back within the band (docs/metrics.md) from
    # c = 13.5 - band / (drop v0) on, the first sample at or after it
    from musclerun.analysis.robustness import _push_response

    tor, phase, tripod = _speed_dip(v0, drop, 13.0, body_length_m)
    out = _push_response(tor, phase, tripod, 10.0, 0.1, 0.0)
    assert out["speed_before_m_per_s"] == pytest.approx(v0, rel=1e-9)
    assert out["speed_band_m_per_s"] == pytest.approx(band, rel=1e-9)
    entry_s = 13.5 - band / (drop * v0)
    expected = math.ceil(round(entry_s / 0.01, 6)) * 0.01 - 10.0
    assert 2.5 < expected < 3.5  # well inside the run, after the dip
    assert out["recovered"] is True
    assert out["recovery_time_s"] == pytest.approx(expected, abs=1e-6)


# --------------------------------------------------------------------------------------------
# events inside the analysed window: the headline window, lost legs, the figures over time
# --------------------------------------------------------------------------------------------


def _meets(event: dict[str, Any], window: list[float]) -> bool:
    return event["time_s"] <= window[1] and event["end_s"] >= window[0]


def test_an_amputation_inside_the_window_moves_the_headline_after_it(metrics) -> None:
    m = metrics["amputate"]  # R2 at 8 s; the window 5.3-16 s
    (e,) = m["window_events"]
    assert e == {"kind": "amputate", "time_s": e["time_s"], "end_s": e["time_s"], "leg": "R2",
                 "obstacle": None}  # fmt: skip
    assert e["time_s"] == pytest.approx(8.0, abs=0.011)
    h0, h1 = m["headline_window_s"]
    period = m["stride_period_s"]
    assert m["headline_window_reason"] == "the longest event-free stretch of the window"
    # after the loss and the two strides in which the body settles, to the window's end
    assert h0 > 8.0 + 1.8 * period and h1 == m["window_s"][1]
    assert not _meets(e, [h0, h1]) and (h1 - h0) / period >= 3.0
    # no tripod label and no R_tri from before the loss: R2 is lost, and says so
    assert m["lost_legs"] == [{"leg": "R2", "kind": "amputate", "time_s": e["time_s"]}]
    assert "leg R2 lost at 8.00 s" in m["lost_legs_reason"]
    assert m["gait_label"] != "tripod" and m["nearest_template"] is None
    assert all(m[k] is None for k in ("r_tri", "r_a", "r_b", "tcs_mean", "gait_class_fraction"))
    for key in ("duty_factor", "stride_frequency_hz", "relative_phase_deg", "plv"):
        assert m[key]["R2"] is None and set(m[key]) == set(m["legs"]), key
    row = m["legs"].index("R2")
    assert all(v is None for v in m["plv_matrix"][row])
    assert "R_tri, TCS, gait classes: undefined (R2 lost)" in format_table(m)


def test_the_remaining_legs_get_a_gait_analysis_of_their_own(metrics, logs) -> None:
    """The headline's per-leg values are gait.analyse_gait of the five other legs' columns
    over the headline window (read here by an independent reader of the log)."""
    from musclerun import gait

    m = metrics["amputate"]
    log = read_log(logs["amputate"])
    legs, contacts = log.stream("/legs"), log.stream("/contacts")
    body, muscles = log.stream("/body"), log.stream("/muscles")
    five = [leg for leg in gait.LEGS if leg != "R2"]
    cols = [list(legs.names).index(leg) for leg in five]
    fcols = [list(contacts.names).index(leg) for leg in five]
    h0, h1 = m["headline_window_s"]
    own = gait.analyse_gait(
        legs.time_s, legs.fields["protraction"][:, cols], legs.fields["lift"][:, cols],
        contacts.fields["normal_force"][:, fcols], body.fields["position"],
        body.fields["orientation"], muscles.fields["force"], muscles.fields["velocity"],
        m["mass_kg"], m["body_length_m"], start_s=h0, end_s=h1,
        contact_threshold_N=m["contact_threshold_N"], legs=five,
        settings=__import__("musclerun.analysis.part", fromlist=["_"]).gait_settings(),
    ).metrics  # fmt: skip
    own = gait.round_floats(own, METRIC_DIGITS)  # as metrics.json writes them
    for key in ("relative_phase_deg", "duty_factor", "stride_frequency_hz", "plv"):
        assert {k: v for k, v in m[key].items() if k != "R2"} == own[key], key
    assert m["forward_speed_m_per_s"] == own["forward_speed_m_per_s"]
    assert m["gait_label"] == own["gait_label"]  # five legs have no templates
    # the left legs still walk in their own pattern: L2 in anti-phase with L1
    phase = m["relative_phase_deg"]
    assert phase["L1"] == 0.0 and abs((phase["L2"] - 180.0 + 180.0) % 360.0 - 180.0) < 45.0


def test_a_window_without_an_event_free_stretch_is_flagged(logs) -> None:
    from musclerun.analysis.headline import WindowEventWarning

    with pytest.warns(WindowEventWarning, match=r"amputate R2 at 8\.00 s inside the analysed"):
        m = analyze_log(logs["amputate"], start_s=6.5, end_s=11.0, write=False).metrics
    assert m["headline_window_s"] == m["window_s"]
    assert "(flagged)" in m["headline_window_reason"]
    assert m["stride_metrics_reliable"] is False
    assert any("amputate R2 at 8.00 s" in n for n in m["stride_metrics_notes"])
    assert "[UNRELIABLE]" in format_table(m)


@pytest.mark.parametrize("name", ["amputate", "push", "wall"])
def test_no_window_gives_an_unflagged_headline_across_an_event(logs, name) -> None:
    for start, end in ((None, None), (6.5, 11.0), (5.0, 9.5), (7.0, None), (9.5, None)):
        m = analyze_log(logs[name], start_s=start, end_s=end, write=False).metrics
        assert m["window_events"], (name, start, end)  # every one of these holds the event
        for e in m["window_events"]:
            crosses = _meets(e, m["headline_window_s"])
            assert not crosses or m["stride_metrics_reliable"] is False, (name, start, end, e)


def test_a_leg_lost_before_the_window_is_still_lost(logs) -> None:
    m = analyze_log(logs["amputate"], start_s=12.0, write=False).metrics
    assert m["window_events"] == [] and m["headline_window_reason"] == "no event in the window"
    assert m["headline_window_s"] == m["window_s"]
    assert [x["leg"] for x in m["lost_legs"]] == ["R2"] and m["r_tri"] is None


def test_an_undisturbed_run_keeps_the_whole_window(metrics) -> None:
    m = metrics["flat"]
    assert m["window_events"] == [] and m["lost_legs"] == [] and m["lost_legs_reason"] is None
    assert m["headline_window_s"] == m["window_s"]
    assert m["headline_window_reason"] == "no event in the window"
    assert m["r_tri"] > 0.95 and m["gait_label"] == "tripod"


def test_a_push_inside_the_window_is_recorded_and_warned_in_one_line(tmp_path, logs) -> None:
    import subprocess
    import sys

    out = tmp_path / "push"
    proc = subprocess.run(
        [sys.executable, "-m", "musclerun.cli", "analyze", str(logs["push"]), "-o", str(out),
         "--no-figures"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    m = json.loads((out / "metrics.json").read_text())
    (e,) = m["window_events"]
    assert e["kind"] == "push" and e["time_s"] == pytest.approx(PUSH_S, abs=0.011)
    assert e["end_s"] == pytest.approx(PUSH_S + 0.1, abs=0.011)
    lines = [ln for ln in proc.stderr.splitlines() if "push at 10.00 s" in ln]
    assert len(lines) == 1 and lines[0].startswith("warning: push at 10.00 s inside the")
    assert "headline metrics over its longest event-free stretch" in lines[0]
    h = m["headline_window_s"]
    assert not _meets(e, h) and (h[1] - h[0]) / m["stride_period_s"] >= 3.0
    assert f"{h[0]:.2f}-{h[1]:.2f} s" in lines[0]
    # over the event-free stretch the tripod is the undisturbed one
    assert m["gait_label"] == "tripod" and m["r_tri"] > 0.95
    assert "events in the window: push at 10.00 s" in proc.stdout


@pytest.fixture
def drawn(monkeypatch: pytest.MonkeyPatch) -> dict[str, list[dict[str, Any]]]:
    """The axes of every figure saved, by file stem: x range, vertical lines and texts."""
    from musclerun import plots

    figures: dict[str, list[dict[str, Any]]] = {}
    save = plots.figure.save

    def keep(fig, stem, formats):  # type: ignore[no-untyped-def]
        figures[Path(stem).name] = [
            {
                "xlim": ax.get_xlim(),
                "vlines": [
                    float(ln.get_xdata()[0])
                    for ln in ax.lines
                    if len(ln.get_xdata()) == 2 and ln.get_xdata()[0] == ln.get_xdata()[1]
                ],
                "texts": [t.get_text() for t in ax.texts],
            }
            for ax in fig.axes
        ]
        return save(fig, stem, formats)

    for module in (plots.run, plots.sweep, plots.search):  # each saves its figures
        monkeypatch.setattr(module, "save", keep)
    return figures


def test_the_figures_over_time_show_and_mark_the_events(tmp_path, logs, drawn) -> None:
    result = analyze_log(logs["amputate"], tmp_path / "out")
    assert (tmp_path / "out" / "fig_time_series.png").is_file()
    at = result.metrics["window_events"][0]["time_s"]
    for name in ("fig_time_series", "fig_r_tri", "fig_leg_angles", "fig_footfall"):
        axes = drawn[name]
        for ax in axes:
            assert ax["xlim"][0] <= at <= ax["xlim"][1], name  # the span shows the event
            assert at in ax["vlines"], name
        assert any("amputate R2" in t for ax in axes for t in ax["texts"]), name
    # the time series: speed, heading, tilt and R_tri over the whole run
    assert len(drawn["fig_time_series"]) == 4
    assert drawn["fig_time_series"][0]["xlim"] == pytest.approx((0.0, DURATION_S), abs=0.02)


def test_an_event_moves_the_figure_span_to_it() -> None:
    from musclerun import plots

    t = np.arange(0.0, 30.0, 0.01)
    window = t >= 10.0
    last = plots.time_span(t, window, 6.0)
    assert t[last][0] == pytest.approx(24.0, abs=0.011)  # no event: the last 6 s
    event = plots.EventMark(12.0, 12.0, "amputate R2")
    around = plots.time_span(t, window, 6.0, [event])
    assert t[around][0] == pytest.approx(10.0) and t[around][-1] >= 16.0 - 0.011
    late = plots.time_span(t, window, 6.0, [plots.EventMark(20.0, 20.1, "push")])
    assert t[late][0] == pytest.approx(18.0, abs=0.011) and t[late][-1] >= 24.0 - 0.011


def test_a_trailing_window_does_not_move_an_event_earlier() -> None:
    """A tripod that turns into a wave at t_e = 10 s (touchdowns every 1 s, 100 Hz): the
    causal phase with a trailing mean keeps the tripod's order 1 up to t_e and changes from
    there; the event phase with a centred mean (as the metrics use) starts to change before."""
    from musclerun import gait
    from musclerun.analysis.series import (
        active_order,
        causal_phase,
        trailing_mean,
        trailing_speed,
    )

    t = np.round(np.arange(0.0, 20.0, 0.01), 10)
    t_e, dt = 10.0, 0.01
    tripod = np.array([0.0, 0.5, 0.0, 0.5, 0.0, 0.5])  # L1 L2 L3 R1 R2 R3 [cycles]
    wave = np.arange(6) / 6.0
    touchdowns = []
    for j in range(6):
        times = [k + tripod[j] for k in range(10)] + [k + wave[j] for k in range(10, 20)]
        touchdowns.append(np.searchsorted(t, np.array([x for x in times if x < 20.0]) - 1e-9))
    offsets = np.pi * np.array([0.0, 1.0, 0.0, 1.0, 0.0, 1.0])
    w = 100  # one stride
    phase = causal_phase(t, touchdowns)
    causal = trailing_mean(active_order(phase, offsets, np.ones(phase.shape, dtype=bool)), w)
    before = (t >= 3.0) & (t < t_e)
    np.testing.assert_allclose(causal[before], 1.0, atol=1e-9)
    assert np.nanmin(causal[(t >= t_e) & (t < t_e + 1.0)]) < 0.9  # the change is drawn
    centred = sliding_mean(phase_order(gait.event_phase(t, [t[i] for i in touchdowns]), offsets),
                           w // 2)  # fmt: skip
    assert np.nanmin(centred[before]) < 0.99  # what a centred window would have drawn
    # the speed: a step from 0.1 to 0.2 m/s at t_e
    v = np.where(t < t_e, 0.1, 0.2)
    x = np.concatenate([[0.0], np.cumsum(v[:-1] * dt)])
    pos = np.stack([x, np.zeros_like(t), np.zeros_like(t)], axis=1)
    speed = trailing_speed(t, pos, w)
    np.testing.assert_allclose(speed[(t >= 1.0) & (t <= t_e)], 0.1, rtol=1e-9)
    assert speed[int(round((t_e + 0.5) / dt))] > 0.14
    assert sliding_speed(t, pos, w // 2)[int(round((t_e - 0.3) / dt))] > 0.11  # centred: early


def test_the_readme_robustness_prose_is_what_the_table_says() -> None:
    """The numbers of the prose under the ladders' table come from figures/robustness.json."""
    root = Path(__file__).resolve().parents[1]
    levels = json.loads((root / "figures" / "robustness.json").read_text())["levels"]
    readme = " ".join((root / "README.md").read_text().split())
    push = {tuple(level["value"]): level for level in levels["push"]}
    assert f"({push[(1.0, 0.0, 0.0)]['recovery_s']:.1f} s) to recover" in readme
    fore, side = push[(2.0, 0.0, 0.0)], push[(0.0, 2.0, 0.0)]
    flips = f"{fore['runs'] - fore['survived']} of {fore['runs']} fore-aft pushes and "
    assert flips + f"{side['runs'] - side['survived']} of {side['runs']} lateral ones" in readme
    loss = {level["value"]: level for level in levels["leg_loss"]}
    turns = (
        f"{loss['L1']['heading_drift']:+.1f} deg/s without L1, "
        f"{loss['L3']['heading_drift']:+.1f} without L3, "
        f"{loss['L2']['heading_drift']:+.1f} without L2"
    )
    assert f"({turns})" in readme
    intact = next(lv["speed"] for lv in levels["slope"] if lv["value"] == 0.0)
    shares = sorted(round(100 * lv["speed"] / intact) for lv in loss.values())
    assert f"falls to {shares[0]}-{shares[-1]} % of the intact" in readme
    steep = next(lv for lv in levels["slope"] if lv["value"] == 15.0)
    assert f"(R_tri {steep['r_tri']:.2f})" in readme
    slowest = min(lv["speed"] for lv in levels["payload"])  # up to 1 kg
    assert f"costs {round(100 * (1 - slowest / intact))} % of the speed" in readme
