"""The benchmarks run: ``make bench``'s measurements and report, and the sweep benchmark,
on tiny cases (the speed itself is measured by ``make bench``, not tested)."""

from __future__ import annotations

import dataclasses
import importlib
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
import pytest

from musclerun import steploop
from musclerun.expand import resolve

ROOT = Path(__file__).resolve().parents[1]
BENCHMARKS = ROOT / "benchmarks"
DURATION_S = 0.1  # simulated per run: enough for every code path, not for a number


def _benchmark(name: str) -> ModuleType:
    """A module of benchmarks/ (they import each other by their plain names)."""
    if str(BENCHMARKS) not in sys.path:
        sys.path.insert(0, str(BENCHMARKS))
    return importlib.import_module(name)


@pytest.fixture(scope="module")
def measured(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """One repetition of every measurement bench.py makes, at DURATION_S, in bench.py's
    layout (key -> list of repetitions), given as both trees."""
    measure, report, trees = _benchmark("measure"), _benchmark("report"), _benchmark("trees")
    after = trees.working_tree()
    log = tmp_path_factory.mktemp("bench") / "log.mcap"
    data: dict[str, list[Any]] = {
        "run": [measure.run_cases(DURATION_S)],
        "profile": [measure.profile(DURATION_S)],
        "compression": [measure.compression(DURATION_S, 1)],
        "replay_together": [[measure.replay_at(DURATION_S, 0.0) for _ in range(2)]],
        "budget": [measure.budget(DURATION_S, 1)],
        "start:python -c pass": [trees.process_seconds(after, [sys.executable, "-c", "pass"])],
        "start:musclerun --help": [trees.process_seconds(after, after.command("--help"))],
    }
    for name, workers, dask in report.SWEEPS:
        if dask is None:  # Dask's cluster takes seconds to start
            data[f"sweep:{name}"] = [measure.sweep(workers, dask, DURATION_S, 2)]
    for name, _, _, workers, _ in report.COMMAND_SWEEPS:  # 4 tiny runs, not the study's
        data[f"command:{name}"] = [measure.command(4, DURATION_S, workers)]
    measure.write_log(log, 0.5)
    return {"data": data, "precision": measure.precision(log), "tanh": measure.tanh_agreement()}


def test_the_measurements_report_what_they_ran(measured: dict[str, Any]) -> None:
    data = measured["data"]
    run = data["run"][0]
    assert run["duration_s"] == DURATION_S and run["off"]["steps"] > 0
    why = steploop.compiled_status()
    assert run["step_loop"] == ("compiled" if not why else f"python ({why})")
    assert data["sweep:1 worker"][0]["runs"] == 2
    assert data["sweep:1 worker"][0]["physics_s"] > 0  # the replay of the sweep's runs
    assert data["budget"][0]["runs"] == 1
    assert all(v is not None for v in data["start:musclerun --help"])
    assert set(data["compression"][0]) >= {"lz4", "zstd", "none"}
    command = data["command:small sweep, 16 x 10 s"][0]
    assert command["runs"] == 4 and command["command_s"] > command["physics_2_processes_s"] > 0
    assert [p["runs"] for p in command["replay_parts"]] == [2, 2]  # half the runs each


def test_the_report_and_the_readme_block_render_from_the_measurements(
    measured: dict[str, Any],
) -> None:
    bench, report = _benchmark("bench"), _benchmark("report")
    info = {**bench.machine(), "load_average_after": 0.0, "bench_wall_s": 0.0}  # as main()
    commits = {"before": "tiny", "after": "tiny"}
    data = {"before": measured["data"], "after": measured["data"]}
    rep = report.Report(info, commits, data, measured["precision"], DURATION_S)
    rep.summary["tanh_numpy_vs_libm"] = measured["tanh"]
    text = rep.text()
    assert "n/a" not in text.split("Dask")[0]  # every case before Dask's rows was measured
    record = {
        "machine": info,
        "trees": commits,
        "simulated_s_per_run": DURATION_S,
        "summary": rep.summary,
        "float32": measured["precision"],
    }
    block = report.speed_block(record)
    for name, runs, duration_s, workers, target in report.COMMAND_SWEEPS:
        ratio = rep.summary[report.command_key(name, workers)]["after"]["median"]
        line = next(
            x for x in block.splitlines() if f"`musclerun sweep` of {runs} x {duration_s:g} s" in x
        )
        assert line.endswith(f" | {ratio:.2f} | {target} |")  # the row, generated


def test_a_measurement_process_prints_its_record_for_bench() -> None:
    trees = _benchmark("trees")
    result = trees.measure(trees.working_tree(), "tanh")
    assert result is not None and result["values"] > 0


def test_the_batched_sweep_benchmark_steps_simulates_runs_bit_for_bit() -> None:
    bench_sweep = _benchmark("bench_sweep")
    study = bench_sweep.sixteen_runs(0.3)
    study = dataclasses.replace(study, runs=study.runs[:2])
    assert study.runs[0].experiment.substeps > 1  # several physics steps per period
    serial = bench_sweep.serial_stepping(study)
    batched = bench_sweep.batched_stepping([resolve(r.experiment) for r in study.runs], 1)
    np.testing.assert_array_equal(batched, serial)
    assert not np.array_equal(serial[0], serial[1])  # the two runs' coupling differs
    assert bench_sweep.pipeline(study, 1) > 0
