"""musclerun.analysis on real logs of the three experiments (and on broken files)."""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from contact_events import touchdowns_from_contacts

from musclerun import gait
from musclerun.analysis import (
    METRIC_DIGITS,
    METRIC_KEYS,
    AnalysisError,
    analyze_log,
    antagonist_pairs,
    format_table,
    loop_direction,
)
from musclerun.config import load_experiment
from musclerun.errors import LogFormatError
from musclerun.expand import resolve
from musclerun.record import LogRecoveryWarning, LogWriter, StreamSpec, read_log
from musclerun.simulate import simulate

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"

# Relative phases from the event phase vs. from touchdowns found directly in the contact
# forces: both time the same events, so they agree to a few degrees on a clean gait; 20 deg
# leaves room for the sample-wise vs. step-wise averaging.
PHASE_TOLERANCE_DEG = 20.0


def _simulate(tmp_path_factory: pytest.TempPathFactory, name: str, sets: list[str]) -> Path:
    yaml = EXPERIMENTS / f"{name}.yaml"
    out = tmp_path_factory.mktemp(name) / f"{name}.mcap"
    simulate(resolve(load_experiment(yaml, sets), yaml), out)
    return out


@pytest.fixture(scope="module")
def hexapod_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _simulate(tmp_path_factory, "hexapod_tripod", ["duration_s=30"])


@pytest.fixture(scope="module")
def joint_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _simulate(tmp_path_factory, "single_joint", ["duration_s=15"])


@pytest.fixture(scope="module")
def leg_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _simulate(tmp_path_factory, "single_leg", ["duration_s=15"])


@pytest.fixture(scope="module")
def hexapod(hexapod_log: Path, tmp_path_factory: pytest.TempPathFactory) -> dict:
    out = tmp_path_factory.mktemp("hexapod_analysis")
    result = analyze_log(hexapod_log, out, figures=False)
    assert result.kind == "hexapod"
    return result.metrics


def _circular_diff_deg(a: float, b: float) -> float:
    return abs((a - b + 180.0) % 360.0 - 180.0)


def test_hexapod_phases_agree_with_touchdowns_from_contact_forces(hexapod_log, hexapod) -> None:
    """The event-phase relative phases and stride frequencies match a step-by-step count.

    Independent computation: touchdowns straight from the raw contact forces (no debounce,
    no phase interpolation); for every L1 stride [t_k, t_k+1) the first touchdown t_j of leg
    j in it gives the phase lead of j over L1 as -(t_j - t_k) / (t_k+1 - t_k) cycles.
    """
    log = read_log(hexapod_log, ["/contacts"])
    contacts = log.stream("/contacts")
    t = contacts.time_s
    force = contacts.fields["normal_force"][:, [contacts.names.index(g) for g in gait.LEGS]]
    start, end = hexapod["window_s"]
    tds = [
        touchdowns_from_contacts(t, force[:, j], hexapod["contact_threshold_N"], 0.2)
        for j in range(6)
    ]
    tds = [td[(td >= start) & (td <= end)] for td in tds]
    ref = tds[0]
    assert ref.size >= 10  # ~0.8 Hz over 20 s
    for j, leg in enumerate(gait.LEGS):
        f_direct = 1.0 / float(np.median(np.diff(tds[j])))
        assert hexapod["stride_frequency_hz"][leg] == pytest.approx(f_direct, rel=0.05), leg
        leads = []
        for a, b in zip(ref[:-1], ref[1:], strict=True):
            inside = tds[j][(tds[j] >= a) & (tds[j] < b)]
            if inside.size:
                leads.append(-(inside[0] - a) / (b - a))
        assert len(leads) >= 0.8 * (ref.size - 1), leg
        z = np.mean(np.exp(2j * np.pi * np.asarray(leads)))
        direct_deg = math.degrees(float(np.angle(z))) % 360.0
        measured = hexapod["relative_phase_deg"][leg]
        assert _circular_diff_deg(measured, direct_deg) < PHASE_TOLERANCE_DEG, (
            leg,
            measured,
            direct_deg,
        )


