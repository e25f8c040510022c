"""Gait analysis of a robot with other legs than the hexapod's: a four-legged model, and
the hexapod under other leg names.

The model is the hexapod with its middle legs removed and the others renamed
L1 -> LF, R1 -> RF, L3 -> LH, R3 -> RH; it need not walk well. The checks are that the
whole pipeline names its per-leg metrics and figures after the log's legs, leaves out the
tripod metrics, and that its phases agree with a computation straight from the contacts.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from contact_events import touchdowns_after_swings
from quadruped_model import SIX_LEG_RENAME, simulate_quadruped, simulate_renamed_hexapod

from musclerun import gait
from musclerun.analysis import METRIC_KEYS, analyze_log, detect_kind, format_table
from musclerun.config import load_experiment
from musclerun.expand import resolve
from musclerun.record import read_log
from musclerun.simulate import simulate

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def quadruped_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return simulate_quadruped(tmp_path_factory.mktemp("quadruped"))


@pytest.fixture(scope="module")
def quadruped(quadruped_log: Path, tmp_path_factory: pytest.TempPathFactory):
    return analyze_log(quadruped_log, tmp_path_factory.mktemp("quadruped_analysis"))


def _circular_diff_deg(a: float, b: float) -> float:
    return abs((a - b + 180.0) % 360.0 - 180.0)


def test_the_model_has_the_renamed_legs(quadruped_log: Path) -> None:
    log = read_log(quadruped_log)
    assert list(log.stream("/legs").names) == ["LF", "LH", "RF", "RH"]
    assert sorted(log.stream("/contacts").names) == ["LF", "LH", "RF", "RH"]
    assert len(log.stream("/muscles").names) == 16
    assert detect_kind(log) == "walker"


def test_walker_metrics_are_named_after_the_log_legs(quadruped) -> None:
    m = quadruped.metrics
    assert quadruped.kind == "walker" and m["kind"] == "walker"
    assert set(m) == set(METRIC_KEYS["walker"])
    assert not set(gait.TRIPOD_METRIC_KEYS) & set(m)
    # four legs with the quadruped's names: in its template role order LF, RF, LH, RH
    assert m["legs"] == list(gait.QUADRUPED_LEGS)
    for key in ("stride_frequency_hz", "stride_count", "duty_factor", "relative_phase_deg", "plv"):
        assert list(m[key]) == m["legs"], key
    assert np.array(m["relative_phase_matrix_deg"], dtype=float).shape == (4, 4)
    assert m["relative_phase_deg"]["LF"] == pytest.approx(0.0)
    assert m["contact_threshold_N"] == pytest.approx(0.05 * m["mass_kg"] * 9.81 / 4)
    assert set(m["template_distances_rad"]) == set(gait.QUADRUPED_TEMPLATES)
    assert m["gait_label"] in (*gait.QUADRUPED_TEMPLATES, gait.UNCLASSIFIED)
    assert all(m["stride_count"][leg] >= 1 for leg in m["legs"])  # every leg steps
    assert m["forward_distance_m"] is not None and m["muscle_work_J"] > 0
    table = format_table(m)
    assert "phase vs LF" in table and "R_tri" not in table and "RH" in table


def test_walker_phases_agree_with_touchdowns_from_contact_forces(quadruped_log, quadruped):
    """Stride frequencies and, for legs locked to LF, relative phases match a step count
    straight from the /contacts forces and the leg angles, by the analysis's swing rule in
    plain loops (see the hexapod's test in test_analysis.py)."""
    m = quadruped.metrics
    log = read_log(quadruped_log, ["/contacts", "/legs"])
    contacts, legs = log.stream("/contacts"), log.stream("/legs")
    t = contacts.time_s
    start, end = m["window_s"]
    tds = {}
    for leg in m["legs"]:
        force = contacts.fields["normal_force"][:, contacts.names.index(leg)]
        j = legs.names.index(leg)
        td = touchdowns_after_swings(
            t,
            force,
            m["contact_threshold_N"],
            legs.fields["protraction"][:, j],
            legs.fields["lift"][:, j],
            m["swing_advance_fraction"],
        )
        tds[leg] = td[(td >= start) & (td <= end)]
    ref = tds["LF"]
    assert ref.size >= 5
    compared = 0
    for leg in m["legs"]:
        f_direct = 1.0 / float(np.median(np.diff(tds[leg])))
        assert m["stride_frequency_hz"][leg] == pytest.approx(f_direct, rel=0.05), leg
        if m["plv"][leg] < 0.8:
            continue  # not locked to LF: its mean phase is not a stride-by-stride lead
        leads = []
        for a, b in zip(ref[:-1], ref[1:], strict=True):
            inside = tds[leg][(tds[leg] >= a) & (tds[leg] < b)]
            if inside.size:
                leads.append(-(inside[0] - a) / (b - a))
        z = np.mean(np.exp(2j * np.pi * np.asarray(leads)))
        direct_deg = math.degrees(float(np.angle(z))) % 360.0
        measured = m["relative_phase_deg"][leg]
        assert _circular_diff_deg(measured, direct_deg) < 20.0, (leg, measured, direct_deg)
        compared += 1
    assert compared >= 2  # LF itself and at least one other leg


def test_walker_figures_have_a_panel_per_leg(quadruped) -> None:
    assert {p.stem for p in quadruped.figures} == {
        "fig_leg_angles",
        "fig_footfall",
        "fig_relative_phase",
        "fig_limit_cycles",
        "fig_time_series",
    }
    for path in quadruped.figures:
        assert path.stat().st_size > 10_000


def test_renamed_hexapod_is_a_walker_with_the_hexapod_metrics(tmp_path: Path) -> None:
    """The same robot under other leg names: every metric but the tripod ones is the
    hexapod's, keyed by the new names (six legs in role order: the hexapod templates)."""
    log = simulate_renamed_hexapod(tmp_path, 12.0)
    yaml_path = ROOT / "experiments" / "hexapod_tripod.yaml"
    simulate(resolve(load_experiment(yaml_path, ["duration_s=12"]), yaml_path), tmp_path / "h.mcap")
    walker = analyze_log(log, write=False).metrics
    hexapod = analyze_log(tmp_path / "h.mcap", write=False).metrics
    assert walker["kind"] == "walker" and hexapod["kind"] == "hexapod"
    assert walker["legs"] == [SIX_LEG_RENAME[leg] for leg in gait.LEGS]
    assert set(hexapod) - set(walker) == set(gait.TRIPOD_METRIC_KEYS)
    assert walker["gait_label"] == hexapod["gait_label"] == "tripod"
    new_name = {v: k for k, v in SIX_LEG_RENAME.items()}
    for key, value in walker.items():
        if key in ("kind", "log", "experiment", "legs"):
            continue
        if isinstance(value, dict) and set(value) == set(walker["legs"]):
            value = {new_name[leg]: v for leg, v in value.items()}
        assert value == hexapod[key], key
