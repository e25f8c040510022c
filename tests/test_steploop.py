"""The compiled step loop gives the Python loop's log, byte for byte (musclerun.steploop)."""

from __future__ import annotations

import ctypes
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from musclerun import extensions, steploop
from musclerun.config import load_experiment
from musclerun.errors import MusclerunError, SimulationFailed, SimulationUnstable
from musclerun.events import Schedule
from musclerun.expand import resolve
from musclerun.record import read_log
from musclerun.simulate import simulate

ROOT = Path(__file__).resolve().parents[1]
EXP = ROOT / "experiments"

EVENTS = [
    "environment.terrain={kind: rough, amplitude_m: 0.004, wavelength_m: 0.05}",
    "environment.payload_kg=0.1",
    "environment.pushes=[{time_s: 0.733, impulse_N_s: [0, 0.2, 0], duration_s: 0.1},"
    " {time_s: 1.5, impulse_N_s: [0.3, 0, 0.1], duration_s: 0.05}]",
    "environment.damage=[{leg: R2, time_s: 1.01, kind: amputate},"
    " {leg: L1, time_s: 1.7, kind: paralyse}]",
]
CASES = {
    "hexapod": ("hexapod_tripod.yaml", ["duration_s=2"]),
    # control and log at every physics step
    "every_step": (
        "hexapod_tripod.yaml",
        ["duration_s=0.6", "control_period_s=0.002", "log.rate_hz=500"],
    ),
    "events": ("hexapod_tripod.yaml", ["duration_s=2", *EVENTS]),
    # chunks of 30 s: the sampler's and the scene's rows fill up between two chunk ends
    "full_rows": (
        "hexapod_tripod.yaml",
        ["duration_s=4", "log.flush_interval_s=30", "log.scene_rate_hz=100"],
    ),
    "quadruped": ("quadruped_trot.yaml", ["duration_s=2"]),
    "arm": ("arm.yaml", ["duration_s=2"]),
    "single_leg": ("single_leg.yaml", ["duration_s=2"]),
}


def _needs_compiled() -> None:
    """Skips where the compiled loop cannot run; fails where it is built from another
    version of its source (a comparison with an old build would test nothing)."""
    if extensions.load("_steploop").stale:
        pytest.fail(steploop.compiled_status())
    why = steploop.compiled_status()
    if why:
        pytest.skip(f"the compiled step loop is not available here: {why}")


def _log(tmp_path: Path, name: str, mode: str, exp: str, sets: list[str]) -> tuple[Path, object]:
    os.environ[steploop.MODE_ENV] = mode
    try:
        path = EXP / exp
        out = tmp_path / f"{name}.{mode}.mcap"
        try:
            result = simulate(resolve(load_experiment(path, sets), path), out)
        except (SimulationUnstable, SimulationFailed) as e:
            result = str(e)
        return out, result
    finally:
        del os.environ[steploop.MODE_ENV]


@pytest.mark.parametrize("case", list(CASES))
def test_compiled_loop_writes_the_python_loops_log(tmp_path: Path, case: str) -> None:
    _needs_compiled()
    exp, sets = CASES[case]
    py, py_result = _log(tmp_path, case, "python", exp, sets)
    c, c_result = _log(tmp_path, case, "compiled", exp, sets)
    assert py.read_bytes() == c.read_bytes()
    assert getattr(py_result, "steps", None) == getattr(c_result, "steps", None)


def test_an_unstable_run_stops_at_the_same_check_with_the_same_message(tmp_path: Path) -> None:
    _needs_compiled()
    sets = [
        "duration_s=1",
        "timestep_s=0.01",
        "control_period_s=0.01",
        "muscle.K_s_N=1e6",
        "muscle.gamma_N_s_per_m=0",
        "muscle.F_max_N=1e6",
    ]
    py, py_msg = _log(tmp_path, "unstable", "python", "hexapod_tripod.yaml", sets)
    c, c_msg = _log(tmp_path, "unstable", "compiled", "hexapod_tripod.yaml", sets)
    assert isinstance(py_msg, str) and "became unstable at t = " in py_msg
    assert "mjWARN_BADQACC" in py_msg  # MuJoCo's warning reached its Python handler
    assert c_msg == py_msg
    assert py.read_bytes() == c.read_bytes()


def _small_memory_hexapod(tmp_path: Path, memory: str = "28K", height_m: float = 0.3) -> Path:
    """The hexapod with too little memory for its contact solver, dropped from 0.3 m:
    ``mj_forward`` at the start runs, and MuJoCo's mju_error stops ``mj_step`` once the feet
    touch the ground (with less memory, standing: already while the run is prepared)."""
    xml = (ROOT / "models" / "hexapod.xml").read_text()
    for old, new in (
        ('<size memory="4M"/>', f'<size memory="{memory}"/>'),
        ('<body name="torso" pos="0 0 0.09">', f'<body name="torso" pos="0 0 {height_m}">'),
    ):
        assert xml.count(old) == 1
        xml = xml.replace(old, new)
    path = tmp_path / "small_memory.xml"
    path.write_text(xml)
    return path


