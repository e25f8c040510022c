"""Sweeps: eager expansion and validation, real runs on the pool, resume, failures, Dask."""

from __future__ import annotations

import csv
import json
import math
import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from musclerun import sweep as sw
from musclerun.config import load_experiment
from musclerun.errors import ConfigError, MusclerunError, PathError
from musclerun.runid import MAX_RUN_ID_CHARS
from musclerun.sweep import run as sweep_run

ROOT = Path(__file__).resolve().parents[1]
EXPERIMENTS = ROOT / "experiments"
SINGLE_JOINT = EXPERIMENTS / "single_joint.yaml"
HEXAPOD = EXPERIMENTS / "hexapod_tripod.yaml"
UNSTABLE = ["muscle.F_max_N=1.0e+15", "muscle.gamma_N_s_per_m=0"]  # with K_s_N = 1e13


def write_study(
    tmp_path: Path, sweep: dict[str, Any], base: Path = SINGLE_JOINT, **top: Any
) -> Path:
    """A study file in tmp_path: ``base`` with an absolute model path, short runs, a sweep."""
    data = yaml.safe_load(base.read_text())
    data["model"] = str((base.parent / data["model"]).resolve())
    data["duration_s"] = 1.5
    data.update(top)
    data["sweep"] = sweep
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def ids(study: sw.Study) -> list[str]:
    return [r.run_id for r in study.runs]


# ------------------------------------------------------------------------------ expansion


def test_grid_product_ids_and_ranges(tmp_path) -> None:
    path = write_study(
        tmp_path,
        {"grid": {"neuron.w_s": [0.5, 1], "neuron.w_y": {"start": 0.0, "stop": 0.2, "num": 3}}},
    )
    study = sw.expand_study(path)
    assert study.keys == ("neuron.w_s", "neuron.w_y")
    assert ids(study) == [
        f"neuron.w_s={ws},neuron.w_y={wy}" for ws in ("0.5", "1") for wy in ("0", "0.1", "0.2")
    ]
    run = study.runs[4]  # w_s = 1, w_y = 0.1: the range value is exactly 0.1, not 0.1000...2
    assert run.overrides == {"neuron.w_s": 1.0, "neuron.w_y": 0.1}
    assert run.experiment.neuron.w_s == 1.0 and run.experiment.neuron.w_y == 0.1
    assert run.experiment.sweep is None and run.experiment.model.is_absolute()
    assert study.base.neuron.w_s == 1.0  # the base keeps the file's value


def test_zip_rows_and_seeds(tmp_path) -> None:
    path = write_study(
        tmp_path, {"zip": {"neuron.w_s": [0.5, 1.0], "neuron.w_y": [0.1, 0.2]}, "seeds": 3}
    )
    study = sw.expand_study(path)
    assert len(study) == 6
    assert ids(study)[:3] == [f"neuron.w_s=0.5,neuron.w_y=0.1,seed={s}" for s in range(3)]
    assert [r.experiment.seed for r in study.runs] == [0, 1, 2, 0, 1, 2]
    path = write_study(tmp_path, {"seeds": [4, 9]})
    assert ids(sw.expand_study(path)) == ["seed=4", "seed=9"]


def test_random_points_are_seeded(tmp_path) -> None:
    spec = {"random": {"n": 5, "seed": 3, "ranges": {"neuron.w_s": [0.2, 0.8]}}}
    study = sw.expand_study(write_study(tmp_path, spec))
    again = sw.expand_study(write_study(tmp_path, spec))
    assert len(study) == 5 and ids(study) == ids(again)
    values = [r.experiment.neuron.w_s for r in study.runs]
    assert all(0.2 <= v <= 0.8 for v in values) and len(set(values)) == 5
    spec["random"]["seed"] = 4  # type: ignore[index]
    assert ids(sw.expand_study(write_study(tmp_path, spec))) != ids(study)


def test_product_of_all_sections_and_sets(tmp_path) -> None:
    path = write_study(
        tmp_path,
        {
            "grid": {"neuron.w_s": [0.5, 1.0]},
            "zip": {"neuron.w_y": [0.1, 0.2, 0.3]},
            "random": {"n": 2, "seed": 0, "ranges": {"neuron.a": [8, 12]}},
            "seeds": 2,
        },
    )
    study = sw.expand_study(path, ["duration_s=0.5"])
    assert len(study) == 2 * 3 * 2 * 2
    assert study.keys == ("neuron.w_s", "neuron.w_y", "neuron.a", "seed")
    assert all(r.experiment.duration_s == 0.5 for r in study.runs)