def test_hexapod_walks_a_tripod(hexapod) -> None:
    """The paper's result, as the analysis reports it."""
    assert hexapod["gait_label"] == "tripod"
    assert hexapod["r_tri"] > 0.8
    assert _circular_diff_deg(hexapod["tripod_phase_deg"], 180.0) < 30.0
    assert hexapod["forward_speed_m_per_s"] > 0.0
    assert hexapod["cost_of_transport"] > 0.0
    assert hexapod["gait_label_reason"] is None
    assert min(hexapod["phase_locking"].values()) > 0.95  # every leg locked to the others
    assert hexapod["stride_metrics_reliable"] is True


def test_metrics_json_has_the_listed_keys(hexapod_log, joint_log, leg_log, tmp_path) -> None:
    for kind, log in (("hexapod", hexapod_log), ("joint", joint_log), ("leg", leg_log)):
        result = analyze_log(log, tmp_path / kind, figures=False)
        assert result.kind == kind
        assert result.metrics_path == tmp_path / kind / "metrics.json"
        on_disk = json.loads(result.metrics_path.read_text())
        assert on_disk == result.metrics
        assert set(on_disk) == set(METRIC_KEYS[kind]), kind
        assert on_disk["kind"] == kind and on_disk["complete"] is True
        assert on_disk["log"] == str(log)
        assert on_disk["experiment"] == log.stem
        assert on_disk["run_status"] == "completed"
        # default window: the last two thirds of the run
        t_end = on_disk["duration_s"]
        assert on_disk["window_s"][0] == pytest.approx(t_end / 3, abs=0.011)
        assert on_disk["window_s"][1] == pytest.approx(t_end)
        table = format_table(on_disk, kind)
        assert log.stem in table


def test_hexapod_table_shows_the_headline_numbers(hexapod) -> None:
    table = format_table(hexapod, "hexapod")
    for text in ("R_tri", "R_A", "R_B", "tripod phase", "TCS", "tripod", "BL/s", "m/s"):
        assert text in table
    assert f"{hexapod['r_tri']:.3f}" in table
    for leg in gait.LEGS:
        assert re.search(rf"^{leg}\s+\d", table, re.M), leg
    assert "cost of transport" in table and "heading drift" in table


def test_window_override_and_default_out_dir(joint_log) -> None:
    result = analyze_log(joint_log, None, start_s=2.0, end_s=8.0, figures=False)
    assert result.out_dir == joint_log.parent / f"{joint_log.stem}_analysis"
    assert (result.out_dir / "metrics.json").is_file()
    assert result.metrics["window_s"] == pytest.approx([2.0, 8.0])
    with pytest.raises(AnalysisError, match="--to > --from"):
        analyze_log(joint_log, None, start_s=8.0, end_s=2.0, figures=False)
    with pytest.raises(AnalysisError, match="holds 0 sample"):
        analyze_log(joint_log, None, start_s=100.0, end_s=200.0, figures=False)


def test_single_joint_antagonists_in_anti_phase(joint_log, tmp_path) -> None:
    m = analyze_log(joint_log, tmp_path, figures=False).metrics
    assert m["antagonist_pairs"] == [["flexor", "extensor"]]
    lag = m["antagonist_lag_deg"]["flexor/extensor"]
    assert abs(abs(lag) - 180.0) < 30.0
    assert m["antagonist_plv"]["flexor/extensor"] > 0.9
    assert m["antagonist_anti_phase_error_deg"]["flexor/extensor"] == pytest.approx(
        180.0 - abs(lag), abs=1e-6
    )  # lag has METRIC_DIGITS significant digits: 1e-7 deg at 180 deg
    assert m["muscle_force_max_N"] <= 0.0  # pull-only
    assert m["muscle_force_min_N"] < -1.0  # and they do pull
    assert m["joint_sustained"]["hinge"] is True
    # independent: amplitude and frequency straight from the joint angle
    log = read_log(joint_log, ["/joints"])
    j = log.stream("/joints")
    w = (j.time_s >= m["window_s"][0]) & (j.time_s <= m["window_s"][1])
    q = np.degrees(j.fields["position"][w, 0])
    assert m["joint_amplitude_deg"]["hinge"] == pytest.approx(np.ptp(q) / 2, rel=0.05)
    spectrum = np.abs(np.fft.rfft(q - q.mean(), n=1 << 16))
    f_peak = np.fft.rfftfreq(1 << 16, d=0.01)[np.argmax(spectrum)]
    assert m["joint_frequency_hz"]["hinge"] == pytest.approx(f_peak, rel=0.05)


