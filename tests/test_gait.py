"""Gait metrics tested on synthetic legs with known answers (definitions: docs/metrics.md)."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest

from musclerun import gait
from musclerun.gait import LEGS, QUADRUPED_LEGS, QUADRUPED_TEMPLATES, TEMPLATES

FS_HZ = 100.0
MASS_KG = 0.6
BODY_LENGTH_M = 0.24
G = 9.81
SPEED_M_PER_S = 0.07


@dataclass
class Synthetic:
    """Consistent synthetic signals of legs walking a template gait (the hexapod by default)."""

    time_s: np.ndarray
    protraction_rad: np.ndarray
    lift_rad: np.ndarray
    contact_force_N: np.ndarray
    stance: np.ndarray
    body_position_m: np.ndarray
    body_quat_wxyz: np.ndarray
    force_N: np.ndarray
    velocity_m_per_s: np.ndarray
    legs: tuple[str, ...] = LEGS

    def metrics(self, **kwargs: Any) -> dict[str, Any]:
        """analyse_gait's metrics of these signals and legs; keyword arguments override or add."""
        kwargs.setdefault("legs", self.legs)
        return gait.analyse_gait(
            self.time_s,
            self.protraction_rad,
            self.lift_rad,
            kwargs.pop("contact_force_N", self.contact_force_N),
            self.body_position_m,
            self.body_quat_wxyz,
            self.force_N,
            self.velocity_m_per_s,
            MASS_KG,
            BODY_LENGTH_M,
            **kwargs,
        ).metrics


def _chatter_gaps(
    t: np.ndarray, td: np.ndarray, lo: np.ndarray, rng: np.random.Generator
) -> list[tuple[int, int, float]]:
    """(first sample, stop sample, lift rise as a fraction of the swing's) of the contact
    gaps of one leg's stances [td_k, lo_k): a landing bounce and end-of-stance chatter."""
    dt = t[1] - t[0]
    out = []
    for a, b in zip(td[:-1], lo[:-1], strict=True):
        i0, i1 = np.searchsorted(t, [a, b])
        n = i1 - i0
        if n < int(0.2 / dt):
            continue
        start = i0 + int(round(rng.uniform(0.01, 0.03) / dt))  # bounce
        out.append((start, start + int(round(rng.uniform(0.02, 0.04) / dt)), rng.uniform(0, 0.15)))
        k = i1 - int(round(0.1 / dt))  # chatter: short gaps, short contacts, up to the lift-off
        while k < i1 - 2:
            g = int(round(rng.uniform(0.01, 0.03) / dt))
            out.append((k, min(k + g, i1 - 1), rng.uniform(0, 0.3)))
            k += g + int(round(rng.uniform(0.01, 0.02) / dt))
    return [(a, b, r) for a, b, r in out if b > a]


def synthetic_gait(
    offsets_cycles: tuple[float, ...],
    duty: float,
    *,
    freq_hz: float = 1.5,
    duration_s: float = 20.0,
    period_jitter: float = 0.05,
    leg_jitter_s: float = 0.006,
    seed: int = 0,
    legs: tuple[str, ...] | None = None,
    chatter: bool = False,
) -> Synthetic:
    """Legs stepping a template: leg j touches down at cycle k - offset_j (it leads the first
    leg). One leg per offset; ``legs`` names them (default the hexapod's ``LEGS``, or
    ``QUADRUPED_LEGS`` for four offsets, else ``P1``, ``P2``, ...).

    Timing jitter: every stride period of the common rhythm is drawn independently
    (relative std ``period_jitter``), and every touchdown and lift-off of every leg is
    shifted independently (std ``leg_jitter_s``). Stance: foot down (lift ~0), loaded
    (force = body weight / legs in stance), protraction moving backward linearly from +A to
    -A. Swing: foot up (lift = L sin), unloaded, moving forward (-A cos). Sensor noise on all.

    ``chatter``: the contact as the hexapod's feet make it (measured on its logs): a landing
    bounce (the foot leaves the ground for 20-40 ms soon after touchdown, rising by up to
    15 % of its lift) and chatter at the end of stance (two or three gaps of 10-30 ms in the
    last 0.1 s, the foot rising by up to 30 %); neither moves the leg forward. ``stance``
    stays the constructed one.
    """
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, duration_s, 1.0 / FS_HZ)
    n_cycles = int(duration_s * freq_hz / 0.85) + 8  # enough even if every stride is short
    periods = np.clip(1 + period_jitter * rng.standard_normal(n_cycles), 0.85, 1.15) / freq_hz
    cycles = np.arange(n_cycles + 1) - 3.0
    cycle_time = np.concatenate(([0.0], np.cumsum(periods))) - 3.0 / freq_hz
    amp_p, amp_l = 0.35, 0.3
    n_legs = len(offsets_cycles)
    if legs is None:
        defaults = {6: LEGS, 4: QUADRUPED_LEGS}
        legs = defaults.get(n_legs, tuple(f"P{j + 1}" for j in range(n_legs)))
    assert len(legs) == n_legs
    prot = np.zeros((t.size, n_legs))
    lift = np.zeros((t.size, n_legs))
    stance = np.zeros((t.size, n_legs), dtype=bool)
    gaps: dict[int, list[tuple[int, int, float]]] = {}
    for j, o in enumerate(offsets_cycles):
        k = np.arange(-2, n_cycles - 5)
        td = np.interp(np.round(k - o, 12), cycles, cycle_time)
        lo = np.interp(np.round(k - o + duty, 12), cycles, cycle_time)
        td = td + leg_jitter_s * rng.standard_normal(td.size)
        lo = lo + leg_jitter_s * rng.standard_normal(lo.size)
        assert np.all(td[:-1] < lo[:-1]) and np.all(lo[:-1] < td[1:])
        i = np.searchsorted(td, t, side="right") - 1
        in_stance = t < lo[i]
        frac_st = (t - td[i]) / (lo[i] - td[i])
        frac_sw = (t - lo[i]) / (td[i + 1] - lo[i])
        stance[:, j] = in_stance
        prot[:, j] = np.where(
            in_stance, amp_p * (1 - 2 * frac_st), -amp_p * np.cos(np.pi * frac_sw)
        )
        lift[:, j] = np.where(in_stance, 0.0, amp_l * np.sin(np.pi * frac_sw))
        if chatter:
            gaps[j] = _chatter_gaps(t, td, lo, rng)
            for g0, g1, rise in gaps[j]:
                lift[g0:g1, j] += (
                    rise * amp_l * np.sin(np.pi * (np.arange(g0, g1) - g0 + 1) / (g1 - g0 + 1))
                )
    n_stance = stance.sum(axis=1, keepdims=True)
    load = np.where(stance, MASS_KG * G / np.maximum(n_stance, 1), 0.0)
    contact = np.abs(load + 0.008 * rng.standard_normal(load.shape))
    for j, leg_gaps in gaps.items():
        for g0, g1, _ in leg_gaps:
            contact[g0:g1, j] = 0.0
    prot += 0.01 * rng.standard_normal(prot.shape)
    lift += 0.003 * rng.standard_normal(lift.shape)
    pos = np.stack((SPEED_M_PER_S * t, np.zeros_like(t), np.full_like(t, 0.05)), axis=1)
    quat = np.tile([1.0, 0.0, 0.0, 0.0], (t.size, 1))
    # 24 muscles, each pulling 1 N while its length oscillates
    phase = 2 * np.pi * freq_hz * t[:, None] + np.linspace(0, 2 * np.pi, 24)[None, :]
    force = -np.ones((t.size, 24))
    velocity = 0.01 * np.cos(phase)
    return Synthetic(t, prot, lift, contact, stance, pos, quat, force, velocity, tuple(legs))


