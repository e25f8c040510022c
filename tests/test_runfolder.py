"""The run folder shared by sweeps and searches: atomic writes, the config hash, run records,
what a folder holds, and the refusal of a folder made with other settings."""

from __future__ import annotations

import ast
import json
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from musclerun import runfolder as rf
from musclerun import sweep as sw
from musclerun.errors import PathError

ROOT = Path(__file__).resolve().parents[1]
SINGLE_JOINT = ROOT / "experiments" / "single_joint.yaml"


def experiment_json(model: Path, **changes: object) -> dict[str, object]:
    """The single joint's experiment as a task holds it, with ``changes`` at the top."""
    data = yaml.safe_load(SINGLE_JOINT.read_text())
    data["model"] = str(model)
    data.update(changes)
    return data


def task_of(run_dir: Path, sha: str = "0" * 64) -> dict[str, object]:
    return {
        "run_id": "neuron.w_s=1",
        "overrides": {"neuron.w_s": 1.0},
        "config_sha256": sha,
        "run_dir": str(run_dir),
    }


def hidden_files(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


# ------------------------------------------------------------------------------ atomic writes


def test_an_atomic_write_replaces_the_file_and_leaves_nothing_beside_it(tmp_path) -> None:
    path = tmp_path / "summary.csv"
    rf.write_text_atomic(path, "old\n")
    rf.write_text_atomic(path, "new\n")
    assert path.read_text() == "new\n"
    assert [p.name for p in tmp_path.iterdir()] == ["summary.csv"]


def test_a_failing_write_keeps_the_old_file_and_removes_its_part(tmp_path) -> None:
    path = tmp_path / "run.json"
    rf.write_text_atomic(path, "old\n")
    with pytest.raises(UnicodeEncodeError):  # a lone surrogate cannot be written
        rf.write_text_atomic(path, "x" * 100_000 + "\ud800")
    assert path.read_text() == "old\n"
    assert hidden_files(tmp_path) == []
    target = tmp_path / "a folder"
    target.mkdir()
    with pytest.raises(OSError):  # the replace itself fails
        rf.write_text_atomic(target, "text")
    assert target.is_dir() and hidden_files(tmp_path) == []


def test_a_reader_sees_the_old_text_or_the_new_never_a_part(tmp_path) -> None:
    """Another process rewrites a 4 MB file as fast as it can and is killed midway; every
    read meanwhile, and the file it leaves, is one whole text."""
    path = tmp_path / "history.csv"
    size = 4_000_000
    rf.write_text_atomic(path, "a" * size)
    writer = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys; from pathlib import Path; from musclerun.runfolder import "
            "write_text_atomic as w\n"
            f"p = Path(sys.argv[1])\nwhile True:\n    w(p, 'b' * {size}); w(p, 'a' * {size})\n",
            str(path),
        ]
    )
    try:
        texts = set()
        deadline = time.monotonic() + 30
        while len(texts) < 2 and time.monotonic() < deadline:
            text = path.read_text()
            assert text in ("a" * size, "b" * size)
            texts.add(text[0])
    finally:
        writer.kill()
        writer.wait()
    assert texts == {"a", "b"}  # the writer did replace the file while it was read
    assert path.read_text() in ("a" * size, "b" * size)


def test_json_is_written_plain_and_indented(tmp_path) -> None:
    import numpy as np

    path = tmp_path / "run.json"
    rf.write_json_atomic(path, {"a": (1, np.float64(2.5)), "b": float("nan")})
    assert path.read_text() == '{\n  "a": [\n    1,\n    2.5\n  ],\n  "b": null\n}\n'


# ------------------------------------------------------------------------------ the hash


def test_the_config_hash_is_stable_and_follows_what_changes_a_run(tmp_path) -> None:
    model = tmp_path / "model.xml"
    model_text = (
        SINGLE_JOINT.parent / yaml.safe_load(SINGLE_JOINT.read_text())["model"]
    ).read_text()
    model.write_text(model_text)
    exp = experiment_json(model)
    sha = rf.config_sha256(exp, True)
    assert len(sha) == 64 and rf.config_sha256(exp, True) == sha
    assert rf.config_sha256(dict(reversed(list(exp.items()))), True) == sha  # key order
    other_process = subprocess.run(
        [
            sys.executable,
            "-c",
            "import json, sys; from musclerun.runfolder import config_sha256; "
            "print(config_sha256(json.loads(sys.argv[1]), True))",
            json.dumps(exp),
        ],
        capture_output=True,
        text=True,
        check=True,
    )
    assert other_process.stdout.strip() == sha
    changed = {
        "a value": rf.config_sha256(experiment_json(model, duration_s=2.5), True),
        "no analysis": rf.config_sha256(exp, False),
        "a task option": rf.config_sha256(exp, True, "keep_log=False"),
    }
    model.write_text(model_text.replace("<mujoco", "<!-- edited -->\n<mujoco", 1))
    changed["the model's bytes"] = rf.config_sha256(exp, True)
    model.unlink()
    changed["a missing model"] = rf.config_sha256(exp, True)
    assert len({sha, *changed.values()}) == 1 + len(changed), changed


# ------------------------------------------------------------------------------ run records


def test_a_failed_record_round_trips(tmp_path) -> None:
    run_dir = tmp_path / "out" / "neuron.w_s=1"
    task = task_of(run_dir)
    record = rf.failed_record(task, RuntimeError("the worker died\nat once"))
    assert list(record) == list(rf.new_record(task))
    assert record["status"] == "failed"
    assert record["error"] == "worker failed: RuntimeError: the worker died at once"
    assert rf.read_record(run_dir) == record
    assert json.loads((run_dir / rf.RUN_FILE).read_text()) == record
    assert rf.finished_record(run_dir, task["config_sha256"]) is None  # runs again