def _signed_area(x: np.ndarray, y: np.ndarray) -> float:
    """Shoelace area of the closed path (x, y): negative = clockwise."""
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def test_single_leg_loop_direction(leg_log, tmp_path) -> None:
    """The walking circle: the foot goes up, forward, down, back; swing lags lift by ~90 deg.

    In the (swing, lift) plane up-forward-down-back runs clockwise, which the signed area of
    the path checks independently of any phase estimate.
    """
    m = analyze_log(leg_log, tmp_path, figures=False).metrics
    assert m["legs"] == ["leg"]
    lag = m["lift_swing_lag_deg"]["leg"]
    assert 90.0 - 30.0 < lag < 90.0 + 30.0  # positive = swing lags lift
    assert m["lift_swing_plv"]["leg"] > 0.8
    assert m["loop_direction"]["leg"] == "up-forward-down-back"
    assert m["lift_sustained"]["leg"] and m["swing_sustained"]["leg"]
    assert m["lift_frequency_hz"]["leg"] == pytest.approx(m["swing_frequency_hz"]["leg"], rel=0.02)
    assert sorted(map(tuple, m["antagonist_pairs"])) == [
        ("leg_fwd", "leg_back"),
        ("leg_up", "leg_down"),
    ]
    for key, err in m["antagonist_anti_phase_error_deg"].items():
        assert err < 30.0, key
    assert m["muscle_force_max_N"] <= 0.0
    legs = read_log(leg_log, ["/legs"]).stream("/legs")
    w = legs.time_s >= m["window_s"][0]
    area = _signed_area(legs.fields["protraction"][w, 0], legs.fields["lift"][w, 0])
    assert area < 0.0  # clockwise


def test_single_leg_reversed_circle_reverses_the_loop(tmp_path_factory) -> None:
    log = _simulate(
        tmp_path_factory,
        "single_leg",
        ["duration_s=12", "coupling.leg_circle=[up, fwd, down, back]"],
    )
    m = analyze_log(log, None, figures=False).metrics
    assert -90.0 - 30.0 < m["lift_swing_lag_deg"]["leg"] < -90.0 + 30.0
    assert m["loop_direction"]["leg"] == "up-back-down-forward"


def test_loop_direction_and_antagonist_pairs() -> None:
    assert loop_direction(90.0) == "up-forward-down-back"
    assert loop_direction(-90.0) == "up-back-down-forward"
    assert loop_direction(math.nan) is None
    names = ["L1_up", "L1_down", "L1_fwd", "L1_back", "R1_back", "R1_fwd"]
    assert antagonist_pairs(names) == [
        ("L1_up", "L1_down"),
        ("L1_fwd", "L1_back"),
        ("R1_fwd", "R1_back"),
    ]
    assert antagonist_pairs(["a", "b"]) == [("a", "b")]
    assert antagonist_pairs(["a", "b", "c"]) == []


def test_truncated_log_is_analysed_up_to_the_last_complete_message(hexapod_log, tmp_path) -> None:
    cut = tmp_path / "cut.mcap"
    shutil.copyfile(hexapod_log, cut)
    data = cut.read_bytes()
    cut.write_bytes(data[: int(0.7 * len(data))])
    with pytest.warns(LogRecoveryWarning, match="unfinished"):
        result = analyze_log(cut, tmp_path / "out", figures=False)
    m = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert m["complete"] is False and result.metrics["complete"] is False
    assert m["run_status"] is None  # the run record is written at the end
    assert 10.0 < m["duration_s"] < 0.8 * 30.0
    assert m["window_s"][1] == pytest.approx(m["duration_s"])
    assert m["r_tri"] is not None and 0.0 <= m["r_tri"] <= 1.0
    assert "UNFINISHED" in format_table(m)