def test_coupling_groups_are_swept_by_name(tmp_path) -> None:
    key = "coupling.groups.ipsilateral.beta"
    path = write_study(tmp_path, {"grid": {key: [0.1, 0.2]}}, HEXAPOD)
    study = sw.expand_study(path)
    assert ids(study) == [f"{key}=0.1", f"{key}=0.2"]
    assert [r.experiment.coupling.groups[0].beta for r in study.runs] == [0.1, 0.2]
    assert study.runs[0].experiment.coupling.groups[1].beta == study.base.coupling.groups[1].beta


def test_reordering_the_groups_does_not_change_what_is_swept(tmp_path) -> None:
    key = "coupling.groups.contralateral.beta"
    path = write_study(tmp_path, {"grid": {key: [0.1, 0.2]}}, HEXAPOD)
    data = yaml.safe_load(path.read_text())
    data["coupling"]["groups"].reverse()
    (tmp_path / "reordered").mkdir()
    reordered = tmp_path / "reordered" / "study.yaml"
    reordered.write_text(yaml.safe_dump(data, sort_keys=False))
    for file in (path, reordered):
        study = sw.expand_study(file)
        groups = {
            r.run_id: {g.name: g.beta for g in r.experiment.coupling.groups} for r in study.runs
        }
        assert groups == {
            f"{key}=0.1": {"ipsilateral": 0.33, "contralateral": 0.1},
            f"{key}=0.2": {"ipsilateral": 0.33, "contralateral": 0.2},
        }


@pytest.mark.parametrize(
    ("key", "needles"),
    [
        ("coupling.groups.0.beta", ["by its name", "coupling.groups.<name>.beta"]),
        ("coupling.groups.ipsi.beta", ["no entry named 'ipsi'", "ipsilateral, contralateral"]),
    ],
)
def test_group_keys_need_an_existing_name(tmp_path, key, needles) -> None:
    path = write_study(tmp_path, {"grid": {key: [0.1, 0.2]}}, HEXAPOD)
    with pytest.raises(ConfigError) as info:
        sw.expand_study(path)
    msg = str(info.value)
    assert str(path) in msg and f"sweep.grid.{key}" in msg
    for needle in needles:
        assert needle in msg


def test_set_edits_the_sweep_section(tmp_path) -> None:
    path = write_study(tmp_path, {"grid": {"neuron.w_s": [0.5, 1.0]}, "seeds": 2})
    study = sw.expand_study(path, ["sweep.grid.neuron.w_s=[0.1, 0.2, 0.3]", "sweep.seeds=1"])
    assert ids(study) == [f"neuron.w_s={v},seed=0" for v in ("0.1", "0.2", "0.3")]
    added = sw.expand_study(path, ["sweep.grid.neuron.w_y=[0.0, 0.1]", "sweep.seeds=null"])
    assert added.keys == ("neuron.w_s", "neuron.w_y") and len(added) == 4
    removed = sw.expand_study(path, ["sweep.grid.neuron.w_s=null"])
    assert removed.keys == ("seed",)
    ranged = sw.expand_study(path, ["sweep.grid.neuron.w_s={start: 0, stop: 1, num: 3}"])
    assert [r.overrides["neuron.w_s"] for r in ranged.runs][::2] == [0.0, 0.5, 1.0]
    with pytest.raises(ConfigError, match=r"--set sweep.grid.neuron.w_q: unknown key"):
        sw.expand_study(path, ["sweep.grid.neuron.w_q=[1]"])
    with pytest.raises(ConfigError, match="cannot change the 'sweep' section"):
        sw.expand_study(path, ["sweep.grid.sweep.seeds=[1]"])


def test_run_ids_are_compact_and_filesystem_safe() -> None:
    assert sw.format_run_id({"coupling.alpha": 0.1 + 0.2, "seed": 3}) == (
        "coupling.alpha=0.3,seed=3"
    )
    assert sw.format_run_id({"muscle.K_s_N": 1e13}) == "muscle.K_s_N=1e+13"
    assert sw.format_run_id({"name": "a b/c"}) == "name=a_b_c"
    assert sw.format_run_id({}) == "base"
    long = sw.format_run_id({f"k{i}": i for i in range(100)})
    assert len(long) <= MAX_RUN_ID_CHARS and long != sw.format_run_id({"k0": 1})


def test_unknown_sweep_key(tmp_path) -> None:
    path = write_study(tmp_path, {"grid": {"neuron.w_q": [0.1, 0.2]}})
    with pytest.raises(ConfigError) as info:
        sw.expand_study(path)
    assert str(path) in str(info.value) and "neuron.w_q" in str(info.value)
    assert "w_y" in str(info.value)  # lists the valid keys


