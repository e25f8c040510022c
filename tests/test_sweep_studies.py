"""Studies from the CLI: event metrics in summary.csv, plot-sweep on vector and text axes and
slices, survival as a fraction, and compare with --keys, a difference, --group-by; on real
tiny sweeps of the hexapod (9 s runs, a push at 6.5 s)."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from musclerun import sweep as sw
from musclerun.cli import app
from musclerun.compare import Spread, compare_logs
from musclerun.flatten import flatten_metrics

ROOT = Path(__file__).resolve().parents[1]
PUSH_LADDER = ROOT / "experiments" / "study_robustness_push.yaml"
IMPULSE = "environment.pushes.0.impulse_N_s"
PAYLOAD = "environment.payload_kg"
LEG = "environment.damage.0.leg"
runner = CliRunner()


def _study(tmp: Path, sweep: dict[str, Any], **environment: Any) -> Path:
    data = yaml.safe_load(PUSH_LADDER.read_text())
    data["model"] = str((PUSH_LADDER.parent / data["model"]).resolve())
    data["duration_s"] = 9.0  # window 3-9 s: three strides before the push at 6.5 s
    data["environment"] = {
        "pushes": [{"time_s": 6.5, "impulse_N_s": [0.3, 0.0, 0.0], "duration_s": 0.1}],
        **environment,
    }
    data["sweep"] = sweep
    path = tmp / "study.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.fixture(scope="module")
def pushes(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 2-D sweep: 3 impulses (fore-aft, lateral, a 2 N s kick that flips) x 2 payloads x
    2 seeds = 12 runs."""
    tmp = tmp_path_factory.mktemp("pushes")
    impulses = [[0.3, 0.0, 0.0], [0.0, 0.3, 0.0], [2.0, 0.0, 0.0]]
    path = _study(tmp, {"grid": {IMPULSE: impulses, PAYLOAD: [0.0, 0.5]}, "seeds": 2})
    result = sw.run_sweep(sw.expand_study(path), tmp / "out", executor=sw.ExecutorChoice(workers=2))
    assert result.ok
    return tmp / "out"