def test_text_file_is_a_log_format_error(tmp_path) -> None:
    path = tmp_path / "notes.mcap"
    path.write_text("not a log\n")
    with pytest.raises(LogFormatError, match=re.escape(str(path))):
        analyze_log(path, tmp_path / "out", figures=False)


def _write_log(path: Path, specs: list[StreamSpec], n: int = 50) -> None:
    with LogWriter(path, specs) as w:
        for k in range(n):
            for spec in specs:
                w.write(
                    spec.topic,
                    k * 10_000_000,
                    [np.full(length, math.sin(0.1 * k)) for _, length in spec.fields],
                )


def test_missing_topics_are_named(tmp_path) -> None:
    path = tmp_path / "neurons_only.mcap"
    neurons = StreamSpec(
        "/neurons", "musclerun/msg/Neurons", (("x", 2), ("b", 2), ("y", 2)), ("a", "b")
    )
    _write_log(path, [neurons])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a complete log: no recovery warning
        with pytest.raises(LogFormatError) as err:
            analyze_log(path, tmp_path / "out", figures=False)
    message = str(err.value)
    assert str(path) in message and "'/joints'" in message and "'/muscles'" in message

    path = tmp_path / "no_contacts.mcap"
    legs = StreamSpec("/legs", "musclerun/msg/Legs", (("protraction", 6), ("lift", 6)), gait.LEGS)
    body = StreamSpec("/body", "musclerun/msg/Body", (("position", 3), ("orientation", 4)))
    _write_log(path, [legs, body])
    with pytest.raises(LogFormatError, match=r"\['/contacts', '/muscles'\].*hexapod"):
        analyze_log(path, tmp_path / "out", figures=False)


def test_unknown_figure_format_is_refused(joint_log, tmp_path) -> None:
    with pytest.raises(AnalysisError, match="gif"):
        analyze_log(joint_log, tmp_path, formats=("png", "gif"))


def test_streams_of_unequal_length_are_aligned(tmp_path) -> None:
    """An unfinished log can end with a sample that reached the disk for some topics only."""
    path = tmp_path / "ragged.mcap"
    names = ("flexor", "extensor")
    specs = [
        StreamSpec("/neurons", "musclerun/msg/Neurons", (("x", 2), ("b", 2), ("y", 2)), names),
        StreamSpec(
            "/muscles",
            "musclerun/msg/Muscles",
            tuple((f, 2) for f in ("length", "length_rel", "target", "velocity", "force")),
            names,
        ),
        StreamSpec("/joints", "musclerun/msg/Joints", (("position", 1), ("velocity", 1)), ("q",)),
    ]
    with LogWriter(path, specs) as w:
        for k in range(600):
            phase = 2 * math.pi * 1.0 * k * 0.01
            y = [0.5 + 0.5 * math.sin(phase), 0.5 - 0.5 * math.sin(phase)]
            w.write("/neurons", k * 10_000_000, [y, y, y])
            if k < 599:
                w.write("/muscles", k * 10_000_000, [[-1.0, -1.0]] * 5)
                w.write("/joints", k * 10_000_000, [[math.sin(phase)], [0.0]])
    m = analyze_log(path, tmp_path / "out", figures=False).metrics
    assert m["duration_s"] == pytest.approx(5.98)
    assert m["experiment"] is None and m["run_status"] is None
    assert m["joint_frequency_hz"]["q"] == pytest.approx(1.0, rel=0.02)
    assert abs(m["antagonist_lag_deg"]["flexor/extensor"]) == pytest.approx(180.0, abs=1.0)
    assert m["muscle_force_max_N"] == -1.0


def test_log_cut_before_any_message_is_a_log_format_error(joint_log, tmp_path) -> None:
    cut = tmp_path / "early.mcap"
    cut.write_bytes(joint_log.read_bytes()[:200])
    with pytest.warns(LogRecoveryWarning), pytest.raises(LogFormatError, match="no topics"):
        analyze_log(cut, tmp_path / "out", figures=False)


# ---------------------------------------------------------------------- what is not measured

