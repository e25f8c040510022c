"""Every bad file, path and value gives one line on stderr naming it, exit code 2, no traceback.

The cases run through the typer app (CliRunner, as the console script does); a few run the
real entry point in a subprocess. Each case names what the line must contain.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from mcap.writer import Writer
from typer.testing import CliRunner

from musclerun.cli import app

ROOT = Path(__file__).resolve().parents[1]
SINGLE_JOINT = ROOT / "experiments" / "single_joint.yaml"
HEXAPOD = ROOT / "experiments" / "hexapod_tripod.yaml"
runner = CliRunner()


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Good and bad inputs: an experiment, a log, its truncations, non-logs, a sweep folder."""
    tmp = tmp_path_factory.mktemp("inputs")
    data = yaml.safe_load(SINGLE_JOINT.read_text())
    data["model"] = str((SINGLE_JOINT.parent / data["model"]).resolve())
    data["duration_s"] = 1.0
    exp = tmp / "exp.yaml"
    exp.write_text(yaml.safe_dump(data, sort_keys=False))
    study_data = dict(data, sweep={"grid": {"neuron.w_s": [0.5, 1.0]}})
    study = tmp / "study.yaml"
    study.write_text(yaml.safe_dump(study_data, sort_keys=False))
    log = tmp / "run.mcap"
    done = runner.invoke(app, ["simulate", str(exp), "-o", str(log), "-q"])
    assert done.exit_code == 0, done.output
    sweep_dir = tmp / "sweep"
    done = runner.invoke(app, ["sweep", str(study), "-o", str(sweep_dir), "-q", "--workers", "1"])
    assert done.exit_code == 0, done.output
    raw = log.read_bytes()
    out = {"exp": exp, "study": study, "log": log, "sweep": sweep_dir}
    for name, content in {
        "trunc100.mcap": raw[:100],
        "empty.mcap": b"",
        "text.mcap": b"hello, not a log\n",
        "binary.yaml": b"\x89PNG\r\n\x1a\n\x00\xff\xfe",
        "latin1.yaml": "name: café\n".encode("latin-1"),
        "empty.yaml": b"",
        "list.yaml": b"- a\n- b\n",
        "afile": b"x",
    }.items():
        (tmp / name).write_bytes(content)
        out[name] = tmp / name
    (tmp / "adir.mcap").mkdir()
    out["adir.mcap"] = tmp / "adir.mcap"
    foreign = tmp / "foreign.mcap"
    with foreign.open("wb") as f:
        writer = Writer(f)
        writer.start()
        schema = writer.register_schema("x", "jsonschema", b"{}")
        channel = writer.register_channel("/foo", "json", schema)
        writer.add_message(channel, 0, b"{}", 0)
        writer.finish()
    out["foreign.mcap"] = foreign
    text = exp.read_text()
    for name, new in {
        "bool.yaml": text.replace("w_s: 1.0", "w_s: yes"),
        "dup.yaml": text + "seed: 3\n",
        "dupnested.yaml": text.replace("  w_s: 1.0\n", "  w_s: 1.0\n  w_s: 0.5\n"),
    }.items():
        assert new != text
        (tmp / name).write_text(new)
        out[name] = tmp / name
    (tmp / "emptysweep").mkdir()
    (tmp / "emptysweep" / "summary.csv").write_bytes(b"\xff\xfe\x00")
    out["badsummary"] = tmp / "emptysweep"
    out["tmp"] = tmp
    return out


def _args(template: list[str], files: dict[str, Path]) -> list[str]:
    out = []
    for arg in template:
        for name, path in files.items():
            arg = arg.replace("{" + name + "}", str(path))
        out.append(arg)
    return out