def circ_diff_deg(a: float, b: float) -> float:
    return abs((a - b + 180.0) % 360.0 - 180.0)


MIRROR_TETRAPOD = gait.mirror_offsets(TEMPLATES["tetrapod"])
IDEAL_R_TRI = {"tripod": 1.0, "tetrapod": 1.0 / math.sqrt(3.0), "wave": 0.0}


@pytest.fixture(scope="module")
def tripod() -> Synthetic:
    return synthetic_gait(TEMPLATES["tripod"], 0.5, seed=1)


@pytest.fixture(scope="module")
def tripod_metrics(tripod: Synthetic) -> dict:
    return tripod.metrics()


# ---------------------------------------------------------------------- templates, end to end


def test_tripod_template_gives_tripod_metrics(tripod_metrics: dict) -> None:
    m = tripod_metrics
    assert m["stance_source"] == "contacts"
    assert m["r_tri"] > 0.9
    assert m["r_a"] > 0.9 and m["r_b"] > 0.9
    assert circ_diff_deg(m["tripod_phase_deg"], 180.0) < 15.0
    assert m["tcs_mean"] > 0.8
    assert m["tcs_steps"] >= 2 * 18  # two tripods, 13.3 s window at 1.5 Hz: ~20 strides each
    assert m["tcs_qualifying_steps"] == m["tcs_steps"]
    assert m["gait_label"] == "tripod"
    assert m["template_distance_rad"] < math.radians(15.0)
    assert m["gait_class_fraction"]["tripod"] > 0.8
    for leg in LEGS:
        assert abs(m["duty_factor"][leg] - 0.5) < 0.05
        assert abs(m["stride_frequency_hz"][leg] - 1.5) < 0.1
        assert m["plv"][leg] > 0.9
    assert m["r_tri_analytic"] > 0.8


@pytest.mark.parametrize(
    ("name", "offsets", "duty"),
    [
        ("tripod", TEMPLATES["tripod"], 1 / 2),
        ("tetrapod", TEMPLATES["tetrapod"], 2 / 3),
        ("tetrapod", MIRROR_TETRAPOD, 2 / 3),
        ("wave", TEMPLATES["wave"], 5 / 6),
    ],
)
def test_template_label_duty_and_relative_phases(
    name: str, offsets: tuple[float, ...], duty: float
) -> None:
    # The ideal tetrapod's tripod-A swings abut exactly (L3 lifts off when L1 and R2 touch
    # down), so any independent per-leg jitter would create genuine triple overlaps
    # (t2 > 0). Its legs therefore get only the common stride-period jitter.
    leg_jitter = 0.0 if name == "tetrapod" else 0.006
    m = synthetic_gait(offsets, duty, leg_jitter_s=leg_jitter, seed=2).metrics()
    assert m["gait_label"] == name
    assert m["template_distance_rad"] < math.radians(15.0)
    for leg, o in zip(LEGS, offsets, strict=True):
        assert abs(m["duty_factor"][leg] - duty) < 0.05
        assert circ_diff_deg(m["relative_phase_deg"][leg], 360.0 * o) < 15.0
    # ideal R_tri: 1 (tripod), 1/sqrt(3) = 0.577 (tetrapod: |2 - 2 exp(2 pi i/3)| / 6), 0 (wave)
    assert m["r_tri"] == pytest.approx(IDEAL_R_TRI[name], abs=0.06)
    if name != "tripod":
        assert m["tcs_steps"] > 0
        assert m["tcs_qualifying_steps"] == 0
        assert m["tcs_mean"] == 0.0
    if name == "tetrapod":
        assert m["gait_class_fraction"]["tetrapod"] > 0.9


def test_tetrapod_with_leg_jitter_has_only_marginal_tripod_overlap() -> None:
    m = synthetic_gait(TEMPLATES["tetrapod"], 2 / 3, leg_jitter_s=0.006, seed=3).metrics()
    assert m["gait_label"] == "tetrapod"
    assert m["r_tri"] < 0.65
    assert m["tcs_mean"] < 0.05


def test_lift_fallback_gives_same_label_as_contacts(
    tripod: Synthetic, tripod_metrics: dict
) -> None:
    m = tripod.metrics(contact_force_N=None)
    assert m["stance_source"] == "lift"
    assert m["contact_threshold_N"] is None
    assert m["gait_label"] == tripod_metrics["gait_label"] == "tripod"
    assert m["r_tri"] > 0.9
    for leg in LEGS:
        assert abs(m["stride_frequency_hz"][leg] - 1.5) < 0.1
        # stance lasts until the foot rises above the Schmitt high level: biased upward
        assert 0.5 <= m["duty_factor"][leg] < 0.6


def test_one_leg_that_never_steps_leaves_the_phase_undefined(tripod: Synthetic) -> None:
    contact = tripod.contact_force_N.copy()
    contact[:, LEGS.index("R3")] = MASS_KG * G / 6  # R3 stays on the ground
    m = tripod.metrics(contact_force_N=contact)
    json.dumps(m, allow_nan=False)
    assert m["stride_frequency_hz"]["R3"] is None and m["relative_phase_deg"]["R3"] is None
    assert abs(m["stride_frequency_hz"]["L1"] - 1.5) < 0.1
    assert circ_diff_deg(m["relative_phase_deg"]["R2"], 0.0) < 15.0
    assert m["gait_label"] == "none" and m["r_tri"] == 0.0
    assert m["tcs_steps"] > 0  # tripod A is unaffected; B has no complete group