def test_unequal_zip(tmp_path) -> None:
    path = write_study(tmp_path, {"zip": {"neuron.w_s": [0.5, 1.0], "neuron.w_y": [0.1]}})
    with pytest.raises(ConfigError) as info:
        sw.expand_study(path)
    msg = str(info.value)
    assert str(path) in msg and "sweep.zip" in msg and "neuron.w_y: 1" in msg


def test_invalid_point_names_file_run_and_field(tmp_path) -> None:
    path = write_study(tmp_path, {"grid": {"neuron.tau_x_s": [0.05, -0.1]}})
    with pytest.raises(ConfigError) as info:
        sw.expand_study(path)
    msg = str(info.value)
    assert str(path) in msg and "[run neuron.tau_x_s=-0.1]" in msg and "neuron.tau_x_s" in msg


def test_non_convex_point_found_before_any_run(tmp_path) -> None:
    """beta = 0.45 makes the middle legs' fwd weights sum to alpha + 2 x 0.45 > 1."""
    key = "coupling.groups.ipsilateral.beta"
    path = write_study(tmp_path, {"grid": {key: [0.3, 0.45]}}, HEXAPOD)
    with pytest.raises(ConfigError) as info:
        sw.expand_study(path)
    msg = str(info.value)
    assert f"[run {key}=0.45]" in msg and "coupling" in msg and "> 1" in msg


@pytest.mark.parametrize(
    "grid",
    [
        {"coupling.groups.ipsilateral.beta": [0.3, 0.45]},  # a row's weights sum to > 1
        {"neuron.w_s": [0.8], "coupling.alpha": [0.2, 0.9]},
        {"neuron.overrides": [{}, {"L1_nope": {"w_s": 1.0}}]},  # an unknown muscle
    ],
    ids=["beta", "alpha", "override"],
)
def test_a_controller_point_fails_as_resolve_fails(tmp_path, grid) -> None:
    """A point that differs from the one resolved before it only in neuron or coupling
    values is checked without compiling its model again, with resolve's own error."""
    from musclerun.expand import resolve
    from musclerun.sweep.study import _point_experiment

    path = write_study(tmp_path, {"grid": grid}, HEXAPOD)
    with pytest.raises(ConfigError) as info:
        sw.expand_study(path)
    data = yaml.safe_load(path.read_text())
    base = {k: v for k, v in data.items() if k != "sweep"}
    bad = {k: v[-1] for k, v in grid.items()}
    label = sw.run_label(path, re.search(r"\[run (.*?)\]", str(info.value)).group(1))
    with pytest.raises(ConfigError) as direct:
        resolve(_point_experiment(base, bad, label, path.parent), label)
    assert str(info.value) == str(direct.value)


def test_resolve_reads_the_controller_only_for_neurons_and_coupling() -> None:
    """What a study's check relies on: two experiments that differ only in neuron and
    coupling values resolve to the same model, muscles, ranges and initial state."""
    from musclerun.expand import resolve

    a = load_experiment(HEXAPOD)
    b = load_experiment(
        HEXAPOD, ["neuron.w_s=0.5", "neuron.tau_b_s=2.0", "coupling.alpha=0.1", "neuron.a=7"]
    )
    ra, rb = resolve(a, "a"), resolve(b, "b")
    sa, sb = ra.summary(), rb.summary()
    assert sa["neuron"] != sb["neuron"] and sa["mixing"] != sb["mixing"]
    for key in set(sa) - {"neuron", "mixing"}:
        assert sa[key] == sb[key], key
    assert ra.model == rb.model and ra.world == rb.world


def test_duplicate_ids_and_repeated_keys(tmp_path) -> None:
    with pytest.raises(ConfigError, match="same run id"):
        sw.expand_study(write_study(tmp_path, {"grid": {"neuron.w_s": [0.5, 0.5]}}))
    with pytest.raises(ConfigError, match="more than one place"):
        sw.expand_study(write_study(tmp_path, {"grid": {"seed": [1, 2]}, "seeds": 2}))


@pytest.mark.parametrize(
    "path",
    # search files (an optimize section) are checked by tests/test_optimize.py
    sorted(p for p in EXPERIMENTS.glob("*.yaml") if "optimize:" not in p.read_text()),
    ids=lambda p: p.name,
)
def test_every_experiment_expands(path) -> None:
    study = sw.expand_study(path)
    assert len(study) >= 1 and len(set(ids(study))) == len(study)
    if study.base.sweep is None:
        assert ids(study) == ["base"]


# ------------------------------------------------------------------------------ runs


def read_rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def small_sweep(tmp_path_factory) -> tuple[sw.Study, Path, sw.SweepResult]:
    """4 runs of the single joint (w_s 0 and 1, 2 seeds) on a 2-process pool."""
    tmp = tmp_path_factory.mktemp("small")
    path = write_study(tmp, {"grid": {"neuron.w_s": [0.0, 1.0]}, "seeds": 2}, duration_s=2.0)
    study = sw.expand_study(path)
    result = sw.run_sweep(study, tmp / "out", executor=sw.ExecutorChoice(workers=2))
    return study, tmp / "out", result