def _assert_one_line(result, *needles: str) -> str:  # noqa: ANN001 - click's Result
    assert result.exception is None or isinstance(result.exception, SystemExit), repr(
        result.exception
    )
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output
    lines = [ln for ln in result.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("error: ")
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


CASES = {
    # experiment files
    "exp: folder": (["validate", "{adir.mcap}"], ["adir.mcap", "is a folder"]),
    "exp: empty": (["simulate", "{empty.yaml}", "--no-log"], ["empty.yaml", "empty file"]),
    "exp: a list": (["validate", "{list.yaml}"], ["list.yaml", "got a list"]),
    "exp: binary": (["validate", "{binary.yaml}"], ["binary.yaml", "not a text file", "UTF-8"]),
    "exp: latin-1": (["sweep", "{latin1.yaml}"], ["latin1.yaml", "UTF-8"]),
    "exp: bool for a number": (
        ["simulate", "{bool.yaml}", "--no-log", "-q"],
        ["bool.yaml", "neuron.w_s", "boolean"],
    ),
    "exp: duplicate key": (
        ["validate", "{dup.yaml}"],
        ["dup.yaml", "line", "duplicate key 'seed'"],
    ),
    "exp: duplicate nested key": (
        ["validate", "{dupnested.yaml}"],
        ["dupnested.yaml", "duplicate key 'w_s'", "first given at line"],
    ),
    # values on the command line
    "--set without =": (
        ["validate", "{exp}", "--set", "neuron.w_s"],
        ["--set", "dotted.key=value"],
    ),
    "--set unknown key": (
        ["validate", "{exp}", "--set", "neuron.gain=1"],
        ["exp.yaml", "neuron.gain", "valid here"],
    ),
    "--set empty part": (["validate", "{exp}", "--set", "neuron..a=1"], ["empty part"]),
    "--set bool": (["validate", "{exp}", "--set", "neuron.a=true"], ["neuron.a", "boolean"]),
    "--set list index out of range": (
        ["validate", "{exp}", "--set", "coupling.extra.2.weight=0.1"],
        ["coupling.extra", "0 entries"],
    ),
    "--set group by position": (
        ["validate", str(HEXAPOD), "--set", "coupling.groups.1.beta=0.2"],
        ["coupling.groups.1", "by its name", "coupling.groups.<name>.beta"],
    ),
    "--set unknown group": (
        ["validate", str(HEXAPOD), "--set", "coupling.groups.lateral.beta=0.2"],
        ["no entry named 'lateral'", "valid: ipsilateral, contralateral"],
    ),
    "--set duplicate group name": (
        ["validate", str(HEXAPOD), "--set", "coupling.groups.contralateral.name=ipsilateral"],
        ["'ipsilateral' is used twice"],
    ),
    "--seed -1": (["simulate", "{exp}", "--no-log", "--seed", "-1"], ["exp.yaml", "seed"]),
    "--duration 0": (["simulate", "{exp}", "--no-log", "--duration", "0"], ["duration_s"]),
    "--duration inf": (
        ["simulate", "{exp}", "--no-log", "--duration", "inf"],
        ["duration_s", "finite"],
    ),
    # simulate -o: a file
    "simulate -o folder": (
        ["simulate", "{exp}", "-q", "-o", "{adir.mcap}"],
        ["-o", "adir.mcap", "is a folder"],
    ),
    "simulate -o below a file": (
        ["simulate", "{exp}", "-q", "-o", "{afile}/x.mcap"],
        ["-o", "afile", "is a file, not a folder"],
    ),
    "simulate -o unwritable": (
        ["simulate", "{exp}", "-q", "-o", "/proc/musclerun-test/x.mcap"],
        ["-o", "/proc/musclerun-test"],
    ),
    # logs for info, analyze, render
    "info missing": (["info", "{tmp}/no.mcap"], ["no.mcap", "no such file"]),
    "info folder": (["info", "{adir.mcap}"], ["adir.mcap", "is a folder"]),
    "info empty": (["info", "{empty.mcap}"], ["empty.mcap", "empty file"]),
    "info not MCAP": (["info", "{text.mcap}"], ["text.mcap", "not an MCAP file"]),
    "info truncated to 100 bytes": (
        ["info", "{trunc100.mcap}"],
        ["trunc100.mcap", "unfinished MCAP file", "nothing"],
    ),
    "info foreign MCAP": (["info", "{foreign.mcap}"], ["foreign.mcap", "not a musclerun log"]),
    "info an experiment": (["info", "{exp}"], ["exp.yaml", "not an MCAP file"]),
    "analyze folder": (["analyze", "{adir.mcap}"], ["adir.mcap", "is a folder"]),
    "analyze empty": (["analyze", "{empty.mcap}"], ["empty.mcap", "empty file"]),
    "analyze truncated": (["analyze", "{trunc100.mcap}"], ["trunc100.mcap", "unfinished"]),
    "analyze foreign": (["analyze", "{foreign.mcap}"], ["foreign.mcap", "not a musclerun log"]),
    "render folder": (["render", "{adir.mcap}", "-q"], ["adir.mcap", "is a folder"]),
    "render empty": (["render", "{empty.mcap}", "-q"], ["empty.mcap", "empty file"]),
    "render truncated": (["render", "{trunc100.mcap}", "-q"], ["trunc100.mcap", "unfinished"]),
    "render foreign": (["render", "{foreign.mcap}", "-q"], ["foreign.mcap", "not a musclerun"]),
    # analyze -o: a folder
    "analyze -o file": (["analyze", "{log}", "-o", "{afile}"], ["-o", "afile", "is a file"]),
    "analyze -o below a file": (
        ["analyze", "{log}", "-o", "{afile}/sub"],
        ["-o", "afile", "is a file, not a folder"],
    ),
    "analyze -o unwritable": (
        ["analyze", "{log}", "-o", "/proc/musclerun-test"],
        ["-o", "/proc/musclerun-test", "cannot"],
    ),
    "analyze --format empty": (
        ["analyze", "{log}", "--format", ""],
        ["--format", "no format given", "png, svg, pdf"],
    ),
    "analyze --format jpg": (["analyze", "{log}", "--format", "jpg"], ["'jpg'", "png, svg, pdf"]),
    "analyze --from after --to": (
        ["analyze", "{log}", "--no-figures", "--from", "0.8", "--to", "0.5"],
        ["run.mcap", "--from 0.8 s is not before --to 0.5 s"],
    ),
    "analyze --from beyond the end": (
        ["analyze", "{log}", "--no-figures", "--from", "100"],
        ["run.mcap", "after the end of the log", "0 .. 0.99 s"],
    ),
    "analyze --to before the start": (
        ["analyze", "{log}", "--no-figures", "--to", "-1"],
        ["before the start of the log"],
    ),
    "analyze --from nan": (["analyze", "{log}", "--from", "nan"], ["--from nan", "finite"]),
    # render -o: a file
    "render -o folder": (["render", "{log}", "-q", "-o", "{adir.mcap}"], ["-o", "is a folder"]),
    "render -o below a file": (
        ["render", "{log}", "-q", "-o", "{afile}/v.mp4"],
        ["-o", "afile", "is a file, not a folder"],
    ),
    "render -o not mp4": (
        ["render", "{log}", "-q", "-o", "{tmp}/v.avi"],
        ["-o", "v.avi", "must end in .mp4"],
    ),
    "render --from after --to": (
        ["render", "{log}", "-q", "--from", "0.5", "--to", "0.2"],
        ["run.mcap", "--from 0.5 s is not before --to 0.2 s"],
    ),
    "render --from beyond the end": (
        ["render", "{log}", "-q", "--from", "50"],
        ["run.mcap", "after the end of the log"],
    ),
    "render --from nan": (["render", "{log}", "-q", "--from", "nan"], ["finite"]),
    "render --fps 0": (["render", "{log}", "-q", "--fps", "0"], ["musclerun render", "--fps"]),
    "render --size abc": (["render", "{log}", "-q", "--size", "abc"], ["--size", "WIDTHxHEIGHT"]),
    # sweep -o: a folder
    "sweep -o file": (["sweep", "{study}", "-q", "-o", "{afile}"], ["-o", "afile", "is a file"]),
    "sweep -o below a file": (
        ["sweep", "{study}", "-q", "-o", "{afile}/sub"],
        ["-o", "afile", "is a file, not a folder"],
    ),
    "sweep -o unwritable": (
        ["sweep", "{study}", "-q", "-o", "/proc/musclerun-test"],
        ["-o", "/proc/musclerun-test", "cannot"],
    ),
    "sweep --workers 0": (["sweep", "{study}", "--workers", "0"], ["--workers"]),
    "sweep other settings": (
        ["sweep", "{study}", "-q", "-o", "{sweep}", "--set", "duration_s=0.5"],
        ["sweep", "other settings", "duration_s", "--force"],
    ),
    "sweep --set unknown swept key": (
        ["sweep", "{study}", "-q", "--set", "sweep.grid.neuron.w_q=[1, 2]"],
        ["sweep.grid.neuron.w_q", "unknown key"],
    ),
    "simulate a sweep file": (["simulate", "{study}", "--no-log"], ["study.yaml", "sweep"]),
    # plot-sweep
    "plot-sweep missing folder": (
        ["plot-sweep", "{tmp}/nope", "--x", "neuron.w_s", "--y", "seed", "--metric", "m"],
        ["nope", "no such folder"],
    ),
    "plot-sweep a file": (
        ["plot-sweep", "{afile}", "--x", "neuron.w_s", "--y", "seed", "--metric", "m"],
        ["afile", "not a folder"],
    ),
    "plot-sweep binary summary": (
        ["plot-sweep", "{badsummary}", "--x", "neuron.w_s", "--y", "seed", "--metric", "m"],
        ["summary.csv", "not a sweep summary"],
    ),
    "plot-sweep --format jpg": (
        ["plot-sweep", "{sweep}", "--x", "neuron.w_s", "--y", "seed", "--metric", "m", "--format",
         "jpg"],
        ["--format", "'jpg'", "png, svg, pdf"],
    ),
    "plot-sweep --format empty": (
        ["plot-sweep", "{sweep}", "--x", "neuron.w_s", "--y", "seed", "--metric", "m", "--format",
         ""],
        ["--format", "no format given"],
    ),
    "plot-sweep -o folder": (
        ["plot-sweep", "{sweep}", "--x", "neuron.w_s", "--y", "seed",
         "--metric", "joint_amplitude_deg.hinge", "-o", "{adir.mcap}"],
        ["-o", "is a folder"],
    ),
    "plot-sweep -o below a file": (
        ["plot-sweep", "{sweep}", "--x", "neuron.w_s", "--y", "seed",
         "--metric", "joint_amplitude_deg.hinge", "-o", "{afile}/map"],
        ["-o", "afile", "is a file, not a folder"],
    ),
    "plot-sweep -o with suffix": (
        ["plot-sweep", "{sweep}", "--x", "neuron.w_s", "--y", "seed",
         "--metric", "joint_amplitude_deg.hinge", "-o", "{tmp}/map.png"],
        ["-o", "without suffix"],
    ),
    "plot-sweep unknown column": (
        ["plot-sweep", "{sweep}", "--x", "neuron.w_q", "--y", "seed", "--metric", "m"],
        ["summary.csv", "no column 'neuron.w_q'"],
    ),
}  # fmt: skip


@pytest.mark.parametrize("case", list(CASES), ids=list(CASES))
def test_bad_input_gives_one_line(files: dict[str, Path], case: str) -> None:
    template, needles = CASES[case]
    result = runner.invoke(app, _args(template, files))
    _assert_one_line(result, *needles)


def test_nothing_is_written_for_a_refused_sweep(files: dict[str, Path]) -> None:
    before = (files["sweep"] / "summary.csv").read_bytes()
    result = runner.invoke(
        app, ["sweep", str(files["study"]), "-q", "-o", str(files["sweep"]), "--set", "seed=4"]
    )
    _assert_one_line(result, "other settings", "seed")
    assert (files["sweep"] / "summary.csv").read_bytes() == before


def test_force_runs_into_a_folder_of_other_settings(files: dict[str, Path], tmp_path) -> None:
    import shutil

    folder = tmp_path / "sweep"
    shutil.copytree(files["sweep"], folder)
    args = ["sweep", str(files["study"]), "-q", "-o", str(folder), "--set", "duration_s=0.5"]
    assert runner.invoke(app, args).exit_code == 2
    result = runner.invoke(app, [*args, "--force"])
    assert result.exit_code == 0, result.output
    assert "duration_s: 0.5" in (folder / "sweep.yaml").read_text()


def test_ints_are_numbers_and_exponents_are_floats(files: dict[str, Path], tmp_path) -> None:
    result = runner.invoke(
        app, ["validate", str(files["exp"]), "--set", "neuron.w_s=1", "--set", "muscle.K_s_N=2e2"]
    )
    assert result.exit_code == 0, result.output


def _entry_point(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "musclerun.cli", *args], capture_output=True, text=True, timeout=120
    )


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (["simulate"], ["musclerun simulate", "Missing argument"]),
        (["simulate", "x.yaml", "--bogus"], ["No such option: --bogus", "--help"]),
        (["simulate", "x.yaml", "--seed", "abc"], ["--seed", "valid integer"]),
        (["analyze", "{binary}"], ["not an MCAP file"]),
        (["validate", "{binary}"], ["not a text file"]),
    ],
)
def test_entry_point_prints_one_line(files: dict[str, Path], args, needles) -> None:
    proc = _entry_point(*_args(args, {"binary": files["binary.yaml"]}))
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr + proc.stdout
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), proc.stderr
    for needle in needles:
        assert needle in lines[0]