def test_a_mujoco_error_stops_both_loops_at_the_same_period(tmp_path: Path) -> None:
    """mju_error inside a segment: both loops stop in the same period with MuJoCo's text,
    the log is finished with every complete sample and says 'failed', byte for byte the
    same; the compiled loop's jump out of MuJoCo leaves the process running."""
    _needs_compiled()
    sets = ["duration_s=2", f"model={_small_memory_hexapod(tmp_path)}"]
    py, py_msg = _log(tmp_path, "mj_error", "python", "hexapod_tripod.yaml", sets)
    c, c_msg = _log(tmp_path, "mj_error", "compiled", "hexapod_tripod.yaml", sets)
    assert isinstance(py_msg, str) and "MuJoCo stopped the run at t = " in py_msg
    assert "mj_stackAlloc" in py_msg and "\n" not in py_msg
    assert c_msg == py_msg
    assert py.read_bytes() == c.read_bytes()
    log = read_log(c)
    run = log.metadata["musclerun.run"]
    assert log.complete and run["status"] == "failed" and run["message"] == c_msg
    assert 0 < float(run["sim_time_s"]) < 2.0
    assert len(log.stream("/neurons")) > 10  # the samples before the error are kept


@pytest.mark.parametrize(
    ("memory", "height_m", "says"),
    [("28K", 0.3, "MuJoCo stopped the run at t = "), ("4K", 0.09, "while the run was prepared")],
)
def test_a_mujoco_error_is_one_error_line_of_the_cli(
    tmp_path: Path, memory: str, height_m: float, says: str
) -> None:
    model = _small_memory_hexapod(tmp_path, memory, height_m)
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "musclerun.cli",
            "simulate",
            str(EXP / "hexapod_tripod.yaml"),
            "--set",
            "duration_s=2",
            "--set",
            f"model={model}",
            "-o",
            str(tmp_path / "x.mcap"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode != 0 and "Traceback" not in out.stderr
    errors = [line for line in out.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and says in errors[0] and "mj_stackAlloc" in errors[0], out.stderr
    if height_m > 0.09:  # stopped in the run: its log is finished and says so
        assert read_log(tmp_path / "x.mcap").metadata["musclerun.run"]["status"] == "failed"


def test_without_a_log_both_loops_end_in_the_same_state() -> None:
    _needs_compiled()
    path = EXP / "hexapod_tripod.yaml"
    qpos = {}
    for mode in ("python", "compiled"):
        os.environ[steploop.MODE_ENV] = mode
        try:
            run = resolve(load_experiment(path, ["duration_s=1"]), path)
            result = simulate(run, None, log_enabled=False)
        finally:
            del os.environ[steploop.MODE_ENV]
        assert result.steps == 500
        qpos[mode] = np.array(run.body.data.qpos)
    assert qpos["python"].tobytes() == qpos["compiled"].tobytes()


def test_obstacle_readouts_run_the_python_loop(tmp_path: Path) -> None:
    """/obstacles is read in Python: auto takes the Python loop, compiled is refused."""
    path = EXP / "hexapod_tripod.yaml"
    sets = [
        "duration_s=0.2",
        "environment.obstacles=[{kind: box, distance_m: 0.3, size_m: [0.05, 0.3, 0.03]}]",
    ]
    run = resolve(load_experiment(path, sets), path)
    assert simulate(run, tmp_path / "auto.mcap").status == "completed"
    os.environ[steploop.MODE_ENV] = "compiled"
    try:
        with pytest.raises(MusclerunError, match="not a gather"):
            simulate(resolve(load_experiment(path, sets), path), tmp_path / "c.mcap")
    finally:
        del os.environ[steploop.MODE_ENV]


def test_an_unknown_loop_mode_names_the_valid_ones(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(steploop.MODE_ENV, "fast")
    with pytest.raises(MusclerunError, match="valid values are auto, python, compiled"):
        steploop.mode()


def test_next_change_is_the_next_period_at_which_apply_acts() -> None:
    """Schedule.next_change against apply() itself, period by period."""
    path = EXP / "hexapod_tripod.yaml"
    dt = 0.01
    run = resolve(load_experiment(path, ["duration_s=3", *EVENTS]), path)
    schedule = Schedule.of(run.experiment.environment, run.body, dt, "test")

    def state() -> tuple[tuple[bool, bool], ...]:
        return tuple((e.started, e.ended) for e in schedule.events)

    changes = []
    for k in range(300):
        before = state()
        schedule.apply(k, k * dt)
        if state() != before:
            changes.append(k)
    schedule.restore()
    assert len(changes) == 6  # four starts, two push ends
    predicted = []
    k = 0
    schedule.apply(0, 0.0)
    while True:
        nxt = schedule.next_change(k)
        if nxt is None:
            break
        for j in range(k + 1, nxt + 1):
            schedule.apply(j, j * dt)
        predicted.append(nxt)
        k = nxt
    schedule.restore()
    assert predicted == changes


class _OffByOneBit:
    """The extension, except that its tanh inner loop's first value is one bit off."""

    def __init__(self, module: object) -> None:
        self._module = module

    def inner_ops(self, tanh: object, matmul: object, a: int, n: int, *rest: object) -> None:
        self._module.inner_ops(tanh, matmul, a, n, *rest)  # type: ignore[attr-defined]
        first = np.frombuffer((ctypes.c_double * n).from_address(a), dtype=np.float64)
        first[0] = np.nextafter(first[0], np.inf)


def test_the_inner_loop_check_finds_a_differing_bit() -> None:
    """numpy's inner loops, as the compiled loop calls them, give the ufunc calls' bits;
    a loop one bit off is found (and the compiled loop would not be used)."""
    _needs_compiled()
    module = steploop._compiled()[0]
    assert steploop._inner_loops_differ(module) == ""
    assert "differs from the ufunc call" in steploop._inner_loops_differ(_OffByOneBit(module))