def test_sweep_writes_runs_and_summary(small_sweep) -> None:
    study, out, result = small_sweep
    assert result.counts == {"completed": 4} and result.skipped == 0 and result.ok
    rows = read_rows(out / "summary.csv")
    assert [r["run_id"] for r in rows] == ids(study)
    assert list(rows[0])[:5] == ["run_id", "neuron.w_s", "seed", "status", "error"]
    assert "wall_time_s" not in rows[0]  # wall times live in run.json (summary stays stable)
    for spec, row in zip(study.runs, rows, strict=True):
        run_dir = out / spec.run_id
        record = json.loads((run_dir / "run.json").read_text())
        assert record["status"] == "completed" and record["wall_time_s"] > 0
        assert record["overrides"] == spec.overrides
        assert (run_dir / "log.mcap").is_file()
        assert load_experiment(run_dir / "config.yaml") == spec.experiment  # repeatable
        assert float(row["joint_amplitude_deg.hinge"]) == pytest.approx(
            record["metrics"]["joint_amplitude_deg"]["hinge"]
        )
    amp = {r["run_id"]: float(r["joint_amplitude_deg.hinge"]) for r in rows}
    assert amp["neuron.w_s=0,seed=0"] < 2.0 < 20.0 < amp["neuron.w_s=1,seed=0"]  # embodied
    assert ids(sw.expand_study(out / "sweep.yaml")) == ids(study)  # the study as run


def test_same_sweep_twice_same_summary_serial(small_sweep, tmp_path) -> None:
    study, out, _ = small_sweep
    again = sw.run_sweep(study, tmp_path / "again", executor=sw.ExecutorChoice(workers=1))
    assert again.executor == "serial"
    assert (tmp_path / "again" / "summary.csv").read_text() == (out / "summary.csv").read_text()
    for spec in study.runs:  # the pool's workers ran on the length ranges the parent swept
        log = Path(spec.run_id) / "log.mcap"
        assert (tmp_path / "again" / log).read_bytes() == (out / log).read_bytes()


def _first_run_in_this_worker(task: dict[str, Any]) -> tuple[list[str], bool, str]:
    """Runs ``task`` in a pool worker; the modules its run loaded, whether it swept a muscle
    length range."""
    from musclerun import muscles as body
    from musclerun.sweep.task import run_task

    before, ranges = set(sys.modules), len(body._LENGTH_RANGES)
    record = run_task(task)
    return sorted(set(sys.modules) - before), len(body._LENGTH_RANGES) > ranges, record["status"]


def test_a_pool_workers_first_run_loads_nothing(tmp_path) -> None:
    """A worker starts prepared (musclerun.sweep.worker, the parent's length ranges): its
    first run imports no module and sweeps no muscle length range."""
    from musclerun.sweep import executors
    from musclerun.sweep.run import sweep_task

    path = write_study(tmp_path, {"grid": {"neuron.w_s": [1.0]}}, base=HEXAPOD, duration_s=0.5)
    study = sw.expand_study(path)
    task = sweep_task(study, study.runs[0], tmp_path / "out", True)
    pool = executors.PoolExecutor(1)
    try:
        imported, swept, status = (
            pool._pool().submit(_first_run_in_this_worker, task).result(timeout=120)
        )
    finally:
        pool.close()
    assert status == "completed"
    assert imported == [] and not swept


@pytest.mark.skipif(sys.platform != "linux", reason="workers fork from the sweep on Linux only")
def test_pool_workers_fork_from_a_process_of_one_thread_only() -> None:
    """A process of one thread (the command) forks its workers; one that runs another
    thread starts them from the fork server (a fork would copy that thread's locks held)."""
    code = (
        "import threading\n"
        "from musclerun.threads import limit_blas_threads\n"
        "limit_blas_threads()\n"  # as the command does before numpy starts BLAS threads
        "from musclerun.sweep.executors import _mp_context\n"
        "print(_mp_context().get_start_method())\n"
        "stop = threading.Event()\n"
        "threading.Thread(target=stop.wait, daemon=True).start()\n"
        "print(_mp_context().get_start_method())\n"
        "stop.set()\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True
    )
    assert out.stdout.split() == ["fork", "forkserver"]