# A swing: a contact gap of at least this fraction of the stride (docs/metrics.md: the
# hind feet chatter for ~0.1 s at the end of stance, gaps of 10-30 ms, and bounce on landing).
REFERENCE_SWING_FRACTION = 0.2


def _reference_duty_factor(time_s: np.ndarray, force_N: np.ndarray, threshold_N: float) -> float:
    """Median over strides of (last contact before the swing - touchdown) / stride period,
    straight from the raw contact force of one foot."""
    on = force_N > threshold_N
    edges = np.flatnonzero(np.diff(np.concatenate(([0], on.astype(np.int8), [0]))))
    starts, stops = edges[::2], edges[1::2]  # contact runs [start, stop)
    gaps = time_s[np.minimum(starts[1:], time_s.size - 1)] - time_s[stops[:-1] - 1]
    onsets_after_gap = time_s[starts[1:]]
    period = float(np.median(np.diff(onsets_after_gap[gaps > 0.5])))  # clear swings only
    swing = gaps >= REFERENCE_SWING_FRACTION * period
    touchdowns = starts[1:][swing]  # contact onset after a swing-long gap
    last_contact = stops[:-1][swing] - 1  # the last contact sample before that gap
    duties = []
    for k in range(touchdowns.size - 1):
        td, nxt = touchdowns[k], touchdowns[k + 1]
        end = last_contact[k + 1]  # the last contact before the gap ending at nxt
        duties.append(
            (time_s[end] - time_s[td] + (time_s[1] - time_s[0])) / (time_s[nxt] - time_s[td])
        )
    return float(np.median(duties))


def test_hind_leg_stance_lasts_until_the_foot_leaves_the_ground(hexapod_log, hexapod) -> None:
    """Duty factor of the hind legs = touchdown to the last contact before the swing."""
    log = read_log(hexapod_log, ["/contacts"])
    contacts = log.stream("/contacts")
    t = contacts.time_s
    start, end = hexapod["window_s"]
    w = (t >= start) & (t <= end)
    for leg in ("L3", "R3"):
        force = contacts.fields["normal_force"][:, contacts.names.index(leg)]
        ref = _reference_duty_factor(t[w], force[w], hexapod["contact_threshold_N"])
        assert 0.45 < ref < 0.55, leg  # about half the stride on the ground
        assert hexapod["duty_factor"][leg] == pytest.approx(ref, abs=0.05), leg


def test_short_window_warns_and_is_flagged(hexapod_log) -> None:
    with pytest.warns(gait.GaitReliabilityWarning, match="stride periods"):
        result = analyze_log(hexapod_log, start_s=29.0, figures=False, write=False)
    m = result.metrics
    assert m["stride_metrics_reliable"] is False and m["window_strides"] < 3
    assert result.metrics_path is None
    table = format_table(m)
    assert "UNRELIABLE" in table and "WARNING" in table
    assert m["cost_of_transport"] is None  # 0.1 m of travel: less than a body length


def test_still_joint_has_no_frequency(tmp_path_factory) -> None:
    log = _simulate(tmp_path_factory, "single_joint", ["neuron.w_s=0", "duration_s=6"])
    m = analyze_log(log, figures=False, write=False).metrics
    assert m["joint_amplitude_deg"]["hinge"] < 1.0
    assert m["joint_frequency_hz"]["hinge"] is None
    assert m["joint_amplitude_ratio"]["hinge"] is None
    assert m["joint_sustained"]["hinge"] is False


def test_no_feedback_has_no_cost_of_transport(tmp_path_factory) -> None:
    log = _simulate(tmp_path_factory, "hexapod_no_feedback", ["duration_s=6"])
    m = analyze_log(log, figures=False, write=False).metrics
    assert m["muscle_work_J"] > 0.0 and abs(m["forward_distance_m"]) < 0.01
    assert m["cost_of_transport"] is None
    assert m["protraction_frequency_hz"] is None and m["stride_period_s"] is None
    assert m["gait_label"] == "none"


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2])
def test_without_interleg_coupling_no_tripod_label(tmp_path_factory, seed) -> None:
    """Seeds 1 and 2 are nearest the tripod, but as far from it as the tetrapod is."""
    log = _simulate(tmp_path_factory, "hexapod_no_interleg", [f"seed={seed}"])
    m = analyze_log(log, figures=False, write=False).metrics
    assert m["gait_label"] != "tripod"
    assert m["template_distance_rad"] > m["template_label_max_distance_rad"]


