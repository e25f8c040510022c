"""The 3D scene added to a finished log (``musclerun scene``, musclerun.scene_after), and the
runs of sweeps and searches that leave it out unless asked.

Real runs, real MCAP files, read back with the mcap library's own reader: a log that gets
its scene afterwards holds the same /scene and /tf messages, byte for byte with the same
times and sequence numbers, as the run that wrote them while it stepped.
"""

from __future__ import annotations

import hashlib
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import yaml
from mcap.reader import make_reader
from mcap.writer import Writer

from musclerun.config import load_experiment
from musclerun.expand import resolve
from musclerun.optimize import expand_search, run_search
from musclerun.record import read_log
from musclerun.scene_after import add_scene, default_scene_rate_hz
from musclerun.simulate import simulate
from musclerun.sweep import ExecutorChoice, expand_study, run_sweep

ROOT = Path(__file__).resolve().parents[1]
HEXAPOD = ROOT / "experiments" / "hexapod_tripod.yaml"
SINGLE_JOINT = ROOT / "experiments" / "single_joint.yaml"
SCENE = ("/scene", "/tf")


def _simulate(yaml_path: Path, out: Path, *overrides: str) -> Path:
    simulate(resolve(load_experiment(yaml_path, list(overrides)), yaml_path), out)
    return out


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "musclerun.cli", *args], capture_output=True, text=True, timeout=120
    )


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _content(path: Path) -> dict[str, Any]:
    """Everything a log holds but its chunk layout, read with the mcap library: per topic
    the channel (id, encoding, metadata, schema) and the messages (sequence, log time,
    publish time, data) in order; the metadata records and attachments in order."""
    with path.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        channels = {}
        for c in summary.channels.values():
            s = summary.schemas[c.schema_id]
            channels[c.topic] = (c.id, c.message_encoding, dict(c.metadata), s.name, s.data)
        messages: dict[str, list[tuple[int, int, int, bytes]]] = {t: [] for t in channels}
        for _, channel, m in reader.iter_messages(log_time_order=False):
            messages[channel.topic].append((m.sequence, m.log_time, m.publish_time, m.data))
        metadata = [(m.name, dict(m.metadata)) for m in reader.iter_metadata()]
        attachments = [
            (a.name, a.media_type, a.log_time, a.create_time, a.data)
            for a in reader.iter_attachments()
        ]
    return {
        "channels": channels,
        "messages": messages,
        "metadata": metadata,
        "attachments": attachments,
    }


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """A 3 s hexapod run with the default scene, the same run without, and that run with
    the scene added by ``musclerun scene -o``."""
    folder = tmp_path_factory.mktemp("scene_after")
    with_scene = _simulate(HEXAPOD, folder / "with.mcap", "duration_s=3")
    without = _simulate(HEXAPOD, folder / "without.mcap", "duration_s=3", "log.scene_rate_hz=0")
    before = _sha(without)
    proc = _cli("scene", str(without), "-o", str(folder / "added.mcap"))
    assert proc.returncode == 0, proc.stderr
    assert "150 /tf messages at 50 Hz" in proc.stdout
    assert _sha(without) == before  # -o leaves the log as it was
    return {"with": with_scene, "without": without, "added": folder / "added.mcap"}


def test_the_added_scene_is_byte_for_byte_what_the_run_wrote(logs: dict[str, Path]) -> None:
    run, added = _content(logs["with"]), _content(logs["added"])
    assert len(run["messages"]["/tf"]) == 150  # 3 s at 50 Hz
    for topic in SCENE:
        assert added["channels"][topic] == run["channels"][topic]  # same ids, schemas
        assert added["messages"][topic] == run["messages"][topic]  # data, times, sequence