def test_resume_skips_finished_runs(small_sweep, tmp_path) -> None:
    study, out, _ = small_sweep
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    seen: list[tuple[str, bool]] = []
    result = sw.run_sweep(
        study,
        copy,
        executor=sw.ExecutorChoice(workers=2),
        progress=lambda o, d, n: seen.append((o.run_id, o.skipped)),
    )
    assert result.skipped == 4 and all(skipped for _, skipped in seen) and len(seen) == 4
    victim = study.runs[2].run_id
    (copy / victim / "run.json").unlink()
    result = sw.run_sweep(study, copy, executor=sw.ExecutorChoice(workers=2))
    assert result.skipped == 3
    assert [r.run_id for r in result.runs if not r.skipped] == [victim]
    assert (copy / "summary.csv").read_text() == (out / "summary.csv").read_text()
    result = sw.run_sweep(study, copy, executor=sw.ExecutorChoice(workers=2), resume=False)
    assert result.skipped == 0


def test_resume_reruns_incomplete_or_changed_runs(small_sweep, tmp_path) -> None:
    study, out, _ = small_sweep
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    first, second = study.runs[0].run_id, study.runs[1].run_id
    (copy / first / "log.mcap").write_bytes(b"not an mcap file")
    longer = sw.expand_study(study.path, ["duration_s=1.0"])  # same ids, other experiment
    assert ids(longer) == ids(study)
    result = sw.run_sweep(study, copy, executor=sw.ExecutorChoice(workers=1))
    assert [r.run_id for r in result.runs if not r.skipped] == [first]
    with pytest.raises(PathError, match="other settings"):
        sw.run_sweep(longer, copy, executor=sw.ExecutorChoice(workers=2))
    result = sw.run_sweep(longer, copy, executor=sw.ExecutorChoice(workers=2), force=True)
    assert result.skipped == 0 and second in [r.run_id for r in result.runs]


def test_failing_run_does_not_stop_the_others(tmp_path) -> None:
    path = write_study(tmp_path, {"grid": {"muscle.K_s_N": [100.0, 1.0e13], "neuron.w_s": [1.0]}})
    study = sw.expand_study(path, UNSTABLE)
    result = sw.run_sweep(study, tmp_path / "out", executor=sw.ExecutorChoice(workers=2))
    assert result.counts == {"completed": 1, "unstable": 1} and not result.ok
    rows = {r["run_id"]: r for r in read_rows(tmp_path / "out" / "summary.csv")}
    bad = rows["muscle.K_s_N=1e+13,neuron.w_s=1"]
    assert bad["status"] == "unstable" and "unstable" in bad["error"]
    assert "[run muscle.K_s_N=1e+13,neuron.w_s=1]" in bad["error"] and bad["error"].count("\n") == 0
    assert bad["joint_amplitude_deg.hinge"] == ""
    assert rows["muscle.K_s_N=100,neuron.w_s=1"]["status"] == "completed"
    record = json.loads((tmp_path / "out" / bad["run_id"] / "run.json").read_text())
    assert record["status"] == "unstable" and record["error"] == bad["error"]
    again = sw.run_sweep(study, tmp_path / "out", executor=sw.ExecutorChoice(workers=1))
    assert again.skipped == 1  # the unstable run is tried again, the completed one is not


def test_run_task_records_errors_instead_of_raising(tmp_path) -> None:
    study = sw.expand_study(write_study(tmp_path, {"grid": {"neuron.w_s": [1.0]}}))
    task = sweep_run.sweep_task(study, study.runs[0], tmp_path / "out", analyze=True)
    task["experiment"]["model"] = str(tmp_path / "missing.xml")
    record = sw.run_task(task)
    assert record["status"] == "failed" and "missing.xml" in record["error"]
    saved = json.loads((tmp_path / "out" / study.runs[0].run_id / "run.json").read_text())
    assert saved == record


def test_a_log_removed_after_its_analysis_gives_the_kept_logs_metrics(tmp_path) -> None:
    """keep_log False (a search's runs): the log is written uncompressed, analysed and
    removed; the metrics are those of the same run with its (lz4) log kept."""
    study = sw.expand_study(write_study(tmp_path, {"grid": {"neuron.w_s": [1.0]}}))
    records = {}
    for keep in (True, False):
        task = sweep_run.sweep_task(study, study.runs[0], tmp_path / f"out{keep}", analyze=True)
        records[keep] = sw.run_task({**task, "keep_log": keep})
    kept, removed = records[True], records[False]
    assert kept["status"] == removed["status"] == "completed"
    assert kept["log"] == "log.mcap" and removed["log"] is None
    assert not (tmp_path / "outFalse" / study.runs[0].run_id / "log.mcap").exists()
    assert kept["metrics"].pop("log") != removed["metrics"].pop("log")  # their folders
    assert removed["metrics"] == kept["metrics"] and kept["metrics"]
    assert removed["simulation"]["log_bytes"] > kept["simulation"]["log_bytes"]  # no lz4


