"""musclerun compare: several logs side by side, on real short runs; no file is written."""

from __future__ import annotations

import csv
import io
import json
import subprocess
import sys
from pathlib import Path

import pytest

from musclerun.compare import compare_logs, flatten_metrics
from musclerun.config import load_experiment
from musclerun.expand import resolve
from musclerun.simulate import simulate

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"


def _simulate(folder: Path, name: str, sets: list[str]) -> Path:
    yaml = EXPERIMENTS / f"{name}.yaml"
    out = folder / f"{name}.mcap"
    simulate(resolve(load_experiment(yaml, sets), yaml), out)
    return out


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    folder = tmp_path_factory.mktemp("compare")
    return [
        _simulate(folder, "hexapod_tripod", ["duration_s=6"]),
        _simulate(folder, "hexapod_no_feedback", ["duration_s=6"]),
        _simulate(folder, "single_joint", ["duration_s=4"]),
    ]


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "musclerun.cli", *args], capture_output=True, text=True
    )


def test_compare_lines_up_the_metrics_and_writes_nothing(logs) -> None:
    folder = logs[0].parent
    before = sorted(folder.iterdir())
    result = compare_logs(logs)
    assert sorted(folder.iterdir()) == before  # no metrics.json, no analysis folder
    assert result.names == [p.name for p in logs]
    rows = dict(result.rows)
    for i, metrics in enumerate(result.metrics):
        flat = flatten_metrics(metrics)
        for key, values in rows.items():
            assert values[i] == flat.get(key), key
    assert rows["kind"] == ["hexapod", "hexapod", "joint"]
    assert rows["cost_of_transport"][1] is None  # the robot without feedback stays put
    assert rows["gait_label"][2] is None  # the joint has no gait
    assert "duty_factor.L3" in rows and "joint_amplitude_deg.hinge" in rows
    assert "window_s" not in rows and "plv_matrix" not in rows
    table = result.to_table()
    header = table.splitlines()[0].split()
    assert header == ["key", *result.names]
    assert any(line.startswith("r_tri ") for line in table.splitlines())


def test_compare_cli_json_and_csv(logs) -> None:
    proc = _cli("compare", str(logs[0]), str(logs[1]), "--json")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert doc["names"] == [logs[0].name, logs[1].name]
    assert doc["metrics"]["kind"] == ["hexapod", "hexapod"]
    assert doc["metrics"]["cost_of_transport"][1] is None
    proc = _cli("compare", str(logs[0]), str(logs[2]), "--csv")
    assert proc.returncode == 0, proc.stderr
    rows = list(csv.reader(io.StringIO(proc.stdout)))
    assert rows[0] == ["key", logs[0].name, logs[2].name, "difference"]  # two logs
    by_key = {r[0]: r[1:] for r in rows[1:]}
    assert by_key["kind"] == ["hexapod", "joint", ""]
    assert float(by_key["r_tri"][0]) > 0.5 and by_key["r_tri"][1:] == ["", ""]
    a, b, diff = (float(v) for v in by_key["duration_s"])
    assert diff == b - a
    proc = _cli("compare", *(str(p) for p in logs), "--csv", "--keys", "r_*")
    rows = list(csv.reader(io.StringIO(proc.stdout)))
    assert rows[0] == ["key", *(p.name for p in logs)]  # three logs: no difference
    assert {r[0] for r in rows[1:]} == {"r_tri", "r_a", "r_b", "r_tri_analytic"}


def test_compare_errors_are_one_line(logs, tmp_path) -> None:
    missing = tmp_path / "missing.mcap"
    proc = _cli("compare", str(logs[0]), str(missing))
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and proc.stderr.startswith("error: ")
    assert "missing.mcap" in proc.stderr
    text = tmp_path / "notes.txt"
    text.write_text("not a log\n")
    proc = _cli("compare", str(text))
    assert proc.returncode == 2 and proc.stderr.startswith("error: ")
    assert proc.stderr.strip().count("\n") == 0
    proc = _cli("compare", str(logs[0]), "--json", "--csv")
    assert proc.returncode == 2 and proc.stderr.startswith("error: ")
