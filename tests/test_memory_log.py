"""A sweep run's analysis reads the log as the run kept it in memory: the same streams bit for
bit as reading the finished file back, so the same metrics (real runs, real files)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from musclerun.analysis import analyze, analyze_log
from musclerun.expand import resolve
from musclerun.record import Log, LogWriter, StreamSpec, read_log
from musclerun.simulate import simulate
from musclerun.sweep import expand_study, run_task, sweep_task

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")  # short runs: unreliable gaits

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"

# (study file, --set assignments): a hexapod and a quadruped walking, a push and a leg loss
CASES = {
    "hexapod": ("hexapod_tripod.yaml", ["duration_s=3"]),
    "quadruped": ("quadruped_trot.yaml", ["duration_s=3"]),
    "push": (
        "study_robustness_push.yaml",
        ["duration_s=5", "environment.pushes.0.time_s=3.5", "sweep.seeds=1"],
    ),
    "leg_loss": (
        "study_robustness_leg_loss.yaml",
        ["duration_s=4", "environment.damage.0.time_s=2.5", "sweep.seeds=1"],
    ),
}


def _bits(a: np.ndarray) -> np.ndarray:
    """The float64 values as their bit patterns (NaN payloads and -0.0 compared too)."""
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


def assert_same_log(kept: Log, read: Log) -> None:
    """Every stream (names, units, times, fields), the metadata and attachments are equal,
    the arrays bit for bit."""
    assert kept.path == read.path
    assert kept.complete and read.complete
    assert list(kept.streams) == list(read.streams)
    for topic, s in read.streams.items():
        k = kept.streams[topic]
        assert (k.topic, k.names, k.units) == (s.topic, s.names, s.units), topic
        assert list(k.fields) == list(s.fields), topic
        np.testing.assert_array_equal(_bits(k.time_s), _bits(s.time_s), err_msg=topic)
        for name, values in s.fields.items():
            assert k.fields[name].shape == values.shape, (topic, name)
            assert k.fields[name].dtype == values.dtype == np.float64, (topic, name)
            np.testing.assert_array_equal(
                _bits(k.fields[name]), _bits(values), err_msg=f"{topic}.{name}"
            )
    assert kept.metadata == read.metadata
    assert kept.attachments == read.attachments


@pytest.mark.parametrize("case", list(CASES))
def test_a_sweep_runs_metrics_from_memory_are_those_of_its_log(case: str, tmp_path) -> None:
    """run_task analyses the log it kept in memory; the metrics equal the analysis of its
    log file read back (JSON equality), and the kept streams equal the file's bit for bit."""
    name, sets = CASES[case]
    study = expand_study(EXPERIMENTS / name, sets)
    spec = study.runs[0]
    task = sweep_task(study, spec, tmp_path / "sweep", analyze=True)
    record = run_task(task)
    assert record["status"] == "completed", record["error"]
    log_path = Path(task["run_dir"]) / "log.mcap"
    from_file = analyze_log(log_path, write=False).metrics
    assert json.dumps(record["metrics"], sort_keys=True) == json.dumps(from_file, sort_keys=True)
    metrics_file = json.loads((Path(task["run_dir"]) / "metrics.json").read_text())
    assert metrics_file == from_file

    run = resolve(spec.experiment, task["source"])
    again = tmp_path / "again.mcap"
    result = simulate(run, again, sync_log=False, keep_log=True)
    assert result.log is not None
    assert_same_log(result.log, read_log(again))
    from_memory = analyze(result.log, write=False).metrics
    assert json.dumps(from_memory, sort_keys=True) == json.dumps(
        analyze_log(again, write=False).metrics, sort_keys=True
    )
    if case in ("push", "leg_loss"):  # the event is in the log the analysis reads
        assert "musclerun.events" in result.log.metadata


def test_simulate_keeps_no_log_unless_asked(tmp_path) -> None:
    study = expand_study(EXPERIMENTS / "hexapod_tripod.yaml", ["duration_s=0.5"])
    run = resolve(study.runs[0].experiment, "hexapod")
    assert simulate(run, tmp_path / "a.mcap", sync_log=False).log is None


@pytest.mark.parametrize("background", [False, True])
def test_kept_log_of_a_writer_is_read_log_of_its_file(background: bool, tmp_path) -> None:
    """Messages written one by one and in blocks, over several chunks and spilled buffers,
    out of time order, NaN and -0.0 included: kept_log() is read_log() of the file."""
    specs = [
        StreamSpec("/a", "test/msg/A", (("x", 3), ("y", 1)), ("p", "q", "r"), {"x": "m"}),
        StreamSpec("/b", "test/msg/B", (("z", 2),)),
        StreamSpec("/empty", "test/msg/E", (("w", 4),)),
    ]
    rng = np.random.default_rng(0)
    path = tmp_path / "log.mcap"
    with LogWriter(
        path,
        specs,
        flush_interval_messages=300,
        chunk_size=20_000,
        background=background,
        keep=True,
    ) as writer:
        writer.add_metadata("meta", {"k": "v"})
        writer.add_attachment("model.xml", b"<mujoco/>", "application/xml")
        for k in range(700):
            x = rng.standard_normal(3)
            if k == 5:
                x[:] = [np.nan, -0.0, np.inf]
            writer.write("/a", (k * 7919) % 1000 * 1000, [x, rng.standard_normal(1)])
        times = np.arange(1000, dtype=np.uint64) * np.uint64(1_000_000)
        writer.write_block("/b", times, [rng.standard_normal((1000, 2))])
        writer.add_metadata("meta", {"k": "again"})  # of equal names, the last one
        with pytest.raises(ValueError, match="not finished"):
            writer.kept_log()
    assert_same_log(writer.kept_log(), read_log(path))


def test_kept_log_needs_keep(tmp_path) -> None:
    spec = StreamSpec("/a", "test/msg/A", (("x", 1),))
    with LogWriter(tmp_path / "log.mcap", [spec]) as writer:
        writer.write("/a", 0, [np.zeros(1)])
    with pytest.raises(ValueError, match="keep=False"):
        writer.kept_log()