def test_a_record_that_does_not_read_is_none(tmp_path) -> None:
    assert rf.read_record(tmp_path) is None
    (tmp_path / rf.RUN_FILE).write_text('{"status": "compl')
    assert rf.read_record(tmp_path) is None
    (tmp_path / rf.RUN_FILE).write_text("[1, 2]\n")
    assert rf.read_record(tmp_path) is None


def test_a_finished_record_needs_its_configuration_and_a_complete_log(tmp_path) -> None:
    study = sw.expand_study(SINGLE_JOINT, ["duration_s=0.3"])
    exp = study.runs[0].experiment.model_dump(mode="json", exclude={"sweep"})
    run_dir = tmp_path / "base"
    task = {
        **task_of(run_dir, rf.config_sha256(exp, True)),
        "experiment": exp,
        "source": "a test run",
        "study": str(SINGLE_JOINT),
        "analyze": True,
    }
    record = sw.run_task(task)
    assert record["status"] == "completed"
    assert rf.finished_record(run_dir, task["config_sha256"]) == record
    assert rf.finished_record(run_dir, "another configuration") is None
    log = run_dir / rf.LOG_FILE
    log.write_bytes(log.read_bytes()[: log.stat().st_size // 2])  # a log cut short
    assert rf.finished_record(run_dir, task["config_sha256"]) is None
    log.unlink()  # a log removed once analysed is fine when run.json says so
    rf.write_record(run_dir, {**record, "log": None})
    assert rf.finished_record(run_dir, task["config_sha256"]) == {**record, "log": None}


# ------------------------------------------------------------------------------ the folder


def test_what_a_folder_holds(tmp_path) -> None:
    assert rf.read_folder(tmp_path / "new", "sweep.yaml").empty
    assert rf.read_folder(tmp_path, "sweep.yaml").empty
    (tmp_path / "notes.txt").write_text("x")
    assert rf.read_folder(tmp_path / "notes.txt", "sweep.yaml").is_file
    foreign = rf.read_folder(tmp_path, "sweep.yaml")
    assert not foreign.empty and not foreign.has_settings and foreign.settings is None
    (tmp_path / "sweep.yaml").write_text("a: 1\n")
    assert rf.read_folder(tmp_path, "sweep.yaml").settings == "a: 1\n"
    (tmp_path / "sweep.yaml").write_bytes(b"\xff\xfe")
    unreadable = rf.read_folder(tmp_path, "sweep.yaml")
    assert unreadable.has_settings and unreadable.settings is None


def test_settings_differences_name_the_keys_that_differ() -> None:
    now = "# a comment\nmodel: m.xml\nsweep:\n  grid:\n    neuron.w_s: [0, 1]\n  seeds: 2\n"
    reordered = "sweep:\n  seeds: 2\n  grid:\n    neuron.w_s: [0, 1]\nmodel: m.xml\n"
    assert rf.settings_differences(reordered, now) == []
    other = now.replace("seeds: 2", "seeds: 3").replace("[0, 1]", "[0, 2]")
    assert rf.settings_differences(other, now) == ["sweep.grid.neuron.w_s", "sweep.seeds"]
    assert rf.settings_differences(None, now) == ["the whole file"]
    assert rf.settings_differences("a: [", now) == ["the whole file"]


def test_a_sweep_folder_made_with_other_settings_is_refused_in_one_line(tmp_path) -> None:
    out = tmp_path / "out"
    sets = ["sweep.grid.neuron.w_s=[0.0, 1.0]", "sweep.grid.neuron.w_y=null", "duration_s=0.3"]
    sw.run_sweep(sw.expand_study(SINGLE_JOINT, sets), out, executor=sw.ExecutorChoice(workers=1))
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    args = [sys.executable, "-m", "musclerun.cli", "sweep", str(SINGLE_JOINT), "-o", str(out)]
    other = [*sets[:2], "duration_s=0.4"]
    proc = subprocess.run(
        [*args, "-q", *(a for s in other for a in ("--set", s))],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert lines[0] == (
        f"error: {out}: holds a sweep made with other settings (they differ in duration_s); "
        "use a new folder (-o) or --force to run this sweep there (runs whose settings are "
        "equal are kept, the others run again)"
    )
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before


# ------------------------------------------------------------------------------ JSON lines


def test_json_lines_append_and_read_back_and_a_damaged_line_is_named(tmp_path) -> None:
    path = tmp_path / "generations.jsonl"
    assert rf.read_json_lines(path) == []
    rf.append_json_line(path, {"generation": 0})
    rf.append_json_line(path, {"generation": 1})
    assert rf.read_json_lines(path) == [{"generation": 0}, {"generation": 1}]
    with path.open("a") as f:
        f.write('\n{"generation": 2, "cand')
    with pytest.raises(PathError) as info:
        rf.read_json_lines(path, "generation")
    assert str(info.value) == (
        f"{path}:4: damaged line; delete the line (and those after it) to resume from the "
        "generation before"
    )
    with pytest.raises(ValueError):
        rf.append_json_line(path, {"loss": float("nan")})


def test_the_batch_packages_share_the_run_folder_through_public_names() -> None:
    """No module of musclerun.sweep or musclerun.optimize imports a private name of another."""
    offenders = []
    for package in ("sweep", "optimize"):
        for module in sorted((ROOT / "musclerun" / package).glob("*.py")):
            for node in ast.walk(ast.parse(module.read_text())):
                if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("musclerun"):
                    private = [a.name for a in node.names if a.name.startswith("_")]
                    if private:
                        offenders.append(f"{module.name}:{node.lineno}: {node.module} {private}")
    assert offenders == []
