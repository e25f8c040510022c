"""The command line: thin over the library, one error line per user error, documented."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from musclerun.cli import app

ROOT = Path(__file__).resolve().parents[1]
runner = CliRunner()


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "musclerun.cli", *args], capture_output=True, text=True, timeout=120
    )


def _assert_one_line_error(proc: subprocess.CompletedProcess[str], *needles: str) -> None:
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, proc.stderr
    for needle in needles:
        assert needle in lines[0]


def test_every_command_is_documented_in_readme() -> None:
    readme = (ROOT / "README.md").read_text()
    commands = [c.name or c.callback.__name__.replace("_", "-") for c in app.registered_commands]
    assert len(commands) >= 4
    for name in commands:
        assert f"musclerun {name}" in readme, f"README does not document 'musclerun {name}'"


def test_simulate_prints_summary_and_writes_log(tmp_path, single_joint_yaml) -> None:
    out = tmp_path / "sj.mcap"
    result = runner.invoke(
        app,
        [
            "simulate",
            str(single_joint_yaml),
            "-o",
            str(out),
            "--duration",
            "1",
            "-q",
            "--set",
            "neuron.w_s=1.2",
            "--seed",
            "3",
        ],
    )
    assert result.exit_code == 0, result.output
    assert re.search(r"completed: 500 steps, 1\.000 s simulated", result.output)
    assert "real-time factor" in result.output and out.exists()
    info = runner.invoke(app, ["info", str(out)])
    assert info.exit_code == 0 and "/neurons" in info.output and "single_joint" in info.output


def test_validate_reports_hopf_regime(hexapod_yaml) -> None:
    result = runner.invoke(app, ["validate", str(hexapod_yaml)])
    assert result.exit_code == 0, result.output
    assert "24 of 24 neurons attractoring" in result.output
    above = runner.invoke(app, ["validate", str(hexapod_yaml), "--set", "neuron.w_y=0.6"])
    assert "0 of 24 neurons attractoring" in above.output and "CPG" in above.output


@pytest.mark.parametrize(
    ("change", "needles"),
    [
        ({"neuron.tau_xx_s": 1.0}, ["neuron.tau_xx_s", "unknown key"]),
        ({"duration_s": "ten"}, ["duration_s"]),
        ({"neuron.tau_b_s": -1.0}, ["neuron.tau_b_s", "greater than 0"]),
        ({"control_period_s": 0.005}, ["control_period_s", "multiple"]),
    ],
)
def test_bad_experiment_gives_one_line(tmp_path, single_joint_yaml, change, needles) -> None:
    data = yaml.safe_load(single_joint_yaml.read_text())
    data["model"] = str((single_joint_yaml.parent / data["model"]).resolve())
    for key, value in change.items():
        node = data
        *parents, leaf = key.split(".")
        for p in parents:
            node = node[p]
        node[leaf] = value
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    _assert_one_line_error(_cli("simulate", str(path), "--no-log", "-q"), str(path), *needles)


def test_yaml_syntax_error(tmp_path) -> None:
    path = tmp_path / "broken.yaml"
    path.write_text("name: x\nduration_s: [1\n")
    _assert_one_line_error(_cli("validate", str(path)), str(path), "line 3")


def test_missing_files(tmp_path) -> None:
    _assert_one_line_error(_cli("simulate", str(tmp_path / "no.yaml")), "no.yaml", "not found")
    _assert_one_line_error(_cli("info", str(tmp_path / "no.mcap")), "no.mcap")


def test_unknown_set_key(single_joint_yaml) -> None:
    _assert_one_line_error(
        _cli("simulate", str(single_joint_yaml), "--set", "neuron.gain=3", "--no-log"),
        "neuron.gain",
        "valid here",
    )


def test_not_a_log(tmp_path) -> None:
    path = tmp_path / "notes.mcap"
    path.write_text("hello")
    _assert_one_line_error(_cli("info", str(path)), str(path))


def test_unstable_run_one_line(tmp_path, single_joint_yaml) -> None:
    out = tmp_path / "u.mcap"
    proc = _cli(
        "simulate",
        str(single_joint_yaml),
        "-o",
        str(out),
        "-q",
        "--duration",
        "3",
        "--set",
        "muscle.K_s_N=1e13",
        "--set",
        "muscle.F_max_N=1e15",
        "--set",
        "muscle.gamma_N_s_per_m=0",
    )
    _assert_one_line_error(proc, "unstable", str(single_joint_yaml))
    assert out.exists()


def test_info_on_a_log_without_messages(tmp_path) -> None:
    from musclerun.record import LogWriter, StreamSpec

    path = tmp_path / "empty_run.mcap"
    with LogWriter(path, [StreamSpec("/neurons", "musclerun/msg/Neurons", (("y", 2),))]) as w:
        w.add_metadata("musclerun.run", {"status": "interrupted"})
    result = runner.invoke(app, ["info", str(path)])
    assert result.exit_code == 0, result.output
    assert "time: no messages, 0 messages" in result.output


def test_info_and_render_warn_in_one_line_on_a_recovered_log(tmp_path, single_joint_yaml) -> None:
    log = tmp_path / "sj.mcap"
    done = runner.invoke(app, ["simulate", str(single_joint_yaml), "-o", str(log), "-q"])
    assert done.exit_code == 0, done.output
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(log.read_bytes()[: log.stat().st_size // 2])
    info = runner.invoke(app, ["info", str(cut)])
    assert info.exit_code == 0 and "UNFINISHED" in info.output
    result = runner.invoke(app, ["analyze", str(cut), "--no-figures", "-o", str(tmp_path / "a")])
    assert result.exit_code == 0, result.output
    warnings = [ln for ln in result.stderr.splitlines() if ln.strip()]
    assert (
        len(warnings) == 1 and warnings[0].startswith("warning: ") and "unfinished" in warnings[0]
    )