def test_everything_else_stays_as_the_log_had_it(logs: dict[str, Path]) -> None:
    without, added, run = (_content(logs[k]) for k in ("without", "added", "with"))
    assert list(added["channels"]) == [*without["channels"], *SCENE]
    for topic, channel in without["channels"].items():
        assert added["channels"][topic] == channel
        assert added["messages"][topic] == without["messages"][topic]
        assert added["messages"][topic] == run["messages"][topic]  # the run did the same
    assert added["metadata"] == without["metadata"]
    assert added["attachments"] == without["attachments"]
    # and the musclerun reader reads the same streams
    a, b = read_log(logs["added"]), read_log(logs["without"])
    assert sorted(a.streams) == sorted(b.streams)
    for topic, stream in b.streams.items():
        assert a.streams[topic].time_s.tobytes() == stream.time_s.tobytes()
        for name, values in stream.fields.items():
            assert a.streams[topic].fields[name].tobytes() == values.tobytes()


def test_without_output_the_log_itself_gets_the_scene(logs: dict[str, Path], tmp_path) -> None:
    log = tmp_path / "run.mcap"
    shutil.copyfile(logs["without"], log)
    proc = _cli("scene", str(log))
    assert proc.returncode == 0, proc.stderr
    assert _content(log) == _content(logs["added"])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.mcap"]  # no temporary left


def test_another_rate_is_what_a_run_at_that_rate_writes(logs: dict[str, Path], tmp_path) -> None:
    run = _simulate(HEXAPOD, tmp_path / "25.mcap", "duration_s=3", "log.scene_rate_hz=25")
    added = add_scene(logs["without"], tmp_path / "added25.mcap", rate_hz=25)
    assert (added.rate_hz, added.tf_messages) == (25.0, 75)
    a, b = _content(run), _content(added.path)
    for topic in SCENE:
        assert a["messages"][topic] == b["messages"][topic]
    assert default_scene_rate_hz() == 50.0  # what a run uses


def _one_line_error(proc: subprocess.CompletedProcess[str], *needles: str) -> str:
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, proc.stderr
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


@pytest.fixture(scope="module")
def refused(tmp_path_factory: pytest.TempPathFactory, logs: dict[str, Path]) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("refused")
    box = "environment.obstacles=[{kind: box, distance_m: 0.2}]"
    unfinished = folder / "unfinished.mcap"
    unfinished.write_bytes(logs["without"].read_bytes()[:200_000])
    return {
        "with": logs["with"],
        "without": logs["without"],
        "single_joint": _simulate(SINGLE_JOINT, folder / "sj.mcap", "duration_s=0.5"),
        "box": _simulate(
            HEXAPOD, folder / "box.mcap", "duration_s=0.5", "log.scene_rate_hz=0", box
        ),
        "unfinished": unfinished,
    }


@pytest.mark.parametrize(
    ("log", "args", "needles"),
    [
        ("with", [], ["has a 3D scene already", "/scene, /tf"]),
        ("single_joint", [], ["no free body"]),
        ("box", [], ["musclerun_obstacle_0 (free joint)", "not in the log"]),
        ("without", ["--rate", "30"], ["--rate 30", "does not divide", "100 Hz", "50, 33.3333"]),
        ("without", ["--rate", "200"], ["--rate 200", "does not divide"]),
        ("without", ["--rate", "0"], ["--rate 0", "> 0 Hz"]),
        ("unfinished", [], ["unfinished log", "valid: a complete log"]),
    ],
)
def test_a_log_that_cannot_get_a_scene_is_one_line_and_stays(
    refused: dict[str, Path], log: str, args: list[str], needles: list[str]
) -> None:
    path = refused[log]
    before, listing = _sha(path), sorted(path.parent.iterdir())
    _one_line_error(_cli("scene", str(path), *args), str(path), *needles)
    assert _sha(path) == before
    assert sorted(path.parent.iterdir()) == listing  # no temporary file left


