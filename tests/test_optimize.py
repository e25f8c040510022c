"""`musclerun optimize`: CMA-ES searches on the sweep executors.

The searches here run on the single joint (a few milliseconds of physics per evaluation).
Science: started where the joint is still (w_s + w_y below the Hopf line of the isolated
neuron, 0.5), a search for the largest swing finds the oscillating regime above it.
Engineering: the same history on 1 and 2 workers and after a resume; failed candidates
(a neuron above the Hopf line, couplings that are not convex) are recorded, not fatal;
best.yaml runs and scores what the history says; bad definitions are one-line errors.
"""

from __future__ import annotations

import csv
import json
import os
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from musclerun.analysis import analyze_log
from musclerun.optimize import expand_search, run_search
from musclerun.provenance import load_run
from musclerun.simulate import simulate
from musclerun.sweep import ExecutorChoice

ROOT = Path(__file__).resolve().parents[1]
HOPF = 4 / 10.0 + 0.05 / 0.5  # the single joint's Hopf line: w_y = 0.5


def search_file(folder: Path, optimize: dict, **changes) -> Path:
    """experiments/single_joint.yaml with an optimize section, 4 s runs, 50 Hz logs."""
    data = yaml.safe_load((ROOT / "experiments" / "single_joint.yaml").read_text())
    data["model"] = str(ROOT / "models" / "single_joint.xml")
    data["duration_s"] = 4.0
    data["log"] = {"rate_hz": 50.0}
    data["neuron"]["w_s"] = 0.2  # the start: w_s + w_y = 0.25, below the Hopf line
    data.update(changes)
    data["optimize"] = optimize
    path = folder / "search.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


AMPLITUDE = {
    "parameters": {"neuron.w_s": [0.0, 1.0]},
    "objective": {"maximize": "joint_amplitude_deg.hinge"},
    "seeds": [0],
    "method": {"population": 6, "sigma0": 0.3, "seed": 1},
    "budget": {"generations": 4},
}


def cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "musclerun.cli", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=300,
    )


def rows(path: Path) -> list[dict[str, str]]:
    with path.open() as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def amplitude_search(tmp_path_factory: pytest.TempPathFactory):
    folder = tmp_path_factory.mktemp("amp")
    path = search_file(folder, AMPLITUDE)
    result = run_search(expand_search(path), folder / "out", executor=ExecutorChoice(workers=1))
    return path, folder / "out", result


def test_a_search_finds_the_oscillating_regime_from_a_still_start(amplitude_search) -> None:
    path, out, result = amplitude_search
    history = rows(out / "history.csv")
    assert len(history) == 4 * 6  # generations x candidates x seeds
    start = analyze_log(
        simulate(
            load_run(
                ROOT / "experiments" / "single_joint.yaml", ["neuron.w_s=0.2"], duration_s=4.0
            ),
            out.parent / "start.mcap",
        ).log_path,
        write=False,
    ).metrics["joint_amplitude_deg"]["hinge"]
    best = result.best
    assert best is not None and best.score.status == "ok"
    assert start < 2.0  # still: the start is below the Hopf line
    assert best.score.score > 10 * max(start, 1.0)
    # the oscillation needs w_s + w_y beyond the Hopf line of the isolated neuron
    assert best.values["neuron.w_s"] + 0.05 > HOPF
    # the best score is the best of the history
    top = max(float(r["score"]) for r in history if r["status"] == "ok")
    assert best.score.score == pytest.approx(top, rel=1e-11)  # history.csv: 12 digits


def test_best_yaml_runs_and_scores_what_the_history_says(amplitude_search, tmp_path) -> None:
    path, out, result = amplitude_search
    best = out / "best.yaml"
    text = best.read_text()
    assert text.startswith("# Found by 'musclerun optimize")
    assert "optimize" not in yaml.safe_load(text)
    log = tmp_path / "best.mcap"
    done = cli("simulate", str(best), "-o", str(log), "-q")
    assert done.returncode == 0, done.stderr
    amplitude = analyze_log(log, write=False).metrics["joint_amplitude_deg"]["hinge"]
    assert result.best is not None
    assert amplitude == pytest.approx(result.best.score.score, rel=1e-9)


