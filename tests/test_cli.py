"""The command line: thin over the library, one error line per user error, documented."""

from __future__ import annotations

import csv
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


# ------------------------------------------------------------------------------ help texts


def _help_entries(text: str, section: str) -> dict[str, str]:
    """``name -> description`` of a help section (continuation lines joined)."""
    entries: dict[str, str] = {}
    lines = text.split(f"{section}:\n", 1)[1].splitlines()
    name = ""
    for line in lines:
        if not line.strip():
            break
        match = re.match(r"^  (\S.*?)(?:\s{2,}(.*))?$", line)
        if match and not line.startswith("   "):
            name = match.group(1)
            entries[name] = (match.group(2) or "").strip()
        else:
            entries[name] += " " + line.strip()
    return entries


def _commands() -> list[str]:
    return [c.name or c.callback.__name__.replace("_", "-") for c in app.registered_commands]


def test_the_command_list_shows_each_first_sentence_whole() -> None:
    result = runner.invoke(app, ["--help"])
    assert result.exit_code == 0, result.output
    entries = _help_entries(result.output, "Commands")
    assert sorted(entries) == sorted(_commands())
    for name, text in entries.items():
        # not cut at the period of "e.g." nor with "..." at the terminal's width
        assert text.endswith(".") and not text.endswith(("...", "e.g.", "i.e.")), (name, text)
        assert text.count("(") == text.count(")"), (name, text)
    assert entries["compare"].startswith("Metrics of several logs side by side (")


def test_command_summary_keeps_abbreviations_and_ends_at_the_sentence() -> None:
    from musclerun.cli_errors import command_summary

    class Command:
        short_help = None
        help = "Do a thing (e.g. this one, i.e. that) to a log. Then more.\n\nDetails."

    assert command_summary(Command()) == "Do a thing (e.g. this one, i.e. that) to a log."


@pytest.mark.parametrize("command", ["simulate", "rerun", "validate", "sweep", "optimize"])
def test_set_shows_key_value_and_no_help_line_is_a_python_type(command) -> None:
    result = runner.invoke(app, [command, "--help"])
    assert result.exit_code == 0, result.output
    assert "--set KEY=VALUE" in result.output
    assert "<list[" not in result.output and "<int range>" not in result.output
    options = _help_entries(result.output, "Options")
    assert all(text for text in options.values()), options  # every option says what it does


def test_every_command_help_reads_without_python_types() -> None:
    for command in _commands():
        result = runner.invoke(app, [command, "--help"])
        assert result.exit_code == 0, (command, result.output)
        assert "<list[str]>" not in result.output and "<int range>" not in result.output


# ------------------------------------------------------------------------------ wording


def test_one_run_is_one_run(tmp_path, single_joint_yaml) -> None:
    data = yaml.safe_load(single_joint_yaml.read_text())
    data["model"] = str((single_joint_yaml.parent / data["model"]).resolve())
    data["duration_s"] = 0.5
    data["sweep"] = {"grid": {"neuron.w_s": [0.5]}}
    path = tmp_path / "one.yaml"
    path.write_text(yaml.safe_dump(data))
    checked = runner.invoke(app, ["validate", str(path), "--no-matrix"])
    assert checked.exit_code == 0, checked.output
    assert "sweep: 1 run, all valid" in checked.output
    done = runner.invoke(
        app, ["sweep", str(path), "-o", str(tmp_path / "o"), "-q", "--workers", "1"]
    )
    assert done.exit_code == 0, done.output
    assert "1 run (1 completed; 0 skipped" in done.stdout
    assert not re.search(r"\b1 runs\b", done.output)


def test_optimize_names_generations_as_history_csv_does(tmp_path, single_joint_yaml) -> None:
    data = yaml.safe_load(single_joint_yaml.read_text())
    data["model"] = str((single_joint_yaml.parent / data["model"]).resolve())
    data["duration_s"] = 2.0
    data["optimize"] = {
        "parameters": {"neuron.w_s": [0.0, 1.0]},
        "objective": {"maximize": "joint_amplitude_deg.hinge"},
        "method": {"population": 4, "seed": 1},
        "budget": {"generations": 3},
    }
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(data))
    out = tmp_path / "o"
    done = runner.invoke(app, ["optimize", str(path), "-o", str(out), "--workers", "1"])
    assert done.exit_code == 0, done.output
    assert "3 generations x 4 candidates x 1 seed of 2 s (1 parameter)" in done.stderr
    progress = [ln for ln in done.stderr.splitlines() if ln.startswith("generation ")]
    assert len(progress) == 3
    history = list(csv.DictReader((out / "history.csv").open()))
    best_row = max(history, key=lambda r: float(r["score"]))
    for i, line in enumerate(progress):
        match = re.match(
            r"generation (\d+) done \((\d+) of 3\): best \S+ \(generation (\d+), candidate (\d+)\)",
            line,
        )
        assert match is not None, line
        index, count, best = (int(match.group(k)) for k in (1, 2, 3))
        assert (index, count) == (i, i + 1)  # the index as in history.csv, the count from 1
        assert best <= index
    match = re.search(r"at generation (\d+), candidate (\d+)", done.stdout)
    assert match is not None, done.stdout
    assert (match.group(1), match.group(2)) == (best_row["generation"], best_row["candidate"])
    assert progress[-1].split("(generation ")[1].startswith(f"{best_row['generation']},")


# ------------------------------------------------------------------------------ tables


def _right_edges(header: str) -> list[int]:
    """Where each column title of a table header ends (titles are 2+ blanks apart)."""
    return [m.end() for m in re.finditer(r"\S+(?: \S+)*", header)]


def test_the_per_leg_table_lines_up_under_its_header(tmp_path, hexapod_yaml) -> None:
    log = tmp_path / "h.mcap"
    done = runner.invoke(
        app, ["simulate", str(hexapod_yaml), "-o", str(log), "-q", "--duration", "4"]
    )
    assert done.exit_code == 0, done.output
    result = runner.invoke(app, ["analyze", str(log), "--no-figures", "-o", str(tmp_path / "a")])
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.startswith("leg ") and "PLV" in ln)
    header, rows = lines[start], lines[start + 1 : start + 7]
    assert [r.split()[0] for r in rows] == ["L1", "L2", "L3", "R1", "R2", "R3"]
    edges = _right_edges(header)
    assert len(edges) == 5
    for row in rows:
        # every number ends where its column title ends
        assert _right_edges(row)[1:] == edges[1:], (header, row)


def test_columns_aligns_numbers_right_and_names_left() -> None:
    from musclerun.analysis.columns import columns

    lines = columns(
        ["name", "x[m]", "note"], [["a", "1.5", "ok"], ["long_name", "-12.25", "-"]], left=(0, 2)
    )
    assert lines == [
        "name         x[m]  note",
        "a             1.5  ok",
        "long_name  -12.25  -",
    ]
    with pytest.raises(ValueError, match="2 cells"):
        columns(["a", "b", "c"], [["1", "2"]])