def test_an_error_while_copying_leaves_the_log_as_it_was(logs: dict[str, Path], tmp_path) -> None:
    """A log re-saved by another program (sequence numbers from 0): refused in the middle of
    the copy, after the temporary file was begun; the log is untouched and nothing is left."""
    source = _content(logs["without"])
    log = tmp_path / "resaved.mcap"
    with log.open("wb") as f:
        writer = Writer(f)
        writer.start()
        schemas: dict[tuple[str, bytes], int] = {}
        ids = {}
        for topic, (_, encoding, metadata, name, data) in source["channels"].items():
            sid = schemas.setdefault((name, data), writer.register_schema(name, "ros2msg", data))
            ids[topic] = writer.register_channel(topic, encoding, sid, metadata)
        for name, metadata in source["metadata"]:
            writer.add_metadata(name, metadata)
        for name, media_type, log_time, create_time, data in source["attachments"]:
            writer.add_attachment(create_time, log_time, name, media_type, data)
        for topic, messages in source["messages"].items():
            for seq, log_time, publish_time, data in messages:
                writer.add_message(ids[topic], log_time, data, publish_time, seq - 1)
        writer.finish()
    before = _sha(log)
    _one_line_error(_cli("scene", str(log)), str(log), "sequence 0")
    assert _sha(log) == before
    assert [p.name for p in tmp_path.iterdir()] == ["resaved.mcap"]


# --------------------------------------------------------------------------------------
# sweeps and searches: no scene unless asked
# --------------------------------------------------------------------------------------


def _study(tmp_path: Path, **log: Any) -> Path:
    data = yaml.safe_load(HEXAPOD.read_text())
    data["model"] = str(ROOT / "models" / "hexapod.xml")
    data["duration_s"] = 1.0
    if log:
        data["log"] = {**data.get("log", {}), **log}
    data["sweep"] = {"seeds": [0]}
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_a_sweep_logs_the_scene_only_when_asked(tmp_path) -> None:
    assert load_experiment(HEXAPOD).log.scene_rate_hz == 50.0  # a single run keeps it
    plain = _study(tmp_path)
    (run,) = expand_study(plain).runs
    assert run.experiment.log.scene_rate_hz == 0.0
    (run,) = expand_study(plain, ["log.scene_rate_hz=50"]).runs
    assert run.experiment.log.scene_rate_hz == 50.0
    (run,) = expand_study(_study(tmp_path, scene_rate_hz=20.0)).runs
    assert run.experiment.log.scene_rate_hz == 20.0
    (run,) = expand_study(_study(tmp_path, rate_hz=50.0)).runs  # log set, scene not
    assert run.experiment.log.scene_rate_hz == 0.0


def test_a_sweep_run_gets_its_scene_afterwards(tmp_path) -> None:
    result = run_sweep(
        expand_study(_study(tmp_path)), tmp_path / "out", executor=ExecutorChoice(workers=1)
    )
    assert result.ok
    log = tmp_path / "out" / "seed=0" / "log.mcap"
    assert not set(SCENE) & set(_content(log)["channels"])
    single = _simulate(HEXAPOD, tmp_path / "single.mcap", "duration_s=1")
    added = add_scene(log)
    assert added.path == log and added.tf_messages == 50
    a, b = _content(log), _content(single)
    for topic in SCENE:
        assert a["messages"][topic] == b["messages"][topic]


def test_a_search_logs_no_scene(tmp_path) -> None:
    data = yaml.safe_load((ROOT / "experiments" / "search_tripod.yaml").read_text())
    data["model"] = str(ROOT / "models" / "hexapod.xml")
    data["optimize"].update(
        seeds=[0],
        duration_s=1.0,
        method={"name": "cmaes", "population": 2, "sigma0": 0.25, "seed": 0},
        budget={"generations": 1},
    )
    path = tmp_path / "search.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    run_search(
        expand_search(path), tmp_path / "out", executor=ExecutorChoice(workers=1), keep_logs=True
    )
    found = sorted((tmp_path / "out").rglob("log.mcap"))
    assert len(found) == 2
    for log in found:
        assert "/body" in _content(log)["channels"]
        assert not set(SCENE) & set(_content(log)["channels"])