def test_best_yaml_names_its_model_relative_to_its_folder(tmp_path) -> None:
    # a project folder with its own model, the search folder inside it
    project = tmp_path / "project"
    (project / "models").mkdir(parents=True)
    (project / "models" / "single_joint.xml").write_bytes(
        (ROOT / "models" / "single_joint.xml").read_bytes()
    )
    path = search_file(project, {**AMPLITUDE, "budget": {"generations": 1}})
    data = yaml.safe_load(path.read_text())
    data["model"] = "models/single_joint.xml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    run_search(expand_search(path), project / "out" / "search", executor=ExecutorChoice(workers=1))
    best = yaml.safe_load((project / "out" / "search" / "best.yaml").read_text())
    assert best["model"] == "../../models/single_joint.xml"
    # the project moves: best.yaml still finds its model, from any working directory
    moved = tmp_path / "moved"
    project.rename(moved)
    best_file = moved / "out" / "search" / "best.yaml"
    checked = cli("validate", str(best_file), "--no-matrix", cwd=tmp_path)
    assert checked.returncode == 0, checked.stderr
    assert f"model: {moved / 'models' / 'single_joint.xml'}" in checked.stdout
    log = moved / "best.mcap"
    done = cli("simulate", str(best_file), "-o", str(log), "-q", "--duration", "0.5", cwd=moved)
    assert done.returncode == 0 and log.is_file(), done.stderr


def test_the_figures_are_written(amplitude_search) -> None:
    _, out, _ = amplitude_search
    for name in ("convergence.png", "search.png"):
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000


def test_two_workers_and_a_resume_give_the_same_history(amplitude_search, tmp_path) -> None:
    path, out, _ = amplitude_search
    reference = (out / "history.csv").read_text()
    two = tmp_path / "two"
    run_search(expand_search(path), two, executor=ExecutorChoice(workers=2))
    assert (two / "history.csv").read_text() == reference
    # keep the first generation only, as if the search had stopped after it
    lines = (two / "generations.jsonl").read_text().splitlines()
    (two / "generations.jsonl").write_text(lines[0] + "\n")
    (two / "history.csv").unlink()
    resumed = run_search(expand_search(path), two, executor=ExecutorChoice(workers=2), resume=True)
    assert resumed.resumed == 1
    assert (two / "history.csv").read_text() == reference


def test_dask_gives_the_same_history(amplitude_search, tmp_path) -> None:
    pytest.importorskip("dask.distributed")

    def fail(signum: int, frame: object) -> None:
        raise TimeoutError("a Dask LocalCluster search took more than 120 s")

    path, out, _ = amplitude_search
    old = signal.signal(signal.SIGALRM, fail)
    signal.alarm(120)
    try:
        result = run_search(
            expand_search(path), tmp_path / "dask", executor=ExecutorChoice(workers=2, dask="local")
        )
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    assert result.executor == "dask local"
    assert (tmp_path / "dask" / "history.csv").read_text() == (out / "history.csv").read_text()


def test_ctrl_c_stops_a_search_that_resume_continues(amplitude_search, tmp_path) -> None:
    path, out, _ = amplitude_search
    reference = (out / "history.csv").read_text()
    target = tmp_path / "stopped"
    slow = search_file(tmp_path, {**AMPLITUDE}, duration_s=4.0)
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "musclerun.cli",
            "optimize",
            str(slow),
            "-o",
            str(target),
            "--workers",
            "1",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 120
    gens = target / "generations.jsonl"
    while time.monotonic() < deadline and proc.poll() is None:
        if gens.is_file() and gens.read_text().count("\n") >= 1:
            break
        time.sleep(0.02)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    if proc.returncode == 0:
        pytest.skip("the search finished before the signal (machine too fast for this test)")
    assert proc.returncode == 130, err
    assert "--resume" in err and "Traceback" not in err
    done = gens.read_text().count("\n")
    assert 1 <= done < 4
    again = cli("optimize", str(slow), "-o", str(target), "--workers", "1")
    assert again.returncode != 0 and "--resume" in again.stderr  # not silently restarted
    resumed = cli("optimize", str(slow), "-o", str(target), "--workers", "1", "--resume")
    assert resumed.returncode == 0, resumed.stderr
    assert (target / "history.csv").read_text() == reference