def test_pool_works_for_a_program_read_from_stdin(tmp_path) -> None:
    """Spawned or fork-server workers re-import the main file; '<stdin>' has none."""
    path = write_study(tmp_path, {"grid": {"neuron.w_s": [0.5, 1.0]}}, duration_s=0.5)
    script = (
        "from musclerun.sweep import ExecutorChoice, expand_study, run_sweep\n"
        f"r = run_sweep(expand_study({str(path)!r}), {str(tmp_path / 'out')!r},\n"
        "              executor=ExecutorChoice(workers=2))\n"
        "print(r.counts, r.executor)\n"
    )
    proc = subprocess.run(
        [sys.executable, "-"], input=script, capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 0, proc.stderr
    assert "{'completed': 2} process pool (2 workers)" in proc.stdout


# ------------------------------------------------------------------------------ regime maps


def test_regime_table(small_sweep) -> None:
    _, out, _ = small_sweep
    rows = read_rows(out / "summary.csv")
    xs, ys, grid = sw.regime_table(out, "neuron.w_s", "seed", "joint_amplitude_deg.hinge")
    np.testing.assert_array_equal(xs, [0.0, 1.0])
    np.testing.assert_array_equal(ys, [0.0, 1.0])
    for r in rows:
        i, j = int(r["seed"]), int(float(r["neuron.w_s"]))
        assert grid[i, j] == float(r["joint_amplitude_deg.hinge"])
    with pytest.raises(ConfigError, match="no column 'nope'"):
        sw.regime_table(out, "neuron.w_s", "seed", "nope")
    with pytest.raises(ConfigError, match="not numeric"):
        sw.regime_table(out, "neuron.w_s", "seed", "kind")


def test_regime_table_mean_and_missing_cells(tmp_path) -> None:
    csv_path = tmp_path / "summary.csv"
    csv_path.write_text(
        "run_id,x,y,seed,status,error,m,flag\n"
        "a,0,0,0,completed,,1.0,true\n"
        "b,0,0,1,completed,,3.0,false\n"
        "c,1,0,0,unstable,boom,,\n"
        "d,1,0,1,completed,,,\n"
    )
    xs, ys, grid = sw.regime_table(csv_path, "x", "y", "m")
    assert grid.shape == (1, 2) and grid[0, 0] == 2.0 and math.isnan(grid[0, 1])
    assert sw.regime_table(csv_path, "x", "y", "flag")[2][0, 0] == 0.5


def test_hopf_line() -> None:
    base = load_experiment(SINGLE_JOINT)
    line = sw.hopf_line(base, "neuron.w_s", "neuron.w_y")
    assert line is not None
    np.testing.assert_allclose(line(np.array([0.0, 2.0])), [0.5, 0.5])
    by_a = sw.hopf_line(base, "neuron.a", "neuron.w_y")
    assert by_a is not None and by_a(np.array([5.0]))[0] == pytest.approx(4 / 5 + 0.1)
    assert sw.hopf_line(base, "neuron.w_s", "neuron.a") is None


def test_plot_sweep(small_sweep, tmp_path) -> None:
    _, out, _ = small_sweep
    files = sw.plot_sweep(
        out, "neuron.w_s", "seed", "joint_amplitude_deg.hinge", path=tmp_path / "map"
    )
    assert files == [tmp_path / "map.png"] and files[0].stat().st_size > 0


# ------------------------------------------------------------------------------ dask


@pytest.fixture
def alarm() -> Iterator[None]:
    """Fail instead of hanging if a cluster does not come up (no pytest-timeout here)."""

    def fail(signum: int, frame: Any) -> None:
        raise TimeoutError("Dask LocalCluster sweep took more than 120 s")

    old = signal.signal(signal.SIGALRM, fail)
    signal.alarm(120)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def test_dask_local_cluster_gives_the_same_summary(small_sweep, tmp_path, alarm) -> None:
    pytest.importorskip("dask.distributed")
    study, out, _ = small_sweep
    result = sw.run_sweep(
        study, tmp_path / "dask", executor=sw.ExecutorChoice(workers=2, dask="local")
    )
    assert result.executor == "dask local" and result.counts == {"completed": 4}
    assert (tmp_path / "dask" / "summary.csv").read_text() == (out / "summary.csv").read_text()


def _prepared() -> bool:
    return "musclerun.sweep.worker" in sys.modules and "lz4.frame" in sys.modules


def test_dask_local_workers_start_prepared(alarm) -> None:
    """`--dask local` workers import musclerun.sweep.worker at their start, as a pool's."""
    pytest.importorskip("dask.distributed")
    from musclerun.sweep import executors

    executor = executors.DaskExecutor("local", 1)
    try:
        assert list(executor.client.run(_prepared).values()) == [True]
    finally:
        executor.close()


# ------------------------------------------------------------------------------ output folder


def test_a_folder_of_another_sweep_is_refused_unless_forced(small_sweep, tmp_path) -> None:
    study, out, _ = small_sweep
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    before = {p: p.read_bytes() for p in (copy / "summary.csv", copy / "sweep.yaml")}
    other = sw.expand_study(study.path, ["sweep.seeds=3"])
    with pytest.raises(PathError) as info:
        sw.run_sweep(other, copy, executor=sw.ExecutorChoice(workers=1))
    msg = str(info.value)
    assert str(copy) in msg and "other settings" in msg and "sweep.seeds" in msg
    assert "--force" in msg and "\n" not in msg
    assert {p: p.read_bytes() for p in before} == before  # nothing was touched
    assert (
        sw.run_sweep(study, copy, executor=sw.ExecutorChoice(workers=1)).skipped == 4
    )  # the same settings resume
    forced = sw.run_sweep(other, copy, executor=sw.ExecutorChoice(workers=2), force=True)
    assert forced.skipped == 4 and forced.counts == {"completed": 6}
    assert "seeds: 3" in (copy / "sweep.yaml").read_text()


def test_a_folder_that_is_not_a_sweeps_is_refused(tmp_path) -> None:
    study = sw.expand_study(write_study(tmp_path, {"grid": {"neuron.w_s": [1.0]}}, duration_s=0.2))
    (tmp_path / "notes").mkdir()
    (tmp_path / "notes" / "todo.txt").write_text("keep me")
    with pytest.raises(PathError, match="not empty and holds no sweep.yaml"):
        sw.run_sweep(study, tmp_path / "notes", executor=sw.ExecutorChoice(workers=1))
    (tmp_path / "afile").write_text("x")
    with pytest.raises(PathError, match="is a file"):
        sw.run_sweep(study, tmp_path / "afile", executor=sw.ExecutorChoice(workers=1), force=True)
    (tmp_path / "empty").mkdir()
    assert sw.run_sweep(
        study, tmp_path / "empty", executor=sw.ExecutorChoice(workers=1)
    ).ok  # an empty folder is fine
    assert sw.run_sweep(
        study, tmp_path / "notes", executor=sw.ExecutorChoice(workers=1), force=True
    ).ok
    assert (tmp_path / "notes" / "todo.txt").read_text() == "keep me"


# ------------------------------------------------------------------------------ Ctrl-C


def test_a_batch_stops_at_the_first_signal_and_at_once_at_the_second(tmp_path) -> None:
    """The batch runner of sweeps and searches: SIGINT sets its stop flag, a second one
    ends the block at once (no KeyboardInterrupt escapes), and the handlers are restored."""
    from musclerun.sweep.executors import Batch, ExecutorChoice

    handler = signal.getsignal(signal.SIGINT)
    with Batch(ExecutorChoice(workers=1)) as batch:
        os.kill(os.getpid(), signal.SIGINT)
        deadline = time.monotonic() + 5
        while not batch.stop.is_set() and time.monotonic() < deadline:
            time.sleep(0.01)
        assert batch.stop.is_set()
        study = sw.expand_study(write_study(tmp_path, {"grid": {"neuron.w_s": [1.0]}}))
        task = sweep_run.sweep_task(study, study.runs[0], tmp_path / "out", True)
        assert list(batch.run([task])) == []  # stopped: nothing more starts
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(5)  # the second signal raises KeyboardInterrupt before this ends
        raise AssertionError("the second signal did not stop the block")
    assert batch.interrupted and batch.executor_name == "serial"
    assert signal.getsignal(signal.SIGINT) is handler
    with Batch(ExecutorChoice(workers=2)) as batch:  # a pool no larger than the batch
        assert batch.open(1).name == "serial"
    assert not batch.interrupted


def test_an_executor_choice_opens_describes_and_writes_itself_back() -> None:
    """The choice of executor (``--workers``, ``--dask``): refused before anything runs
    when it cannot be, opened no larger than a batch, and written back as the options of a
    resume line (``--workers`` before ``--dask``, nothing for the defaults)."""
    from musclerun.sweep.executors import ExecutorChoice, PoolExecutor

    with pytest.raises(MusclerunError, match="workers must be >= 1, got 0"):
        ExecutorChoice(workers=0)
    assert ExecutorChoice().args() == []
    assert ExecutorChoice(workers=3).args() == ["--workers", "3"]
    assert ExecutorChoice(workers=2, dask="local").args() == ["--workers", "2", "--dask", "local"]
    assert ExecutorChoice(dask="tcp://h:8786").args() == ["--dask", "tcp://h:8786"]
    assert ExecutorChoice(workers=1).describe() == "this process"
    assert ExecutorChoice(workers=4).describe() == "a process pool of 4 workers"
    assert ExecutorChoice(workers=2, dask="local").describe() == "a Dask LocalCluster of 2 workers"
    assert ExecutorChoice(dask="tcp://h:8786").describe() == "the Dask scheduler at tcp://h:8786"
    assert ExecutorChoice().worker_count == (os.cpu_count() or 1)
    with ExecutorChoice(workers=1).open() as one:
        assert one.name == "serial"
    with ExecutorChoice(workers=4).open(2) as pool:  # opening starts no process
        assert isinstance(pool, PoolExecutor) and pool.name == "process pool (2 workers)"
    with ExecutorChoice(workers=4).open(1) as small:
        assert small.name == "serial"


def _sweep_cli(*args: str, **kwargs: Any) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, "-m", "musclerun.cli", "sweep", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own process group, as a terminal's foreground job
        **kwargs,
    )