@pytest.fixture(scope="module")
def legs(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A sweep of a text key: the leg lost at 5 s (L1, L3), one run each."""
    tmp = tmp_path_factory.mktemp("legs")
    damage = [{"leg": "L1", "time_s": 5.0, "kind": "amputate"}]
    path = _study(tmp, {"grid": {LEG: ["L1", "L3"]}}, damage=damage)
    assert sw.run_sweep(
        sw.expand_study(path), tmp / "out", executor=sw.ExecutorChoice(workers=2)
    ).ok
    return tmp / "out"


def rows(out: Path) -> list[dict[str, str]]:
    with (out / "summary.csv").open(newline="") as f:
        return list(csv.DictReader(f))


def _one_line(args: list[str], *needles: str) -> str:
    result = runner.invoke(app, args)
    text = result.output.strip()
    assert result.exit_code == 2, text
    assert text.startswith("error: ") and "\n" not in text and "Traceback" not in text, text
    for needle in needles:
        assert needle in text, (needle, text)
    return text


# ------------------------------------------------------------------------------ summary.csv


def test_flatten_numbers_the_entries_of_event_lists() -> None:
    metrics = {
        "r_tri": 0.9,
        "window_s": [3.0, 9.0],
        "duty_factor": {"L1": 0.5},
        "pushes": [{"recovered": True, "impulse_N_s": [1.0, 0.0, 0.0]}, {"recovered": None}],
        "damage": [{"leg": "L1", "after": {"forward_speed_m_per_s": 0.1}}],
        "obstacles": [],
    }
    assert flatten_metrics(metrics, skip=frozenset({"r_tri"})) == {
        "duty_factor.L1": 0.5,
        "pushes.0.recovered": True,
        "pushes.1.recovered": None,
        "damage.0.leg": "L1",
        "damage.0.after.forward_speed_m_per_s": 0.1,
    }


def test_summary_carries_survival_push_and_damage_metrics(pushes, legs) -> None:
    table = rows(pushes)
    for row in table:
        metrics = json.loads((pushes / row["run_id"] / "run.json").read_text())["metrics"]
        push = metrics["pushes"][0]
        for field in ("recovered", "recovery_time_s", "peak_tilt_deg", "speed_before_m_per_s"):
            cell = row[f"pushes.0.{field}"]
            value = push[field]
            if value is None:
                assert cell == ""
            elif isinstance(value, bool):
                assert cell == ("true" if value else "false")
            else:
                assert float(cell) == value
        assert row["survived"] == ("true" if metrics["survived"] else "false")
        assert (row["failure_time_s"] == "") == metrics["survived"]
    kicked = [r for r in table if json.loads(r[IMPULSE])[0] == 2.0]
    assert any(r["survived"] == "false" for r in kicked)  # 2 N s flips it: a failure time
    assert all(r["survived"] == "true" for r in table if json.loads(r[IMPULSE])[0] != 2.0)
    (lost,) = [r for r in rows(legs) if r[LEG] == "L3"]
    assert lost["damage.0.leg"] == "L3" and lost["damage.0.applied"] == "true"
    assert float(lost["damage.0.before.forward_speed_m_per_s"]) > 0


# ------------------------------------------------------------------------------ plot-sweep


def test_vector_axis_by_component_and_norm_in_a_slice(pushes) -> None:
    table = rows(pushes)
    at = [f"{IMPULSE}[1]=0", f"{PAYLOAD}=0.5"]
    xs, per_x = sw.line_table(pushes, f"{IMPULSE}[0]", "pushes.0.peak_tilt_deg", at)
    np.testing.assert_array_equal(xs, [0.3, 2.0])  # the lateral pushes (x = 0) are left out
    for x, values in zip(xs, per_x, strict=True):
        expect = [
            float(r["pushes.0.peak_tilt_deg"])
            for r in table
            if json.loads(r[IMPULSE]) == [x, 0.0, 0.0] and float(r[PAYLOAD]) == 0.5
        ]
        assert sorted(values.tolist()) == sorted(expect) and len(expect) == 2
    xs, per_x = sw.line_table(pushes, f"{IMPULSE}|norm", "r_tri", [f"{PAYLOAD}=0"])
    np.testing.assert_allclose(xs, [0.3, 2.0])
    assert [v.size for v in per_x] == [4, 2]  # fore-aft and lateral 0.3 N s meet at |0.3|


def test_survival_is_the_fraction_of_the_seeds(pushes, tmp_path) -> None:
    table = rows(pushes)
    xs, ys, grid = sw.regime_table(pushes, f"{IMPULSE}[0]", PAYLOAD, "survived")
    for i, payload in enumerate(ys):
        for j, x in enumerate(xs):
            runs = [
                r["survived"] == "true"
                for r in table
                if json.loads(r[IMPULSE])[0] == x and float(r[PAYLOAD]) == payload
            ]
            assert grid[i, j] == pytest.approx(sum(runs) / len(runs))
    s = sw.regime.read_slice(pushes, {"--x": f"{IMPULSE}[0]"}, [f"{PAYLOAD}=0"])
    assert s.metric("survived")[1] is True and s.metric("r_tri")[1] is False
    files = sw.plot_sweep(
        pushes,
        f"{IMPULSE}[0]",
        None,
        ["forward_speed_body_lengths_per_s", "survived", "pushes.0.peak_tilt_deg"],
        at=[f"{IMPULSE}[1]=0", f"{PAYLOAD}=0"],
        path=tmp_path / "ladder",
    )
    assert files == [tmp_path / "ladder.png"] and files[0].stat().st_size > 10_000


def test_plot_sweep_cli_slice_and_default_name(pushes) -> None:
    result = runner.invoke(
        app,
        [
            "plot-sweep", str(pushes), "--x", f"{IMPULSE}|norm", "--at", f"{PAYLOAD}=0.5",
            "--metric", "survived", "--metric", "r_tri",
        ],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    (line,) = result.output.splitlines()
    path = Path(line.removeprefix("figure: "))
    assert path.is_file() and path.parent == pushes
    assert path.name == (
        "regime_survived+r_tri__environment.pushes.0.impulse_N_s_norm__at_environment.payload_kg=0.5.png"
    )


def test_a_text_axis_is_drawn_as_categories(legs, tmp_path) -> None:
    xs, per_x = sw.line_table(legs, LEG, "forward_speed_body_lengths_per_s")
    np.testing.assert_array_equal(xs, [0.0, 1.0])  # L1, L3 in study order
    by_leg = {r[LEG]: float(r["forward_speed_body_lengths_per_s"]) for r in rows(legs)}
    assert [v.tolist() for v in per_x] == [[by_leg["L1"]], [by_leg["L3"]]]
    s = sw.regime.read_slice(legs, {"--x": LEG})
    assert s.ticks == [["L1", "L3"]]
    files = sw.plot_sweep(legs, LEG, None, "survived", path=tmp_path / "legs")
    assert files[0].is_file()
    _one_line(
        ["plot-sweep", str(legs), "--x", LEG, "--at", f"{LEG}=L2", "--metric", "survived"],
        "--at", f"{LEG}=L2", "not a value", "valid: L1, L3",
    )  # fmt: skip


@pytest.mark.parametrize(
    ("extra", "needles"),
    [
        (["--x", f"{PAYLOAD}[0]"], ["--x", PAYLOAD, "not a vector", f"valid: {PAYLOAD}"]),
        (["--x", "seed|norm"], ["--x seed|norm", "not a vector", "valid: seed"]),
        (["--x", f"{IMPULSE}[3]"], ["3 components", f"{IMPULSE}[0] to {IMPULSE}[2]"]),
        (["--x", IMPULSE, "--at", f"{PAYLOAD}=0"], ["a vector", f"{IMPULSE}[0]", "|norm"]),
        (["--x", f"{IMPULSE}|abs"], ["--x", "not an axis", "KEY|norm"]),
        (
            ["--x", f"{IMPULSE}[0]", "--at", "neuron.w_s=1"],
            ["--at neuron.w_s", "not a swept key", f"swept keys: {IMPULSE}, {PAYLOAD}, seed"],
        ),
        (
            ["--x", f"{IMPULSE}[0]", "--at", f"{PAYLOAD}=0.7"],
            [f"--at {PAYLOAD}=0.7", "not a value", "valid: 0, 0.5"],
        ),
        (
            ["--x", f"{IMPULSE}[0]", "--at", f"{IMPULSE}=[1, 0, 0]"],
            ["not a value", "valid: [0.3,0,0], [0,0.3,0], [2,0,0]"],
        ),
        (["--x", f"{IMPULSE}[0]", "--at", "seed"], ["--at 'seed'", "KEY=VALUE"]),
        (
            ["--x", f"{IMPULSE}[0]"],
            ["also varies environment.payload_kg", f"--at {PAYLOAD}=VALUE", "--y"],
        ),
    ],
)
def test_plot_sweep_bad_axes_are_one_line(pushes, extra, needles) -> None:
    _one_line(["plot-sweep", str(pushes), "--metric", "survived", *extra], *needles)


def test_plot_sweep_unknown_metric_suggests(pushes) -> None:
    _one_line(
        ["plot-sweep", str(pushes), "--x", f"{IMPULSE}[0]", "--y", PAYLOAD, "--metric", "survivd"],
        "no column 'survivd'", "did you mean survived",
    )  # fmt: skip
    _one_line(
        ["plot-sweep", str(pushes), "--x", f"{IMPULSE}[0]", "--y", PAYLOAD,
         "--metric", "survived", "--metric", "r_tri"],
        "--metric", "one metric",
    )  # fmt: skip


# ------------------------------------------------------------------------------ compare


def _logs(out: Path) -> list[Path]:
    return [out / r["run_id"] / "log.mcap" for r in rows(out)]


def test_compare_keys_difference_and_short_names(pushes) -> None:
    two = [p for p in _logs(pushes) if f"{PAYLOAD}=0," in p.parent.name][:2]
    result = compare_logs(two, keys=["survived,pushes.0.peak_*", "r_tri"])
    assert result.names == ["seed=0", "seed=1"]  # the swept value that differs, not log.mcap
    keys = [k for k, _ in result.rows]
    assert keys == ["r_tri", "survived", *[k for k in keys if k.startswith("pushes.0.peak_")]]
    assert len(keys) == 6
    rows_ = dict(result.rows)
    assert result.difference(rows_["r_tri"]) == rows_["r_tri"][1] - rows_["r_tri"][0]
    assert result.difference(rows_["survived"]) is None  # not a number
    doc = json.loads(result.to_json())
    assert doc["difference"]["r_tri"] == rows_["r_tri"][1] - rows_["r_tri"][0]
    header = result.to_csv().splitlines()[0]
    assert header == "key,seed=0,seed=1,difference"


def test_compare_group_by_mean_and_std_over_seeds(pushes) -> None:
    logs = _logs(pushes)
    result = compare_logs(logs, keys=["r_tri", "survived", "gait_label"], group_by=IMPULSE)
    assert result.names == [
        "impulse_N_s=[0.3,0.0,0.0]",
        "impulse_N_s=[0.0,0.3,0.0]",
        "impulse_N_s=[2.0,0.0,0.0]",
    ]
    assert [len(g) for g in result.groups] == [4, 4, 4]
    table = {r["run_id"]: r for r in rows(pushes)}
    r_tri = dict(result.rows)["r_tri"]
    for members, spread in zip(result.groups, r_tri, strict=True):
        values = [float(table[logs[i].parent.name]["r_tri"]) for i in members]
        assert isinstance(spread, Spread) and spread.n == 4
        assert spread.mean == pytest.approx(np.mean(values), rel=1e-12)
        assert spread.std == pytest.approx(np.std(values, ddof=1), rel=1e-9)
    survived = dict(result.rows)["survived"]
    assert survived[0].mean == 1.0 and survived[2].mean < 1.0  # a fraction
    assert "+-" in result.to_table() and "grouped by" in result.to_table()


def test_compare_bad_keys_are_one_line(pushes) -> None:
    logs = [str(p) for p in _logs(pushes)[:2]]
    _one_line(
        ["compare", *logs, "--group-by", "environment.payload"],
        "--group-by environment.payload", "did you mean environment.payload_kg",
        f"swept keys {IMPULSE}, {PAYLOAD}, seed",
    )  # fmt: skip
    _one_line(
        ["compare", *logs, "--keys", "recovery_tim"],
        "--keys 'recovery_tim'", "did you mean pushes.0.recovery_time_s",
    )  # fmt: skip
    _one_line(["compare", *logs, "--keys", "zz*"], "--keys 'zz*'", "matches no metric")
