"""A run is reproducible from its log alone: overrides, effective experiment, model, rerun."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader

from musclerun.record import read_log

ROOT = Path(__file__).resolve().parents[1]


def _cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "musclerun.cli", *args],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=cwd,
    )


def _messages(path: Path) -> dict[str, list[tuple[int, bytes]]]:
    """Every message of every channel: topic -> [(log time ns, payload bytes)]."""
    out: dict[str, list[tuple[int, bytes]]] = {}
    with path.open("rb") as f:
        for _schema, channel, message in make_reader(f).iter_messages():
            out.setdefault(channel.topic, []).append((message.log_time, bytes(message.data)))
    return out


@pytest.fixture
def workspace(tmp_path: Path) -> Path:
    """A private copy of the experiments and models (the test deletes them)."""
    shutil.copytree(ROOT / "experiments", tmp_path / "experiments")
    shutil.copytree(ROOT / "models", tmp_path / "models")
    return tmp_path


def _simulate_hexapod(workspace: Path) -> Path:
    log = workspace / "run.mcap"
    proc = _cli(
        "simulate",
        "experiments/hexapod_tripod.yaml",
        "-o",
        str(log),
        "--set",
        "neuron.w_s=0.7",
        "--set",
        "coupling.alpha=0.18",
        "--seed",
        "3",
        "--duration",
        "3",
        "-q",
        cwd=workspace,
    )
    assert proc.returncode == 0, proc.stderr
    return log


def test_rerun_from_log_alone_is_identical(workspace: Path, tmp_path_factory) -> None:
    log = _simulate_hexapod(workspace)
    # the original experiment file and model are gone, and the rerun runs elsewhere
    shutil.rmtree(workspace / "experiments")
    shutil.rmtree(workspace / "models")
    elsewhere = tmp_path_factory.mktemp("elsewhere")
    proc = _cli("rerun", str(log), "-o", "again.mcap", "-q", cwd=elsewhere)
    assert proc.returncode == 0, proc.stderr
    original, again = _messages(log), _messages(elsewhere / "again.mcap")
    assert set(original) == set(again)
    assert {"/neurons", "/muscles", "/joints", "/legs", "/body", "/contacts"} <= set(original)
    for topic, messages in original.items():
        assert messages == again[topic], f"{topic} differs"


def test_log_records_overrides_seed_and_effective_experiment(workspace: Path) -> None:
    log = _simulate_hexapod(workspace)
    meta = read_log(log, topics=[]).metadata["musclerun.experiment"]
    overrides = json.loads(meta["overrides"])
    assert overrides == {"neuron.w_s": 0.7, "coupling.alpha": 0.18, "seed": 3, "duration_s": 3}
    assert meta["seed"] == "3"
    assert meta["run_id"] == "neuron.w_s=0.7,coupling.alpha=0.18,seed=3,duration_s=3"
    exp = json.loads(meta["json"])
    assert exp["neuron"]["w_s"] == 0.7 and exp["seed"] == 3 and exp["duration_s"] == 3
    attached = read_log(log, topics=[]).attachments
    effective = yaml.safe_load(attached["experiment.yaml"])
    assert effective["model"] == "model.xml"
    assert effective["neuron"]["w_s"] == 0.7 and effective["coupling"]["alpha"] == 0.18
    assert effective["seed"] == 3
    source = (workspace / "experiments" / "hexapod_tripod.yaml").read_bytes()
    assert attached["source.yaml"] == source
    assert attached["model.xml"] == (workspace / "models" / "hexapod.xml").read_bytes()


def test_extracted_attachments_are_a_runnable_experiment(workspace: Path, tmp_path) -> None:
    log = _simulate_hexapod(workspace)
    attached = read_log(log, topics=[]).attachments
    folder = tmp_path / "extracted"
    folder.mkdir()
    (folder / "experiment.yaml").write_bytes(attached["experiment.yaml"])
    (folder / "model.xml").write_bytes(attached["model.xml"])
    proc = _cli("simulate", "experiment.yaml", "-o", "x.mcap", "-q", cwd=folder)
    assert proc.returncode == 0, proc.stderr
    original, extracted = _messages(log), _messages(folder / "x.mcap")
    for topic in ("/neurons", "/muscles", "/legs", "/body", "/contacts"):
        assert original[topic] == extracted[topic], topic


def test_rerun_with_set_changes_the_run_and_merges_overrides(workspace: Path) -> None:
    log = _simulate_hexapod(workspace)
    out = workspace / "changed.mcap"
    proc = _cli(
        "rerun", str(log), "-o", str(out), "--set", "neuron.w_s=0.5", "--duration", "1", "-q"
    )
    assert proc.returncode == 0, proc.stderr
    meta = read_log(out, topics=[]).metadata["musclerun.experiment"]
    assert json.loads(meta["overrides"]) == {
        "neuron.w_s": 0.5,
        "coupling.alpha": 0.18,
        "seed": 3,
        "duration_s": 1,
    }
    original, changed = read_log(log).stream("/neurons"), read_log(out).stream("/neurons")
    assert changed.time_s[-1] < 1.0 < original.time_s[-1]
    n = len(changed.time_s)
    assert (original.fields["x"][:n] != changed.fields["x"]).any()


def test_info_shows_overrides_and_version(workspace: Path) -> None:
    log = _simulate_hexapod(workspace)
    proc = _cli("info", str(log))
    assert proc.returncode == 0, proc.stderr
    assert "overrides: neuron.w_s=0.7, coupling.alpha=0.18, seed=3, duration_s=3" in proc.stdout
    import musclerun

    version = _cli("--version")
    assert (
        version.returncode == 0 and version.stdout.strip() == f"musclerun {musclerun.__version__}"
    )


def test_rerun_errors_are_one_line(workspace: Path) -> None:
    log = _simulate_hexapod(workspace)
    for args, needle in (
        (("rerun", str(log), "-o", str(log)), "names the log being rerun"),
        (("rerun", str(workspace / "missing.mcap")), "missing.mcap"),
        (("rerun", str(log), "--set", "neuron.w_z=1"), "neuron.w_z"),
        (("rerun", str(workspace / "experiments" / "single_joint.yaml")), "single_joint.yaml"),
        (("rerun", str(workspace / "experiments")), "is a folder"),
        (("rerun", str(log), "-o", str(workspace / "experiments")), "is a folder"),
        (("rerun", str(log), "-o", str(log / "x.mcap")), "is a file"),
    ):
        proc = _cli(*args)
        assert proc.returncode == 2, (args, proc.stderr)
        assert "Traceback" not in proc.stderr
        lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
        assert len(lines) == 1 and needle in lines[0], (args, proc.stderr)


def test_sweep_run_logs_carry_the_effective_experiment(tmp_path: Path) -> None:
    data = yaml.safe_load((ROOT / "experiments" / "single_joint.yaml").read_text())
    data["model"] = str((ROOT / "models" / "single_joint.xml").resolve())
    data["duration_s"] = 0.5
    data["sweep"] = {"grid": {"neuron.w_s": [0.5, 1.25]}}
    study = tmp_path / "study.yaml"
    study.write_text(yaml.safe_dump(data))
    proc = _cli("sweep", str(study), "-o", str(tmp_path / "out"), "--workers", "1", "-q")
    assert proc.returncode == 0, proc.stderr
    logs = sorted((tmp_path / "out").glob("*/log.mcap"))
    assert len(logs) == 2
    for log in logs:
        parsed = read_log(log, topics=[])
        meta = parsed.metadata["musclerun.experiment"]
        w_s = json.loads(meta["overrides"])["neuron.w_s"]
        assert yaml.safe_load(parsed.attachments["experiment.yaml"])["neuron"]["w_s"] == w_s
        again = tmp_path / f"{log.parent.name}.mcap"
        rerun = _cli("rerun", str(log), "-o", str(again), "-q")
        assert rerun.returncode == 0, rerun.stderr
        assert _messages(log) == _messages(again)


CUBE_OBJ = """\
v -0.01 -0.01 -0.01
v 0.01 -0.01 -0.01
v 0.01 0.01 -0.01
v -0.01 0.01 -0.01
v -0.01 -0.01 0.01
v 0.01 -0.01 0.01
v 0.01 0.01 0.01
v -0.01 0.01 0.01
f 1 2 3
f 1 3 4
f 5 6 7
f 5 7 8
f 1 2 6
f 1 6 5
f 2 3 7
f 2 7 6
f 3 4 8
f 3 8 7
f 4 1 5
f 4 5 8
"""  # a 2 cm cube


def test_model_with_include_and_mesh_is_rebuilt_from_the_log(tmp_path: Path) -> None:
    """A model split over files (an <include>, a mesh in meshdir) travels inside its log."""
    folder = tmp_path / "robot"
    (folder / "meshes").mkdir(parents=True)
    (folder / "meshes" / "block.obj").write_text(CUBE_OBJ)
    xml = (ROOT / "models" / "single_joint.xml").read_text()
    xml = xml.replace(
        '<compiler angle="degree" autolimits="true"/>',
        '<compiler angle="degree" autolimits="true" meshdir="meshes"/>',
    )
    xml = xml.replace("<asset>", '<asset>\n    <mesh name="block" file="block.obj"/>')
    floor = next(line for line in xml.splitlines() if 'name="floor"' in line)
    (folder / "floor.xml").write_text(f"<mujoco>\n{floor}\n</mujoco>\n")
    xml = xml.replace(floor, '    <include file="floor.xml"/>')
    xml = xml.replace(
        '<site name="tip" pos="0.1 0 0"/>',
        '<site name="tip" pos="0.1 0 0"/>\n        '
        '<geom name="weight" type="mesh" mesh="block" pos="0.1 0 0" mass="0.02"/>',
    )
    (folder / "robot.xml").write_text(xml)
    exp = yaml.safe_load((ROOT / "experiments" / "single_joint.yaml").read_text())
    exp.update(model="robot/robot.xml", duration_s=1.0)
    (tmp_path / "exp.yaml").write_text(yaml.safe_dump(exp))
    proc = _cli("simulate", "exp.yaml", "-o", "a.mcap", "-q", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    attached = read_log(tmp_path / "a.mcap", topics=[]).attachments
    assert attached["assets/block.obj"] == CUBE_OBJ.encode()
    assert b"<include" not in attached["model.xml"] and b'name="floor"' in attached["model.xml"]
    shutil.rmtree(folder)
    proc = _cli("rerun", "a.mcap", "-o", "b.mcap", "-q", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert _messages(tmp_path / "a.mcap") == _messages(tmp_path / "b.mcap")
    # the video is rebuilt from the same model, mesh included
    proc = _cli("render", "a.mcap", "-o", "a.mp4", "--to", "0.2", "--fps", "10", "-q", cwd=tmp_path)
    if proc.returncode != 0 and "OpenGL" in proc.stderr:
        pytest.skip(f"no offscreen OpenGL: {proc.stderr.strip()}")
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "a.mp4").stat().st_size > 1000