def _wait_for_a_completed_run(out: Path, proc: subprocess.Popen[str]) -> None:
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline and proc.poll() is None:
        for record in out.glob("*/run.json"):
            try:
                if json.loads(record.read_text())["status"] == "completed":
                    return
            except (OSError, ValueError):
                pass
        time.sleep(0.05)
    raise AssertionError(f"no run completed; exit code {proc.poll()}")


def test_sigterm_to_the_sweep_alone_stops_the_workers_runs(tmp_path) -> None:
    """A SIGTERM that reaches only the sweep's process (a job scheduler's, not a
    terminal's): the sweep tells its pool workers, their running runs stop and come back
    interrupted at once (each would run for many minutes)."""
    values = [0.5, 0.6, 0.7]
    durations = [1.0, 100_000.0, 100_000.0]
    path = write_study(tmp_path, {"zip": {"neuron.w_s": values, "duration_s": durations}})
    out = tmp_path / "out"
    proc = _sweep_cli(str(path), "-o", str(out), "-q", "--workers", "2", "--set", "log.rate_hz=10")
    try:
        _wait_for_a_completed_run(out, proc)
        deadline = time.monotonic() + 60
        while len(list(out.glob("*/log.mcap"))) < 3 and time.monotonic() < deadline:
            time.sleep(0.05)  # until both long runs have opened their logs
        proc.send_signal(signal.SIGTERM)  # the sweep's process only
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    assert "Traceback" not in stdout + stderr
    assert re.search(r"interrupted: 1 of 3 runs finished", stderr), stderr
    statuses = sorted(r["status"] for r in read_rows(out / "summary.csv"))
    assert statuses == ["completed", "interrupted", "interrupted"], statuses