def test_the_printed_resume_command_continues_the_search_as_printed(tmp_path) -> None:
    # started with a --set (which search.yaml records) and an output folder with a blank
    slow = search_file(tmp_path, {**AMPLITUDE}, duration_s=4.0)
    target = tmp_path / "stopped search"
    setting = "initial_state.b=[0.2, 0.8]"
    started = ["optimize", str(slow), "-o", str(target), "--set", setting, "--workers", "1"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "musclerun.cli", *started],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 120
    gens = target / "generations.jsonl"
    while time.monotonic() < deadline and proc.poll() is None:
        if gens.is_file() and gens.read_text().count("\n") >= 1:
            break
        time.sleep(0.02)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    if proc.returncode == 0:
        pytest.skip("the search finished before the signal (machine too fast for this test)")
    assert proc.returncode == 130, err
    line = err.strip().splitlines()[-1]
    assert line.startswith("interrupted: ") and "; continue with: " in line, err
    command = shlex.split(line.split("; continue with: ", 1)[1])
    assert command == ["musclerun", *started, "--resume"]
    resumed = subprocess.run(
        [sys.executable, "-m", "musclerun.cli", *command[1:], "-q"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert resumed.returncode == 0, resumed.stderr
    assert "resumed after" in resumed.stderr
    assert gens.read_text().count("\n") == AMPLITUDE["budget"]["generations"]
    # what it continued is the search it was started as: the --set is in every evaluation
    config = yaml.safe_load(next((target / "evaluations").rglob("config.yaml")).read_text())
    assert config["initial_state"]["b"] == [0.2, 0.8]


def test_failed_candidates_are_recorded_and_the_search_goes_on(tmp_path) -> None:
    # w_y up to 0.8 crosses the Hopf line (0.5): those candidates fail before simulating
    optimize = {
        "parameters": {"neuron.w_y": [0.0, 0.8], "neuron.w_s": [0.0, 1.0]},
        "objective": {"maximize": "joint_amplitude_deg.hinge"},
        "method": {"population": 8, "sigma0": 0.5, "seed": 2},
        "budget": {"generations": 2},
    }
    result = run_search(
        expand_search(search_file(tmp_path, optimize)),
        tmp_path / "o",
        executor=ExecutorChoice(workers=1),
    )
    history = rows(tmp_path / "o" / "history.csv")
    assert len(history) == 16
    failed = [r for r in history if r["status"] == "failed"]
    ok = [r for r in history if r["status"] == "ok"]
    assert failed and ok
    for r in failed:
        assert float(r["neuron.w_y"]) >= HOPF
        assert "not attractoring" in r["reason"] and "Hopf line" in r["reason"]
        assert not list((tmp_path / "o" / "evaluations").rglob("log.mcap"))
    assert all(float(r["neuron.w_y"]) < HOPF for r in ok)
    assert result.best is not None and result.best.score.status == "ok"


def test_constraints_rank_feasible_candidates_first(tmp_path) -> None:
    optimize = {
        "parameters": {"neuron.w_s": [0.0, 1.0]},
        "objective": {
            "minimize": "joint_frequency_hz.hinge",
            "constraints": {"joint_amplitude_deg.hinge": ">= 20"},
        },
        "method": {"population": 6, "sigma0": 0.3, "seed": 0},
        "budget": {"evaluations": 12},
    }
    result = run_search(
        expand_search(search_file(tmp_path, optimize)),
        tmp_path / "o",
        executor=ExecutorChoice(workers=1),
    )
    history = rows(tmp_path / "o" / "history.csv")
    for r in history:
        if r["status"] == "ok":
            assert float(r["joint_amplitude_deg.hinge"]) >= 20
        elif r["status"] == "infeasible":
            assert float(r["joint_amplitude_deg.hinge"]) < 20
    best = result.best
    assert best is not None
    if any(r["status"] == "ok" for r in history):
        assert best.score.status == "ok"
        low = min(float(r["score"]) for r in history if r["status"] == "ok")
        assert best.score.score == pytest.approx(low, rel=1e-11)


@pytest.mark.parametrize(
    ("change", "words"),
    [
        ({"parameters": {"neuron.w_s": [1.0, 0.5]}}, ["neuron.w_s", "low must be below high"]),
        ({"parameters": {"neuron.nope": [0, 1]}}, ["optimize.parameters.neuron.nope", "w_s"]),
        ({"objective": {"maximize": "speed_of_light"}}, ["unknown metric", "speed_of_light"]),
        (
            {"objective": {"maximize": "forward_sped_m_per_s"}},
            ["unknown metric", "did you mean forward_speed_m_per_s"],
        ),
        ({"objective": {"maximize": "r_tri", "minimize": "r_tri"}}, ["exactly one of"]),
        ({"objective": {"maximize": "r_tri", "constraints": {"tcs": "about 1"}}}, ["operator"]),
        ({"budget": {"evaluations": 3}}, ["optimize.budget.evaluations", "one generation"]),
        ({"method": {"name": "nelder-mead"}}, ["optimize.method.name", "cmaes"]),
        ({"seeds": [0, 0]}, ["each seed once"]),
    ],
)
def test_a_bad_search_is_one_line_naming_the_field(tmp_path, change, words) -> None:
    path = search_file(tmp_path, {**AMPLITUDE, **change})
    done = cli("optimize", str(path), "-o", str(tmp_path / "o"))
    assert done.returncode != 0
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in done.stderr, done.stderr
    assert str(path) in lines[0]
    for word in words:
        assert word in lines[0]
    assert not (tmp_path / "o").exists()


def test_an_objective_the_robot_does_not_have_stops_with_one_line(tmp_path) -> None:
    path = search_file(tmp_path, {**AMPLITUDE, "objective": {"maximize": "r_tri"}})
    done = cli("optimize", str(path), "-o", str(tmp_path / "o"), "--workers", "1", "-q")
    assert done.returncode != 0
    assert "Traceback" not in done.stderr
    assert "r_tri" in done.stderr and "joint_amplitude_deg" in done.stderr


def test_a_misspelt_member_of_a_per_joint_metric_is_answered_with_the_closest() -> None:
    from musclerun.optimize.score import MetricMissing, metric_value

    metrics = {"kind": "joint", "joint_amplitude_deg": {"hinge": 30.0}, "duration_s": 4.0}
    assert metric_value(metrics, "joint_amplitude_deg.hinge") == 30.0
    with pytest.raises(MetricMissing, match="did you mean joint_amplitude_deg.hinge\\?"):
        metric_value(metrics, "joint_amplitude_deg.hing")


def test_simulate_and_sweep_refuse_a_search_file(tmp_path) -> None:
    path = search_file(tmp_path, AMPLITUDE)
    for command in (["simulate", str(path)], ["sweep", str(path)]):
        done = cli(*command, "-o", str(tmp_path / "x"))
        assert done.returncode != 0 and "musclerun optimize" in done.stderr, done.stderr


@pytest.mark.parametrize(
    "path",
    sorted(p for p in (ROOT / "experiments").glob("*.yaml") if "optimize:" in p.read_text()),
    ids=lambda p: p.name,
)
def test_every_search_file_is_valid(path) -> None:
    search = expand_search(path)
    assert search.generations >= 1 and search.keys
    done = cli("validate", str(path), "--no-matrix")
    assert done.returncode == 0 and "search:" in done.stdout, done.stderr


def test_generations_record_every_candidate(amplitude_search) -> None:
    _, out, result = amplitude_search
    lines = (out / "generations.jsonl").read_text().splitlines()
    assert len(lines) == 4
    first = json.loads(lines[0])
    assert len(first["candidates"]) == 6
    u = first["candidates"][0]["u"]
    assert all(0.0 <= x <= 1.0 for x in u)
    assert os.path.isfile(out / "search.yaml")


# ------------------------------------------------------------------- the README's searches


def _block(name: str) -> str:
    text = (ROOT / "README.md").read_text()
    start = text.index(f"<!-- results:{name} -->")
    return text[start : text.index(f"<!-- /results:{name} -->")]


def _r_tri(values: dict, seeds: list[int], duration_s: float) -> float:
    """The worse seed's R_tri of search_tripod.yaml's experiment with ``values``."""
    search = expand_search(ROOT / "experiments" / "search_tripod.yaml")
    out = []
    for seed in seeds:
        exp = search.experiment(values, seed, "test")
        from musclerun.expand import resolve

        run = resolve(exp, "test")
        path = (
            Path(os.environ.get("TMPDIR", "/tmp")) / f"musclerun_search_{os.getpid()}_{seed}.mcap"
        )
        try:
            simulate(run, path)
            out.append(analyze_log(path, write=False).metrics["r_tri"])
        finally:
            path.unlink(missing_ok=True)
    return min(out)


def test_the_readme_search_results_are_what_the_searches_found(tmp_path) -> None:
    """figures/searches.json is what 'make searches' measured; the README shows it, and
    the physics gives it again: the best candidate of method seed 0, two of the random
    points, and the fast tripod on a seed it never saw."""
    record = json.loads((ROOT / "figures" / "searches.json").read_text())
    tripod, fast = record["tripod"], record["fast"]
    block = _block("search-tripod")
    best0 = tripod["searches"]["0"]
    row = next(line for line in block.splitlines() if line.startswith("| 0 |"))
    assert f"| {best0['best_score']:.3f} |" in row
    # the metrics have METRIC_DIGITS (10) significant digits
    assert _r_tri(best0["best_values"], [0, 1], tmp_path) == pytest.approx(
        best0["best_score"], rel=1e-9
    )
    points = tripod["random_points"]
    for level in ("0.95", "0.98"):
        k = sum(p["min_r_tri"] >= float(level) for p in points)
        assert k == tripod[f"random_{level}"] and f"{k} of {len(points)} reach {level}" in block
    for p in points[:2]:
        assert _r_tri(p["values"], [0, 1], tmp_path) == pytest.approx(p["min_r_tri"], rel=1e-9)
    fast_block = _block("search-fast-tripod")
    unseen = fast["unseen"]["3"]
    metrics = analyze_log(
        simulate(
            load_run(ROOT / "experiments" / "hexapod_fast_tripod.yaml", seed=3),
            Path(os.environ.get("TMPDIR", "/tmp")) / f"musclerun_fast_{os.getpid()}.mcap",
        ).log_path,
        write=False,
    ).metrics
    assert metrics["forward_speed_body_lengths_per_s"] == pytest.approx(
        unseen["forward_speed_body_lengths_per_s"], rel=1e-9
    )
    assert metrics["gait_label"] == unseen["gait_label"] == "tripod"
    assert (
        f"| {unseen['forward_speed_body_lengths_per_s']:.3f} | {unseen['r_tri']:.3f} |"
        in fast_block
    )
    assert f"best mean speed {fast['best_score']:.3f} BL/s" in fast_block


def test_a_search_over_scenarios_scores_every_candidate_on_each(tmp_path) -> None:
    # the sweep section's points are scenarios (terrains, pushes, stiffer muscles ...):
    # each candidate is simulated on every one, on every seed; min is the worst of them
    optimize = {
        **AMPLITUDE,
        "objective": {"maximize": "joint_amplitude_deg.hinge", "over_seeds": "min"},
        "seeds": [0, 1],
        "budget": {"generations": 2},
    }
    path = search_file(tmp_path, optimize, sweep={"grid": {"muscle.K_s_N": [60.0, 140.0]}})
    search = expand_search(path)
    assert search.scenario_ids == ("muscle.K_s_N=60", "muscle.K_s_N=140")
    assert search.evaluations_per_generation == 6 * 2 * 2
    result = run_search(search, tmp_path / "o", executor=ExecutorChoice(workers=1))
    history = rows(tmp_path / "o" / "history.csv")
    assert len(history) == 2 * 6 * 4
    for c in result.generations[0]:
        assert {(e.scenario, e.seed) for e in c.evaluations} == {
            (s, seed) for s in search.scenario_ids for seed in (0, 1)
        }
        if c.score.status == "ok":
            values = [v["joint_amplitude_deg.hinge"] for v in c.score.per_evaluation.values()]
            assert c.score.score == min(values)
    first = [r for r in history if r["generation"] == "0" and r["candidate"] == "0"]
    assert sorted({r["scenario"] for r in first}) == sorted(search.scenario_ids)
    # the scenario's stiffness was simulated: the logged experiment has it
    cfg = yaml.safe_load(
        (tmp_path / "o" / "evaluations" / "g0000" / "c000.s01.seed=0" / "config.yaml").read_text()
    )
    assert cfg["muscle"]["K_s_N"] == 140.0
    text = (tmp_path / "o" / "best.yaml").read_text()
    header = " ".join(line[2:].strip() for line in text.splitlines() if line.startswith("# "))
    assert "x 2 scenarios" in header and "muscle.K_s_N=60, seed 1:" in header


def test_an_evaluation_budget_runs_exactly_that_many_simulations(tmp_path) -> None:
    # 2 seeds x 2 scenarios: a candidate is 4 simulations, a generation of 3 is 12, and a
    # budget of 36 evaluations is 3 generations: 36 simulations, not 72 nor 18
    optimize = {
        **AMPLITUDE,
        "seeds": [0, 1],
        "method": {"population": 3, "sigma0": 0.3, "seed": 1},
        "budget": {"evaluations": 36},
    }
    path = search_file(
        tmp_path, optimize, duration_s=0.5, sweep={"grid": {"muscle.K_s_N": [60.0, 140.0]}}
    )
    search = expand_search(path)
    assert (search.generations, search.evaluations_per_generation) == (3, 12)
    result = run_search(search, tmp_path / "o", executor=ExecutorChoice(workers=1))
    simulated = list((tmp_path / "o" / "evaluations").rglob("run.json"))
    assert len(simulated) == 36 == result.evaluations
    assert len(rows(tmp_path / "o" / "history.csv")) == 36
    assert len({p.parent.parent.name for p in simulated}) == 3  # g0000 .. g0002
    # a budget that is not a whole number of generations is not overspent
    fewer = expand_search(path, ["optimize.budget.evaluations=35"])
    assert fewer.generations * fewer.evaluations_per_generation == 24
    done = cli("validate", str(path), "--no-matrix")
    assert done.returncode == 0, done.stderr
    assert "3 generations x 3 candidates x 2 seeds x 2 scenarios = 36 evaluations" in done.stdout


def test_a_scenario_key_cannot_also_be_searched(tmp_path) -> None:
    path = search_file(tmp_path, AMPLITUDE, sweep={"grid": {"neuron.w_s": [0.1, 0.2]}})
    done = cli("optimize", str(path), "-o", str(tmp_path / "o"))
    assert done.returncode != 0 and "both searched" in done.stderr
    path = search_file(tmp_path, AMPLITUDE, sweep={"grid": {"muscle.K_s_N": [60.0]}, "seeds": 2})
    done = cli("optimize", str(path), "-o", str(tmp_path / "o"))
    assert done.returncode != 0 and "optimize.seeds" in done.stderr


# ------------------------------------------------------------- scoring, method and bounds


def _evaluations(*rows: dict | None) -> list:
    """One completed evaluation per metrics row (None: a run that went unstable)."""
    from musclerun.optimize.score import Evaluation

    return [
        Evaluation(i, "completed", "", row)
        if row is not None
        else Evaluation(i, "unstable", "NaN", {})
        for i, row in enumerate(rows)
    ]


def test_scores_rank_ok_before_infeasible_before_failed() -> None:
    from musclerun.config import ObjectiveConfig
    from musclerun.optimize.score import score_candidate

    objective = ObjectiveConfig.model_validate(
        {"maximize": "speed", "constraints": {"tcs": "<= 0.1", "r_tri": ">= 0.9"}}
    )

    def score(*rows):
        return score_candidate(objective, _evaluations(*rows))

    good = score({"speed": 0.2, "tcs": 0.05, "r_tri": 0.95})
    slow = score({"speed": 0.1, "tcs": 0.1, "r_tri": 0.9})  # on the bounds: feasible
    near = score({"speed": 5.0, "tcs": 0.15, "r_tri": 0.95})  # misses tcs <= 0.1 by 0.05
    far = score({"speed": 9.0, "tcs": 0.5, "r_tri": 0.5})  # misses both: 0.4 + 0.4
    undefined = score({"speed": None, "tcs": 0.0, "r_tri": 1.0})
    crashed = score({"speed": 1.0, "tcs": 0.0, "r_tri": 1.0}, None)
    assert [s.status for s in (good, slow, near, far, undefined, crashed)] == [
        "ok",
        "ok",
        "infeasible",
        "infeasible",
        "failed",
        "failed",
    ]
    assert near.violation == pytest.approx(0.05) and far.violation == pytest.approx(0.8)
    assert "seed 1: unstable" in crashed.reason and "speed undefined" in undefined.reason
    ranked = sorted([crashed, far, near, slow, undefined, good], key=lambda s: s.loss)
    assert ranked[:4] == [good, slow, near, far]  # the failed two last, in either order
    # minimizing: the smaller score ranks first; "<" and ">" are strict
    strict = ObjectiveConfig.model_validate(
        {"minimize": "tcs", "constraints": {"speed": "> 0.1", "r_tri": "< 1"}}
    )
    low = score_candidate(strict, _evaluations({"tcs": 0.01, "speed": 0.2, "r_tri": 0.9}))
    high = score_candidate(strict, _evaluations({"tcs": 0.02, "speed": 0.2, "r_tri": 0.9}))
    edge = score_candidate(strict, _evaluations({"tcs": 0.0, "speed": 0.1, "r_tri": 1.0}))
    assert low.status == high.status == "ok" and low.loss < high.loss
    assert edge.status == "infeasible"


def test_over_seeds_mean_or_the_worst_seed() -> None:
    from musclerun.config import ObjectiveConfig
    from musclerun.optimize.score import score_candidate

    rows = ({"speed": 0.1}, {"speed": 0.4}, {"speed": 0.25})
    for direction, worst in (("maximize", 0.1), ("minimize", 0.4)):
        mean = ObjectiveConfig.model_validate({direction: "speed"})
        least = ObjectiveConfig.model_validate({direction: "speed", "over_seeds": "min"})
        assert score_candidate(mean, _evaluations(*rows)).score == pytest.approx(0.25)
        assert score_candidate(least, _evaluations(*rows)).score == pytest.approx(worst)


def test_the_method_seed_decides_the_candidates_and_keeps_them_in_the_box() -> None:
    from musclerun.optimize.method import CMAES

    def generations(seed: int) -> list:
        es = CMAES([0.05, 0.95, 0.5], 0.6, 8, seed)  # near the edges, with a wide step
        out = []
        for _ in range(3):
            asked = es.ask()
            out.append(asked)
            es.tell(asked, [float(np.sum((u - 0.3) ** 2)) for u in asked])
        return out

    a, again, b = generations(1), generations(1), generations(2)
    for x, y in zip(a, again, strict=True):
        np.testing.assert_array_equal(x, y)
    assert not np.allclose(a[0], b[0])
    for gen in a + b:
        assert gen.shape == (8, 3) and np.all((gen >= 0.0) & (gen <= 1.0))


def test_normalised_coordinates_map_onto_the_bounds(tmp_path) -> None:
    optimize = {**AMPLITUDE, "parameters": {"neuron.w_s": [0.1, 0.5], "neuron.w_y": [0.05, 0.1]}}
    search = expand_search(search_file(tmp_path, optimize))
    assert search.values([0.0, 0.0]) == {"neuron.w_s": 0.1, "neuron.w_y": 0.05}
    assert search.values([1.0, 1.0]) == {"neuron.w_s": 0.5, "neuron.w_y": 0.1}
    assert search.values([0.5, 0.2]) == pytest.approx({"neuron.w_s": 0.3, "neuron.w_y": 0.06})
    # the start is the file's own values (w_s 0.2, w_y 0.05) in normalised coordinates
    np.testing.assert_allclose(search.x0, [0.25, 0.0])
    assert search.values(search.x0) == pytest.approx({"neuron.w_s": 0.2, "neuron.w_y": 0.05})