def test_tripod_order_of_ideal_templates() -> None:
    t = np.arange(0.0, 4.0, 0.01)
    for name, offsets in TEMPLATES.items():
        phase = 2 * np.pi * (1.5 * t[:, None] + np.array(offsets)[None, :])
        order = gait.tripod_order(phase)
        assert order.r_tri == pytest.approx(IDEAL_R_TRI[name], abs=1e-9)
        assert order.defined_fraction == 1.0
    order = gait.tripod_order(2 * np.pi * (1.5 * t[:, None] + np.array(TEMPLATES["tripod"])))
    assert order.r_a == pytest.approx(1.0) and order.r_b == pytest.approx(1.0)
    assert order.tripod_phase_rad == pytest.approx(np.pi)


def test_metrics_dict_is_plain_json(tripod_metrics: dict) -> None:
    text = json.dumps(tripod_metrics, allow_nan=False)
    assert json.loads(text) == tripod_metrics
    assert len(tripod_metrics["relative_phase_matrix_deg"]) == 6
    assert all(len(row) == 6 for row in tripod_metrics["plv_matrix"])


def test_default_window_is_last_two_thirds(tripod: Synthetic, tripod_metrics: dict) -> None:
    t_end = float(tripod.time_s[-1])
    start, end = tripod_metrics["window_s"]
    assert start == pytest.approx(t_end / 3.0, abs=0.011)
    assert end == pytest.approx(t_end)
    m = tripod.metrics(start_s=2.0, end_s=8.0)
    assert m["window_s"] == pytest.approx([2.0, 8.0])
    with pytest.raises(ValueError, match="end_s > start_s"):
        tripod.metrics(start_s=8.0, end_s=2.0)


def test_body_speed_and_work_in_synthetic_run(tripod_metrics: dict) -> None:
    m = tripod_metrics
    assert m["forward_speed_m_per_s"] == pytest.approx(SPEED_M_PER_S, rel=1e-6)
    assert m["forward_speed_body_lengths_per_s"] == pytest.approx(SPEED_M_PER_S / BODY_LENGTH_M)
    assert m["muscle_work_J"] > 0
    assert m["cost_of_transport"] == pytest.approx(
        m["muscle_work_J"] / (MASS_KG * G * m["forward_distance_m"])
    )


def test_analysis_arrays_have_documented_shapes(tripod: Synthetic) -> None:
    a = gait.analyse_gait(
        tripod.time_s,
        tripod.protraction_rad,
        tripod.lift_rad,
        tripod.contact_force_N,
        None,
        None,
        None,
        None,
        MASS_KG,
        BODY_LENGTH_M,
    )
    n = tripod.time_s.size
    assert a.stance.shape == a.phase_rad.shape == a.analytic_phase_rad.shape == (n, 6)
    assert a.r_tri_series.shape == a.window.shape == (n,)
    np.testing.assert_array_equal(a.stance, tripod.stance)  # noise never crosses threshold
    assert np.nanmin(a.r_tri_series[a.window]) > 0.8
    assert a.metrics["muscle_work_J"] is None and a.metrics["forward_speed_m_per_s"] is None


# ---------------------------------------------------------------------- standing robot


@pytest.mark.parametrize("with_contacts", [True, False])
def test_standing_robot_does_not_crash(with_contacts: bool) -> None:
    rng = np.random.default_rng(4)
    t = np.arange(0.0, 10.0, 0.01)
    n = t.size
    prot = 0.1 + 1e-4 * rng.standard_normal((n, 6))
    lift = np.full((n, 6), -0.05)
    contact = np.full((n, 6), MASS_KG * G / 6) if with_contacts else None
    pos = np.tile([0.0, 0.0, 0.05], (n, 1))
    quat = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
    force = np.full((n, 24), -0.5)
    vel = np.zeros((n, 24))
    m = gait.analyse_gait(t, prot, lift, contact, pos, quat, force, vel, MASS_KG, BODY_LENGTH_M)
    m = m.metrics
    json.dumps(m, allow_nan=False)
    assert m["gait_label"] == "none"
    assert m["template_distance_rad"] is None
    assert m["r_tri"] == 0.0
    assert m["tcs_steps"] == 0 and m["tcs_mean"] is None
    assert m["gait_class_fraction"]["grounded"] == 1.0
    assert all(m["stride_frequency_hz"][leg] is None for leg in LEGS)
    assert m["muscle_work_J"] == 0.0
    assert m["cost_of_transport"] is None
    assert m["forward_speed_m_per_s"] == pytest.approx(0.0)


# ---------------------------------------------------------------------- stance and events


def test_debouncing_removes_one_sample_glitches() -> None:
    force = np.zeros((100, 6))
    force[20:60] = 2.0
    force[40, 0] = 0.0  # one-sample loss of contact in stance
    force[80, 1] = 2.0  # one-sample contact spike in swing
    stance = gait.stance_from_contacts(force, threshold_N=0.05, min_phase_samples=3)
    expected = np.zeros(100, dtype=bool)
    expected[20:60] = True
    for j in range(6):
        np.testing.assert_array_equal(stance[:, j], expected)
    td, lo = gait.events(stance)
    assert [list(x) for x in td] == [[20]] * 6
    assert [list(x) for x in lo] == [[60]] * 6
    raw = gait.stance_from_contacts(force, threshold_N=0.05, min_phase_samples=1)
    assert len(gait.events(raw)[0][0]) == 2  # the glitch is real without debouncing