@pytest.mark.parametrize("workers", ["1", "2"], ids=["serial", "pool"])
def test_ctrl_c_says_what_finished_and_how_to_resume(tmp_path, workers) -> None:
    # one short run that finishes first, then runs that cannot all finish before the signal
    # (a single joint simulates 1500 s in about 2 s: the signal comes well before that)
    values = [0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
    durations = [0.5, 1500.0, 1500.0, 1500.0, 1500.0, 1500.0]
    zipped = {"zip": {"neuron.w_s": values, "duration_s": durations}}
    path = write_study(tmp_path, zipped, log={"rate_hz": 10.0})
    out = tmp_path / "out"
    setting = "initial_state.b=[0.2, 0.8]"  # a --set the line must quote for the shell
    proc = _sweep_cli(str(path), "-o", str(out), "-q", "--workers", workers, "--set", setting)
    _wait_for_a_completed_run(out, proc)
    os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C: the whole foreground process group
    stdout, stderr = proc.communicate(timeout=90)
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stdout + stderr
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    assert [ln for ln in lines if not ln.startswith("sweep ")] == [lines[-1]], stderr
    match = re.fullmatch(r"interrupted: (\d) of 6 runs finished; resume with: (.+)", lines[-1])
    assert match is not None, lines[-1]
    finished = int(match.group(1))
    assert 1 <= finished < 6
    statuses = [r["status"] for r in read_rows(out / "summary.csv")]
    assert statuses.count("completed") == finished and "completed" in statuses
    assert set(statuses) <= {"completed", "interrupted", "pending"}
    command = shlex.split(match.group(2))
    assert command == [
        "musclerun",
        "sweep",
        str(path),
        "-o",
        str(out),
        "--set",
        setting,
        "--workers",
        workers,
        "-q",
    ]
    resumed = subprocess.run(  # the command as printed
        [sys.executable, "-m", "musclerun.cli", *command[1:]],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert resumed.returncode == 0, resumed.stderr
    assert f"{finished} skipped as already complete" in resumed.stdout