@pytest.mark.slow
@pytest.mark.parametrize("seed", [5, 6, 7, 8, 9])
def test_tripod_seeds_keep_the_tripod_label(tmp_path_factory, seed) -> None:
    log = _simulate(tmp_path_factory, "hexapod_tripod", [f"seed={seed}"])
    m = analyze_log(log, figures=False, write=False).metrics
    assert m["gait_label"] == "tripod" and m["r_tri"] > 0.95


# Touchdowns are known to one sample: at N samples per stride that lowers R_tri by about
# 0.91 / N^2 (docs/metrics.md); 20 Hz gives N ~ 20, a bias of ~0.002. Tolerance: 0.01.
RATE_TOLERANCE_R_TRI = 0.01


@pytest.mark.slow
def test_r_tri_does_not_depend_on_the_log_rate(tmp_path_factory, hexapod) -> None:
    log20 = _simulate(tmp_path_factory, "hexapod_tripod", ["duration_s=30", "log.rate_hz=20"])
    m20 = analyze_log(log20, figures=False, write=False).metrics
    assert m20["sample_rate_hz"] == pytest.approx(20.0)
    assert m20["stride_metrics_reliable"] is True
    assert m20["r_tri"] == pytest.approx(hexapod["r_tri"], abs=RATE_TOLERANCE_R_TRI)
    assert m20["gait_label"] == "tripod"
    for leg in ("L3", "R3"):
        assert m20["duty_factor"][leg] == pytest.approx(hexapod["duty_factor"][leg], abs=0.07)
    log10 = _simulate(tmp_path_factory, "hexapod_tripod", ["duration_s=30", "log.rate_hz=10"])
    with pytest.warns(gait.GaitReliabilityWarning, match="samples per stride"):
        m10 = analyze_log(log10, figures=False, write=False).metrics
    assert m10["stride_metrics_reliable"] is False


def _simd_targets() -> list[str]:
    """numpy's dispatch targets above its baseline on this processor (e.g. X86_V3, X86_V4)."""
    from numpy.lib.introspect import opt_func_info

    found: set[str] = set()
    for signatures in opt_func_info().values():
        for info in signatures.values():
            found.update(t for t in info["available"].split() if not t.startswith("baseline"))
    return sorted(found)


def test_metrics_do_not_depend_on_the_processors_simd_paths(hexapod_log, tmp_path) -> None:
    """metrics.json is the same whichever SIMD code paths numpy takes (those of an x86 CPU
    without AVX-512 or AVX2 here: NPY_DISABLE_CPU_FEATURES), because its numbers are written
    with METRIC_DIGITS significant digits; the unrounded analysis differs in the last bits."""
    targets = _simd_targets()
    if not targets:
        pytest.skip("numpy has no SIMD paths above its baseline on this processor")
    analyze_log(hexapod_log, tmp_path / "here", figures=False)
    env = dict(os.environ, NPY_DISABLE_CPU_FEATURES=" ".join(targets))
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "musclerun.cli",
            "analyze",
            str(hexapod_log),
            "-o",
            str(tmp_path / "baseline"),
            "--no-figures",
        ],
        env=env,
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    here = (tmp_path / "here" / "metrics.json").read_text()
    assert (tmp_path / "baseline" / "metrics.json").read_text() == here
    floats = [v for v in _leaves(json.loads(here)) if isinstance(v, float)]
    assert len(floats) > 100
    assert all(float(f"{v:.{METRIC_DIGITS}g}") == v for v in floats)


def _leaves(value):
    """Every scalar of a JSON value."""
    if isinstance(value, dict):
        for v in value.values():
            yield from _leaves(v)
    elif isinstance(value, list):
        for v in value:
            yield from _leaves(v)
    else:
        yield value
