"""The whole workflow through the command line, as a user runs it: simulate, analyze,
render, sweep, plot-sweep, compare (every command a real subprocess on real files)."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]


def _cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    proc = subprocess.run(
        [sys.executable, "-m", "musclerun.cli", *args],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=cwd,
    )
    assert "Traceback" not in proc.stderr, proc.stderr
    return proc


@pytest.fixture(scope="module")
def hexapod_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    log = tmp_path_factory.mktemp("workflow") / "hexapod.mcap"
    proc = _cli(
        "simulate", str(ROOT / "experiments" / "hexapod_tripod.yaml"), "-o", str(log),
        "--duration", "6", "-q",
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("completed: 3000 steps, 6.000 s simulated")
    return log


def test_analyze_writes_metrics_and_figures(hexapod_log: Path, tmp_path: Path) -> None:
    out = tmp_path / "analysis"
    proc = _cli("analyze", str(hexapod_log), "-o", str(out), "--format", "png,svg")
    assert proc.returncode == 0, proc.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["kind"] == "hexapod" and metrics["window_s"][0] == pytest.approx(2.0, abs=0.02)
    assert f"figure: {out}" in proc.stdout
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert "fig_leg_angles.png" in pngs and "fig_footfall.png" in pngs
    assert {p.stem for p in out.glob("*.svg")} == {Path(p).stem for p in pngs}
    as_json = _cli("analyze", str(hexapod_log), "-o", str(out), "--json", "--no-figures")
    assert as_json.returncode == 0 and json.loads(as_json.stdout)["kind"] == "hexapod"


def test_render_writes_a_video(hexapod_log: Path, tmp_path: Path) -> None:
    video = tmp_path / "walk.mp4"
    proc = _cli(
        "render", str(hexapod_log), "-o", str(video), "--from", "4", "--to", "5",
        "--fps", "10", "--size", "320x240", "-q",
    )  # fmt: skip
    if proc.returncode != 0 and "OpenGL" in proc.stderr:
        pytest.skip(f"no offscreen OpenGL: {proc.stderr.strip()}")
    assert proc.returncode == 0, proc.stderr
    assert video.stat().st_size > 1000 and re.search(
        r": 1[01] frames, 1\.[01] s at 10 fps", proc.stdout
    )


def test_sweep_then_plot_sweep(tmp_path: Path) -> None:
    data = yaml.safe_load((ROOT / "experiments" / "single_joint.yaml").read_text())
    data["model"] = str(ROOT / "models" / "single_joint.xml")
    data["duration_s"] = 1.5
    data["sweep"] = {"grid": {"neuron.w_s": [0.0, 1.0], "neuron.w_y": [0.0, 0.3]}}
    study = tmp_path / "study.yaml"
    study.write_text(yaml.safe_dump(data))
    out = tmp_path / "sweep"
    proc = _cli("sweep", str(study), "-o", str(out), "--workers", "2", "-q")
    assert proc.returncode == 0, proc.stderr
    assert "4 runs (4 completed" in proc.stdout
    lines = (out / "summary.csv").read_text().splitlines()
    assert len(lines) == 5
    figure = tmp_path / "map"
    proc = _cli(
        "plot-sweep", str(out), "--x", "neuron.w_s", "--y", "neuron.w_y",
        "--metric", "joint_amplitude_deg.hinge", "-o", str(figure),
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "map.png").stat().st_size > 1000


def test_compare_two_logs(hexapod_log: Path, tmp_path: Path) -> None:
    control = tmp_path / "control.mcap"
    proc = _cli(
        "simulate", str(ROOT / "experiments" / "hexapod_no_interleg.yaml"), "-o", str(control),
        "--duration", "6", "-q",
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    proc = _cli("compare", str(hexapod_log), str(control), "--json")
    assert proc.returncode == 0, proc.stderr
    table = json.loads(proc.stdout)
    assert isinstance(table, dict | list) and "hexapod_no_interleg" in proc.stdout