def test_debounce_leaves_no_short_run_and_keeps_long_runs() -> None:
    rng = np.random.default_rng(5)
    base = (np.arange(2000) // 50) % 2 == 0  # runs of 50 samples
    noisy = base ^ (rng.random(2000) < 0.03)
    out = gait.debounce(noisy, 4)
    change = np.flatnonzero(out[1:] != out[:-1]) + 1
    runs = np.diff(np.concatenate(([0], change, [out.size])))
    assert runs.min() >= 4
    assert np.mean(out == base) > 0.97
    np.testing.assert_array_equal(gait.debounce(out, 4), out)


def test_schmitt_trigger_holds_state_between_levels() -> None:
    lift = np.array([0.0, 0.05, 0.2, 0.08, 0.05, 0.01, 0.05, 0.2])[:, None]
    stance = gait.stance_from_lift(lift, low=0.03, high=0.1)[:, 0]
    assert stance.tolist() == [True, True, False, False, False, True, True, False]


def test_event_phase_is_linear_between_touchdowns() -> None:
    t = np.arange(0.0, 3.0, 0.01)
    phase = gait.event_phase(t, [np.array([0.5, 1.5, 2.5]), np.array([1.0])])
    assert np.isnan(phase[t < 0.5, 0]).all() and np.isnan(phase[t > 2.5 + 1e-9, 0]).all()
    assert phase[100, 0] == pytest.approx(np.pi)  # t = 1.0: half-way through stride 0
    assert phase[200, 0] == pytest.approx(3 * np.pi)
    assert np.isnan(phase[:, 1]).all()


def test_analytic_phase_recovers_offsets_and_trims_ends() -> None:
    rng = np.random.default_rng(8)
    t = np.arange(0.0, 10.0, 0.01)
    offsets = np.array(TEMPLATES["wave"])
    prot = 0.2 + 0.3 * np.cos(2 * np.pi * (1.5 * t[:, None] + offsets[None, :]))
    prot += 0.01 * rng.standard_normal(prot.shape)
    phase = gait.analytic_phase(t, prot, 1.5)
    trim = round(100 / 1.5)  # one stride period
    assert np.isnan(phase[:trim]).all() and np.isnan(phase[-trim:]).all()
    inner = phase[trim:-trim]
    assert np.isfinite(inner).all()
    lead = np.degrees(np.angle(np.mean(np.exp(1j * (inner - inner[:, :1])), axis=0))) % 360
    for measured, o in zip(lead, offsets, strict=True):
        assert circ_diff_deg(measured, 360.0 * o) < 3.0
    assert np.isnan(gait.analytic_phase(t, prot, math.nan)).all()


def test_tcs_of_hand_made_swings() -> None:
    """Tripod A swings [0, .4), [.1, .4), [0, .5) of each 1 s cycle: t2/t1 = .3/.5; B: 1."""
    t = np.round(np.arange(0.0, 6.0, 0.01), 10)
    phase = np.mod(t, 1.0)
    swing_intervals = {
        "L1": (0.0, 0.4),
        "R2": (0.1, 0.4),
        "L3": (0.0, 0.5),
        "R1": (0.5, 0.9),
        "L2": (0.5, 0.9),
        "R3": (0.5, 0.9),
    }
    stance = np.ones((t.size, 6), dtype=bool)
    for j, leg in enumerate(LEGS):
        a, b = swing_intervals[leg]
        stance[:, j] = ~((phase >= a - 1e-9) & (phase < b - 1e-9))
    res = gait.tripod_coordination_strength(t, stance)
    a_steps = res.values[res.values < 0.8]
    assert res.steps >= 9 and res.qualifying_steps == res.steps
    np.testing.assert_allclose(a_steps, 0.6, atol=1e-9)
    np.testing.assert_allclose(res.values[res.values >= 0.8], 1.0)
    # a window excludes swings that do not lie entirely inside it
    assert gait.tripod_coordination_strength(t, stance, 1.05, 2.95).steps == 3


def test_gait_classes_of_hand_made_patterns() -> None:
    rows = [
        [1, 1, 1, 1, 1, 1],  # grounded
        [0, 0, 0, 0, 0, 0],  # airborne
        [0, 1, 0, 1, 0, 1],  # tripod A (L1, L3, R2) swinging
        [1, 0, 1, 0, 1, 0],  # tripod B swinging
        [1, 0, 1, 0, 1, 1],  # L2, R1 swinging: tetrapod pair
        [0, 1, 1, 1, 0, 1],  # L1, R2 swinging: tetrapod pair
        [0, 0, 1, 1, 1, 1],  # L1, L2: other
        [0, 1, 0, 1, 1, 1],  # L1, L3: other
    ]
    frac = gait.gait_class_fractions(np.array(rows, dtype=bool))
    assert frac == {
        "tripod": 2 / 8,
        "tetrapod": 2 / 8,
        "grounded": 1 / 8,
        "airborne": 1 / 8,
        "other": 2 / 8,
    }


def test_templates_are_their_own_nearest_template() -> None:
    for name, offsets in TEMPLATES.items():
        label, distance, distances = gait.nearest_template(2 * np.pi * np.array(offsets))
        assert label == name and distance == pytest.approx(0.0, abs=1e-12)
        assert min(d for n, d in distances.items() if n != name) > 1.0
    # the wave and the tripod are mirror-symmetric; the tetrapod is not
    assert gait.mirror_offsets(TEMPLATES["wave"]) == pytest.approx(TEMPLATES["wave"])
    assert gait.mirror_offsets(TEMPLATES["tripod"]) == pytest.approx(TEMPLATES["tripod"])
    label, distance, distances = gait.nearest_template(
        2 * np.pi * np.array(MIRROR_TETRAPOD), mirror=False
    )
    # why mirroring is on by default: unmirrored, the mirrored tetrapod is as far from every
    # template as two templates are from each other, so it gets no label
    assert label == gait.UNCLASSIFIED
    assert distance >= gait.template_separation() - 1e-12
    label, _, _ = gait.nearest_template(np.array([0, 1, 2, np.nan, 0, 1]))
    assert label == "none"


# ---------------------------------------------------------------------- whole body


def test_forward_speed_along_rotated_heading() -> None:
    t = np.arange(0.0, 10.0, 0.01)
    heading = math.radians(30.0)
    speed = 0.12
    sway = 0.005 * np.sin(2 * np.pi * 1.5 * t)  # side-to-side sway of a walking torso
    along = speed * t
    pos = np.stack(
        (
            1.0 + along * math.cos(heading) - sway * math.sin(heading),
            -2.0 + along * math.sin(heading) + sway * math.cos(heading),
            np.full_like(t, 0.05),
        ),
        axis=1,
    )
    quat = np.tile([math.cos(heading / 2), 0.0, 0.0, math.sin(heading / 2)], (t.size, 1))
    motion = gait.body_motion(t, pos, quat)
    assert motion["forward_speed_m_per_s"] == pytest.approx(speed, rel=1e-3)
    assert motion["lateral_drift_m"] == pytest.approx(sway[-1] - sway[0], abs=1e-9)
    assert motion["heading_drift_deg_per_s"] == pytest.approx(0.0, abs=1e-9)
    # the robot's heading, not the world x axis, defines "forward"
    backward = gait.body_motion(t, pos, np.tile([0.0, 0.0, 0.0, 1.0], (t.size, 1)))
    assert backward["forward_speed_m_per_s"] < 0


def test_heading_drift_of_turning_torso() -> None:
    t = np.arange(0.0, 20.0, 0.01)
    rate_deg_per_s = -7.5  # turning right, past +-180 deg
    yaw = np.radians(170.0 + rate_deg_per_s * t)
    quat = np.stack((np.cos(yaw / 2), np.zeros_like(t), np.zeros_like(t), np.sin(yaw / 2)), axis=1)
    pos = np.zeros((t.size, 3))
    motion = gait.body_motion(t, pos, quat)
    assert motion["heading_drift_deg_per_s"] == pytest.approx(rate_deg_per_s, rel=1e-6)
    assert motion["heading_change_deg"] == pytest.approx(rate_deg_per_s * t[-1], rel=1e-6)


def test_muscle_work_sign_convention() -> None:
    t = np.linspace(0.0, 1.0, 101)
    pulling = -2.0 * np.ones(101)
    force = np.stack((pulling, pulling, np.zeros(101)), axis=1)
    velocity = np.stack(
        (
            -0.1 * np.ones(101),  # pulls while shortening: delivers 0.2 W
            +0.1 * np.ones(101),  # pulls while being stretched: absorbs, no positive work
            -0.1 * np.ones(101),  # slack: no force, no work
        ),
        axis=1,
    )
    assert gait.muscle_positive_work(t, force, velocity) == pytest.approx(0.2)
    assert gait.muscle_positive_work(t, force[:, 1:], velocity[:, 1:]) == 0.0
    assert gait.cost_of_transport(0.2, MASS_KG, 0.5) == pytest.approx(0.2 / (MASS_KG * G * 0.5))
    assert math.isnan(gait.cost_of_transport(0.2, MASS_KG, 0.0))


# ---------------------------------------------------------------------- single joint / leg


def test_oscillation_of_known_sinusoid() -> None:
    rng = np.random.default_rng(6)
    t = np.arange(0.0, 10.0, 0.01)
    x = 0.2 + 0.3 * np.sin(2 * np.pi * 1.7 * t) + 0.005 * rng.standard_normal(t.size)
    osc = gait.oscillation(x, t)
    assert osc.amplitude == pytest.approx(0.3, rel=0.03)
    assert osc.frequency_hz == pytest.approx(1.7, rel=0.01)
    assert osc.sustained and osc.amplitude_ratio == pytest.approx(1.0, abs=0.05)
    decaying = gait.oscillation(np.exp(-t / 2.0) * np.sin(2 * np.pi * 1.7 * t), t)
    assert not decaying.sustained and decaying.amplitude_ratio < 0.5
    flat = gait.oscillation(np.full(t.size, 0.4), t)
    assert flat.amplitude == 0.0 and math.isnan(flat.frequency_hz) and not flat.sustained


@pytest.mark.parametrize(("shift_deg", "lag_deg"), [(-90.0, 90.0), (90.0, -90.0), (180.0, 180.0)])
def test_relative_phase_sign_convention(shift_deg: float, lag_deg: float) -> None:
    """b = sin(w t + shift): shift -90 deg means b lags a by +90 deg."""
    t = np.arange(0.0, 8.0, 0.01)
    w = 2 * np.pi * 1.25
    a = 1.0 + np.sin(w * t)
    b = 0.3 * np.sin(w * t + math.radians(shift_deg))
    rel = gait.relative_phase(a, b, t)
    assert circ_diff_deg(rel.lag_deg, lag_deg) < 2.0
    assert -180.0 < rel.lag_deg <= 180.0
    assert rel.plv > 0.99
    banded = gait.relative_phase(a, b, t, freq_hz=1.25)
    assert circ_diff_deg(banded.lag_deg, lag_deg) < 2.0


def test_relative_phase_of_flat_signal_is_undefined() -> None:
    t = np.arange(0.0, 4.0, 0.01)
    rel = gait.relative_phase(np.sin(t), np.zeros_like(t), t)
    assert math.isnan(rel.lag_deg) and math.isnan(rel.plv)


# ---------------------------------------------------------------------- what is not measured


def test_template_separation_sets_the_label_radius() -> None:
    """The nearest two templates are (pi/6) sqrt(11/3) rad apart; a label needs half that.

    Tripod - tetrapod residuals are (0, 1/6, 1/3, -1/6, 0, 1/6) cycles; the best common
    shift is their mean 1/12, which leaves (-1, 1, 3, -3, -1, 1)/12 with a mean square of
    22/864 cycles^2: d = 2 pi sqrt(22/864) = (pi/6) sqrt(11/3) = 1.003 rad."""
    sep = gait.template_separation()
    assert sep == pytest.approx(math.pi / 6 * math.sqrt(11 / 3), rel=1e-12)
    assert gait.label_max_distance() == pytest.approx(0.5 * sep)
    tripod = 2 * np.pi * np.array(TEMPLATES["tripod"])
    spread = np.array([0, 1, -1, 1, -1, 1])
    # five legs 40 deg off the tripod: after the best common shift (the mean, 6.7 deg) the
    # RMS difference is 35.9 deg (0.63 rad): nearest the tripod, but no tripod
    label, distance, distances = gait.nearest_template(tripod + np.radians(40.0) * spread)
    assert min(distances, key=distances.get) == "tripod"
    shifted = np.radians(40.0) * (spread - spread.mean())
    assert label == gait.UNCLASSIFIED
    assert distance == pytest.approx(np.sqrt(np.mean(shifted**2)), rel=1e-12)
    # a common phase shift of every leg is no departure from the pattern
    same, d_same, _ = gait.nearest_template(gait.wrap(tripod + 0.7))
    assert same == "tripod" and d_same == pytest.approx(0.0, abs=1e-12)
    # five legs 25 deg off (0.39 rad after the shift) still are a tripod
    assert gait.nearest_template(tripod + np.radians(25.0) * spread)[0] == "tripod"


def test_unclassified_gait_in_the_metrics() -> None:
    """Legs stepping at random phases: the nearest template is reported, the label is not."""
    rng = np.random.default_rng(11)
    offsets = (0.0, *rng.random(5))
    m = synthetic_gait(tuple(offsets), 0.5, seed=4).metrics()
    assert m["template_distance_rad"] > m["template_label_max_distance_rad"]
    assert m["gait_label"] == gait.UNCLASSIFIED
    assert m["nearest_template"] in TEMPLATES


def test_contact_gaps_shorter_than_a_swing_stay_in_the_stance() -> None:
    """A landing bounce and end-of-stance chatter are inside one stance."""
    raw = np.zeros(300, dtype=bool)
    raw[20:26] = True  # landing: contact, bounce off for 6 samples, then down
    raw[32:60] = True
    raw[62:63] = raw[65:66] = raw[69:70] = True  # chatter: short contacts, short gaps
    raw[150:151] = True  # one isolated touch in the middle of the swing
    raw[220:280] = True  # next stance
    stance = gait.contact_stance(raw, min_gap_samples=20, min_phase_samples=3)
    expected = np.zeros(300, dtype=bool)
    expected[20:70] = True
    expected[220:280] = True
    np.testing.assert_array_equal(stance, expected)
    # the symmetric debounce ends the stance at the first gap of the chatter
    debounced = gait.stance_from_contacts(raw[:, None].astype(float), 0.5, 3)[:, 0]
    assert debounced[40] and not debounced[60:70].any()
    both = gait.stance_from_contacts(raw[:, None].astype(float), 0.5, 3, min_gap_samples=20)
    np.testing.assert_array_equal(both[:, 0], expected)


def test_still_signal_has_no_frequency() -> None:
    """Numerical noise of a still joint has crossings, but no oscillation frequency."""
    rng = np.random.default_rng(12)
    t = np.arange(0.0, 10.0, 0.01)
    still = 0.3 + 1e-14 * rng.standard_normal(t.size)
    assert math.isfinite(gait.oscillation(still, t).frequency_hz)  # noise crossings
    osc = gait.oscillation(still, t, min_amplitude=math.radians(1.0))
    assert math.isnan(osc.frequency_hz) and math.isnan(osc.amplitude_ratio)
    moving = gait.oscillation(0.3 + 0.1 * np.sin(2 * np.pi * t), t, min_amplitude=0.01)
    assert moving.frequency_hz == pytest.approx(1.0, rel=0.01)


def test_cost_of_transport_needs_travel() -> None:
    assert gait.cost_of_transport(1.0, 1.0, 0.3, min_distance_m=0.24) == pytest.approx(
        1.0 / (9.81 * 0.3)
    )
    assert math.isnan(gait.cost_of_transport(1.0, 1.0, 0.2, min_distance_m=0.24))
    assert math.isnan(gait.cost_of_transport(1.0, 1.0, -0.2, min_distance_m=0.24))


def test_short_window_warns_and_is_flagged(tripod: Synthetic, tripod_metrics: dict) -> None:
    assert tripod_metrics["stride_metrics_reliable"] is True
    assert tripod_metrics["stride_metrics_notes"] == []
    with pytest.warns(gait.GaitReliabilityWarning, match="stride periods"):
        m = tripod.metrics(start_s=10.0, end_s=11.5)  # 1.5 s at 1.5 Hz: 2.25 strides
    assert m["stride_metrics_reliable"] is False
    assert m["window_strides"] == pytest.approx(2.25, rel=0.05)
    assert len(m["stride_metrics_notes"]) == 1


def test_low_sampling_rate_warns(tripod: Synthetic) -> None:
    """At 10 Hz a 1.5 Hz stride has 6.7 samples (< 15)."""
    k = slice(None, None, 10)
    with pytest.warns(gait.GaitReliabilityWarning, match="samples per stride"):
        m = gait.analyse_gait(
            tripod.time_s[k],
            tripod.protraction_rad[k],
            tripod.lift_rad[k],
            tripod.contact_force_N[k],
            tripod.body_position_m[k],
            tripod.body_quat_wxyz[k],
            tripod.force_N[k],
            tripod.velocity_m_per_s[k],
            MASS_KG,
            BODY_LENGTH_M,
        ).metrics
    assert m["stride_metrics_reliable"] is False
    assert m["samples_per_stride"] == pytest.approx(100.0 / 15.0, rel=0.05)


@pytest.mark.parametrize(("stance_samples", "period_samples"), [(60, 100), (50, 100), (83, 120)])
def test_duty_factor_and_stride_period_are_exact(stance_samples: int, period_samples: int) -> None:
    """A stance pattern of exactly k of every n samples: duty k/n, period n samples."""
    dt = 0.01
    n = 8 * period_samples
    stance = (np.arange(n) % period_samples) < stance_samples
    strides = gait.leg_strides(np.arange(n) * dt, stance)
    np.testing.assert_allclose(strides.duty_factors, stance_samples / period_samples, rtol=1e-15)
    np.testing.assert_allclose(strides.periods_s, period_samples * dt, rtol=1e-12)
    assert strides.frequency_hz == pytest.approx(1.0 / (period_samples * dt), rel=1e-12)


# ---------------------------------------------------------------------- other leg counts

# duty factors of the synthetic quadruped gaits (Hildebrand: walks > 0.5, running gaits <= 0.5)
QUADRUPED_DUTY = {"walk": 0.75, "trot": 0.5, "pace": 0.5, "bound": 0.4, "pronk": 0.4}
# far from every quadruped template (1.18 rad, the farthest pattern on a 1/8-cycle grid, vs
# the 0.39 rad label radius): fore legs in phase, hind legs leading by 1/8 and 5/8 of a cycle
FAR_FROM_QUADRUPED_TEMPLATES = (0.0, 0.0, 1 / 8, 5 / 8)


def test_quadruped_templates_are_hildebrand_gaits_and_their_own_nearest() -> None:
    tset = gait.TEMPLATE_SETS[4]
    assert tset.roles == QUADRUPED_LEGS == ("LF", "RF", "LH", "RH")
    assert set(QUADRUPED_TEMPLATES) == {"walk", "trot", "pace", "bound", "pronk"}
    # footfall timing (fraction of the stride after LF's touchdown) = -lead: the walk is the
    # lateral sequence LH, LF, RH, RF at quarter cycles (Hildebrand: LF 0, RF 1/2, LH 3/4,
    # RH 1/4); the trot pairs the diagonals, the pace the lateral legs, the bound fore and hind
    timing = {
        name: {leg: -o % 1.0 for leg, o in zip(QUADRUPED_LEGS, offsets, strict=True)}
        for name, offsets in QUADRUPED_TEMPLATES.items()
    }
    assert timing["walk"] == pytest.approx({"LF": 0.0, "RF": 0.5, "LH": 0.75, "RH": 0.25})
    walk = timing["walk"]
    sequence = [walk[leg] for leg in ("LH", "LF", "RH", "RF")]
    assert np.mod(np.diff(sequence), 1.0) == pytest.approx([0.25, 0.25, 0.25])
    assert timing["trot"] == pytest.approx({"LF": 0.0, "RF": 0.5, "LH": 0.5, "RH": 0.0})
    assert timing["pace"] == pytest.approx({"LF": 0.0, "RF": 0.5, "LH": 0.0, "RH": 0.5})
    assert timing["bound"] == pytest.approx({"LF": 0.0, "RF": 0.0, "LH": 0.5, "RH": 0.5})
    assert timing["pronk"] == pytest.approx({leg: 0.0 for leg in QUADRUPED_LEGS})
    for name, offsets in QUADRUPED_TEMPLATES.items():
        label, distance, distances = gait.nearest_template(
            2 * np.pi * np.array(offsets), templates=tset
        )
        assert label == name and distance == pytest.approx(0.0, abs=1e-12)
        assert set(distances) == set(QUADRUPED_TEMPLATES)
        assert gait.mirror_offsets(offsets, tset) == pytest.approx(offsets)
    # the walk and the trot (and the walk and the pace) are the nearest: a quarter cycle on
    # two of four legs, pi/4 RMS after the best shift
    assert gait.template_separation(templates=tset) == pytest.approx(math.pi / 4)
    assert gait.label_max_distance(templates=tset) == pytest.approx(math.pi / 8)
    # the hexapod's radius is unchanged
    assert gait.label_max_distance() == pytest.approx(0.5 * 1.0026, abs=1e-3)


@pytest.mark.parametrize("name", sorted(QUADRUPED_TEMPLATES))
def test_synthetic_quadruped_gaits_are_labelled(name: str) -> None:
    offsets = QUADRUPED_TEMPLATES[name]
    syn = synthetic_gait(offsets, QUADRUPED_DUTY[name], seed=3)
    m = syn.metrics()
    assert m["legs"] == list(QUADRUPED_LEGS)
    assert m["gait_label"] == name and m["nearest_template"] == name
    assert m["template_distance_rad"] < 0.15
    assert set(m["template_distances_rad"]) == set(QUADRUPED_TEMPLATES)
    assert m["template_label_max_distance_rad"] == pytest.approx(math.pi / 8)
    for leg, o in zip(QUADRUPED_LEGS, offsets, strict=True):
        assert circ_diff_deg(m["relative_phase_deg"][leg], 360.0 * o) < 10.0, leg
        assert m["duty_factor"][leg] == pytest.approx(QUADRUPED_DUTY[name], abs=0.04), leg
        assert m["stride_frequency_hz"][leg] == pytest.approx(1.5, rel=0.05), leg
        assert m["plv"][leg] > 0.9
    if name == "walk":  # the touchdowns follow each other LH, LF, RH, RF
        t = syn.time_s
        td = {
            leg: t[np.flatnonzero(~syn.stance[:-1, j] & syn.stance[1:, j]) + 1]
            for j, leg in enumerate(QUADRUPED_LEGS)
        }
        period = 1.0 / 1.5
        for leg, after_lf in (("RF", 0.5), ("LH", 0.75), ("RH", 0.25)):
            later = [td[leg][td[leg] > t0][0] - t0 for t0 in td["LF"][5:-5]]
            assert float(np.median(later)) / period == pytest.approx(after_lf, abs=0.06), leg
    assert np.array(m["plv_matrix"]).shape == (4, 4)
    assert np.array(m["relative_phase_matrix_deg"]).shape == (4, 4)
    # 5 % of the body weight per leg: four legs
    assert m["contact_threshold_N"] == pytest.approx(0.05 * MASS_KG * G / 4)
    assert not set(gait.TRIPOD_METRIC_KEYS) & set(m)
    assert m["forward_speed_m_per_s"] == pytest.approx(SPEED_M_PER_S, rel=0.01)
    assert m["cost_of_transport"] is not None
    json.dumps(m, allow_nan=False)


def test_quadruped_far_from_every_template_is_unclassified() -> None:
    tset = gait.TEMPLATE_SETS[4]
    far = 2 * np.pi * np.array(FAR_FROM_QUADRUPED_TEMPLATES)
    _, distance, _ = gait.nearest_template(far, templates=tset)
    assert distance == pytest.approx(3 * math.pi / 8)
    assert distance > 2 * gait.label_max_distance(templates=tset)
    m = synthetic_gait(FAR_FROM_QUADRUPED_TEMPLATES, 0.5, seed=4).metrics()
    assert m["gait_label"] == gait.UNCLASSIFIED
    assert m["nearest_template"] in QUADRUPED_TEMPLATES
    assert m["template_distance_rad"] > m["template_label_max_distance_rad"]


def test_leg_counts_without_templates_are_unclassified_or_none() -> None:
    offsets = (0.0, 1 / 3, 2 / 3)
    syn = synthetic_gait(offsets, 0.6, seed=5)
    m = syn.metrics()
    assert m["legs"] == ["P1", "P2", "P3"]
    assert m["gait_label"] == gait.UNCLASSIFIED
    assert m["nearest_template"] is None and m["template_distance_rad"] is None
    assert m["template_distances_rad"] == {}
    assert m["template_label_max_distance_rad"] is None
    for leg, o in zip(m["legs"], offsets, strict=True):
        assert circ_diff_deg(m["relative_phase_deg"][leg], 360.0 * o) < 10.0, leg
    assert not set(gait.TRIPOD_METRIC_KEYS) & set(m)
    # one leg that never steps: no phase, label "none"
    force = syn.contact_force_N.copy()
    force[:, 2] = 1.0
    m = syn.metrics(contact_force_N=force)
    assert m["gait_label"] == "none" and m["relative_phase_deg"]["P3"] is None


def test_tripod_metrics_need_the_hexapod_legs_in_order(tripod: Synthetic) -> None:
    m = tripod.metrics()
    assert set(gait.TRIPOD_METRIC_KEYS) <= set(m)
    renamed = tripod.metrics(legs=("A1", "A2", "A3", "B1", "B2", "B3"))
    assert not set(gait.TRIPOD_METRIC_KEYS) & set(renamed)
    # six legs in role order: the hexapod templates still apply
    assert renamed["gait_label"] == "tripod"
    assert renamed["relative_phase_deg"]["B1"] == pytest.approx(m["relative_phase_deg"]["R1"])
    with pytest.raises(ValueError, match="distinct"):
        tripod.metrics(legs=("L1", "L1", "L3", "R1", "R2", "R3"))
    with pytest.raises(ValueError, match="shape"):
        tripod.metrics(legs=QUADRUPED_LEGS)


@pytest.mark.parametrize("duty", [0.5, 0.6, 0.7, 0.8, 0.9])
@pytest.mark.parametrize("name", ["tripod", "tetrapod", "wave"])
def test_any_duty_factor_with_chatter_and_bounces(name: str, duty: float) -> None:
    """Stance and swing by the leg's motion, not the gap's duration: template gaits at duty
    factors 0.5-0.9 with landing bounces and end-of-stance chatter are labelled and measured
    right (duty factor within 0.03, phases within 5 deg), the swings at duty 0.9 lasting
    0.1 s, shorter than the chatter's span."""
    offsets = TEMPLATES[name]
    syn = synthetic_gait(
        offsets, duty, freq_hz=1.0, duration_s=30.0, leg_jitter_s=0.0, seed=5, chatter=True
    )
    raw = syn.contact_force_N > 0.05 * MASS_KG * G / 6
    assert np.count_nonzero(raw[:-1] & ~raw[1:]) > 4 * np.count_nonzero(
        syn.stance[:-1] & ~syn.stance[1:]
    )  # many more contact gaps than swings
    m = syn.metrics()
    assert m["gait_label"] == name and m["gait_label_reason"] is None
    assert m["stride_metrics_reliable"] is True
    for leg, o in zip(LEGS, offsets, strict=True):
        assert m["duty_factor"][leg] == pytest.approx(duty, abs=0.03)
        assert circ_diff_deg(m["relative_phase_deg"][leg], 360.0 * o) < 5.0
        assert m["stride_frequency_hz"][leg] == pytest.approx(1.0, rel=0.05)


def test_wave_is_recognised_at_its_own_duty_factor() -> None:
    syn = synthetic_gait(TEMPLATES["wave"], 5 / 6, freq_hz=1.2, seed=6, chatter=True)
    m = syn.metrics()
    assert m["gait_label"] == "wave"
    for leg in LEGS:
        assert m["duty_factor"][leg] == pytest.approx(5 / 6, abs=0.03)


def _spliced(base: Synthetic, other: Synthetic, legs: tuple[str, ...]) -> Synthetic:
    """``base`` with the leg signals of ``legs`` taken from ``other`` (same time base)."""
    cols = [base.legs.index(leg) for leg in legs]
    out = {}
    for name in ("protraction_rad", "lift_rad", "contact_force_N", "stance"):
        arr = getattr(base, name).copy()
        arr[:, cols] = getattr(other, name)[:, cols]
        out[name] = arr
    return Synthetic(
        base.time_s,
        out["protraction_rad"],
        out["lift_rad"],
        out["contact_force_N"],
        out["stance"],
        base.body_position_m,
        base.body_quat_wxyz,
        base.force_N,
        base.velocity_m_per_s,
        base.legs,
    )


def test_dragging_hind_legs_get_no_label() -> None:
    """A quadruped trotting in front while its hind legs step at a quarter of the rate (as
    a quadruped without inter-leg coupling does) is not a trot."""
    trot = QUADRUPED_TEMPLATES["trot"]
    fore = synthetic_gait(trot, 0.5, freq_hz=1.0, duration_s=40.0, seed=7)
    hind = synthetic_gait(trot, 0.85, freq_hz=0.25, duration_s=40.0, seed=8)
    with pytest.warns(gait.GaitReliabilityWarning, match="do not step together"):
        m = _spliced(fore, hind, ("LH", "RH")).metrics()
    assert m["nearest_template"] is not None
    assert m["gait_label"] == gait.UNCLASSIFIED
    reason = m["gait_label_reason"]
    assert "legs LH, RH stride at" in reason and "against" in reason
    assert m["stride_metrics_reliable"] is False
    # the label needs the legs locked, the fore legs alone are
    assert m["plv_matrix"][0][1] > 0.95


def test_a_leg_that_drifts_is_not_phase_locked() -> None:
    """One leg stepping 4 % faster than the others drifts through every phase over the window:
    the stride frequencies agree within 10 %, but the leg is not phase-locked."""
    tripod = synthetic_gait(TEMPLATES["tripod"], 0.5, freq_hz=1.0, duration_s=45.0, seed=9)
    fast = synthetic_gait(TEMPLATES["tripod"], 0.5, freq_hz=1.04, duration_s=45.0, seed=10)
    with pytest.warns(gait.GaitReliabilityWarning, match="do not step together"):
        m = _spliced(tripod, fast, ("R3",)).metrics()
    assert m["gait_label"] == gait.UNCLASSIFIED
    assert m["gait_label_reason"].startswith("leg R3 is not phase-locked (PLV 0.")
    assert m["phase_locking"]["R3"] < gait.GaitSettings.min_phase_locking
    assert all(m["phase_locking"][leg] > 0.9 for leg in LEGS if leg != "R3")
    assert m["stride_metrics_reliable"] is False


def test_coordination_thresholds() -> None:
    """coordination(): the PLV and frequency rules, leg by leg, with their reasons."""
    legs = ("A", "B", "C")
    plv = np.array([[1.0, 0.9, 0.5], [0.9, 1.0, 0.5], [0.5, 0.5, 1.0]])
    c = gait.coordination(legs, plv, [1.0, 1.0, 1.0])
    np.testing.assert_allclose(c.phase_locking, [0.7, 0.7, 0.5])  # medians of the others
    assert not c.coordinated and c.reasons == [
        "legs A, B, C are not phase-locked (PLV 0.70, 0.70, 0.50)"
    ]
    c = gait.coordination(legs, np.ones((3, 3)), [1.0, 1.04, 1.2])
    assert c.reasons == ["leg C strides at 1.20 Hz against 1.02 Hz"]
    np.testing.assert_allclose(c.frequency_ratio, np.array([1.0, 1.04, 1.2]) / 1.02)
    # two groups of two: the faster one is the common frequency, the slow legs are named
    c = gait.coordination("ABCD", np.ones((4, 4)), [0.25, 1.0, 0.26, 1.01])
    assert c.reasons == ["legs A, C stride at 0.25, 0.26 Hz against 1.00 Hz"]
    c = gait.coordination(legs, np.ones((3, 3)), [1.0, math.nan, 1.0])
    assert c.reasons == ["leg B does not step"]
    assert gait.coordination(legs, np.ones((3, 3)), [math.nan] * 3).reasons == ["no leg steps"]
    assert gait.coordination(legs, np.ones((3, 3)), [1.0, 1.0, 1.0]).coordinated


def test_the_tetrapod_template_is_the_literature_one() -> None:
    """Without mirror images, the tetrapod of the metrics' definition (L1 L2 L3 R1 R2 R3 at
    0, 1/3, 2/3, 2/3, 0, 1/3 cycles: the pairs (L1, R2), (L2, R3), (L3, R1) swing together)
    is labelled tetrapod, and its mirror image, the pairs (L2, R1), (L3, R2), (L1, R3), is
    not: the template's direction matters once mirroring is off."""
    literature = (0.0, 1 / 3, 2 / 3, 2 / 3, 0.0, 1 / 3)
    no_mirror = gait.GaitSettings(mirror_templates=False)
    m = synthetic_gait(literature, 2 / 3, leg_jitter_s=0.0, seed=2).metrics(settings=no_mirror)
    assert m["gait_label"] == "tetrapod"
    mirrored = synthetic_gait(gait.mirror_offsets(literature), 2 / 3, leg_jitter_s=0.0, seed=2)
    assert mirrored.metrics(settings=no_mirror)["gait_label"] != "tetrapod"
