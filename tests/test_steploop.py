"""The compiled step loop gives the Python loop's log, byte for byte (musclerun.steploop)."""

from __future__ import annotations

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
from musclerun.neuron_parameters import KEYS, PARAMETERS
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
# one muscle's neuron with every declared parameter away from its default, so that the
# comparison covers each parameter's arithmetic in both loops
OTHER = {p.key: round(p.default * 1.1, 6) if p.default else 0.05 for p in PARAMETERS}
OVERRIDES = "neuron.overrides={L1_up: {" + ", ".join(f"{k}: {v}" for k, v in OTHER.items()) + "}}"
CASES = {
    "hexapod": ("hexapod_tripod.yaml", ["duration_s=2"]),
    "neuron_overrides": ("hexapod_tripod.yaml", ["duration_s=1", OVERRIDES]),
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
    """The extension, except that its tanh is one bit off at one value."""

    def __init__(self, module: object, at: float) -> None:
        self._module, self._at = module, at
        self.CONTROLLER_ARRAYS = module.CONTROLLER_ARRAYS  # type: ignore[attr-defined]

    def c_tanh(self, v: float) -> float:
        t = float(self._module.c_tanh(v))  # type: ignore[attr-defined]
        return float(np.nextafter(t, np.inf)) if v == self._at else t


def test_the_tanh_check_finds_a_differing_bit() -> None:
    """The C library's tanh, as the compiled loop calls it, is Python's math.tanh; a tanh
    one bit off at one test value is found (and the compiled loop would not be used)."""
    _needs_compiled()
    module = steploop._compiled()[0]
    assert steploop._tanh_differs(module) == ""
    why = steploop._tanh_differs(_OffByOneBit(module, 20.0))
    assert why == "the C library's tanh(20.0) differs from Python's math.tanh"


class _Declared:
    def __init__(self, names: tuple[str, ...]) -> None:
        self.CONTROLLER_ARRAYS = names


def test_a_loop_built_for_other_neuron_parameters_is_refused() -> None:
    """The compiled loop's fields are the declaration's (musclerun.neuron_parameters)."""
    _needs_compiled()
    module = steploop._compiled()[0]
    built = tuple(module.CONTROLLER_ARRAYS)
    assert set(built) == set(steploop.CONTROLLER_FIXED) | set(KEYS)
    assert steploop._declaration_differs(module) == ""
    assert "rebuild it" in steploop._declaration_differs(_Declared((*built, "an_extra")))
    fewer = tuple(n for n in built if n != "w_s")
    assert "rebuild it" in steploop._declaration_differs(_Declared(fewer))


@pytest.fixture
def hexapod_loop(tmp_path: Path) -> object:
    """A hexapod's step loop with its log and scene, as simulate() builds it."""
    from musclerun.scene import open_scene
    from musclerun.simulate import _open_log, controller
    from musclerun.streams import Sampler

    path = EXP / "hexapod_tripod.yaml"
    run = resolve(load_experiment(path, ["duration_s=0.2"]), path)
    writer = _open_log(run, tmp_path / "plan.mcap", None)
    ctrl = controller(run)
    sampler = Sampler(run.body, ctrl, writer, 10)
    scene = open_scene(run.body.model, writer, 50.0, run.experiment.control_dt_s, 10)
    yield steploop.Loop(run.body, ctrl, sampler, scene, 5, 1, 100, 20)
    writer.close()


def _prepare_error(loop: object, change: object) -> str:
    module, library, _ = steploop._compiled()
    plan = steploop.compiled_plan(loop, library)  # type: ignore[arg-type]
    arrays = loop.ctrl.arrays()  # type: ignore[attr-defined]
    change(plan, arrays)  # type: ignore[operator]
    try:
        module.prepare(plan, arrays)
    except (ValueError, KeyError, TypeError) as err:
        return str(err)
    return ""


def test_the_compiled_plan_checks_every_array_by_name(hexapod_loop: object) -> None:
    """A missing array, a wrong type or shape, a copy of MuJoCo's array instead of the
    array itself, a gather wider than its columns or beyond its source: each one refused
    before a period runs."""
    _needs_compiled()
    assert _prepare_error(hexapod_loop, lambda plan, arrays: None) == ""

    def drop_w_s(plan: dict, arrays: dict) -> None:
        del arrays["w_s"]
        arrays["an_extra"] = np.zeros(24)

    assert "'w_s'" in _prepare_error(hexapod_loop, drop_w_s)

    def short_w_y(plan: dict, arrays: dict) -> None:
        arrays["w_y"] = np.zeros(23)

    assert _prepare_error(hexapod_loop, short_w_y) == "'w_y': dimension 0 is 23, expected 24"

    def float32_rows(plan: dict, arrays: dict) -> None:
        plan["rows"] = plan["rows"].astype(np.float32)

    assert "'rows': expected float64 elements" in _prepare_error(hexapod_loop, float32_rows)

    def copied_source(plan: dict, arrays: dict) -> None:
        col, src, idx = plan["state_gathers"][0]
        plan["state_gathers"][0] = (col, src.copy(), idx)

    why = _prepare_error(hexapod_loop, copied_source)
    assert why == "'state_gathers': a gather's source is not an array of the mjData"

    def too_wide(plan: dict, arrays: dict) -> None:
        col, src, idx = plan["applied_gathers"][-1]
        plan["applied_gathers"][-1] = (plan["rows"].shape[1] - len(idx) + 1, src, idx)

    why = _prepare_error(hexapod_loop, too_wide)
    assert why == "'applied_gathers': columns beyond the row's width"

    def beyond_source(plan: dict, arrays: dict) -> None:
        col, src, idx = plan["state_gathers"][0]
        plan["state_gathers"][0] = (col, src, np.full_like(idx, src.size))

    why = _prepare_error(hexapod_loop, beyond_source)
    assert why == "'state_gathers': a gathered element out of range"

    def no_counts(plan: dict, arrays: dict) -> None:
        del plan["log_every"]

    assert "no 'log_every'" in _prepare_error(hexapod_loop, no_counts)


def test_a_segment_longer_than_the_rows_is_refused(hexapod_loop: object) -> None:
    """run() refuses periods whose samples would not fit the sampler's rows."""
    _needs_compiled()
    module, library, _ = steploop._compiled()
    loop = hexapod_loop
    plan = module.prepare(steploop.compiled_plan(loop, library), loop.ctrl.arrays())  # type: ignore[attr-defined]
    with pytest.raises(ValueError, match="the sampler's rows would run out"):
        module.run(plan, 0, 11, 0, 0)  # 11 samples, 10 rows
    assert module.run(plan, 0, 10, 0, 0)[:2] == (10, 10)


@pytest.mark.parametrize(
    "env",
    [
        {"OPENBLAS_CORETYPE": "Sandybridge"},
        {"NPY_DISABLE_CPU_FEATURES": "AVX512F AVX512CD AVX512_SKX AVX2 FMA3"},
    ],
    ids=["blas-kernel", "numpy-simd"],
)
@pytest.mark.parametrize("mode", ["python", "compiled"])
def test_the_log_does_not_depend_on_the_cpus_kernels(
    tmp_path: Path, env: dict[str, str], mode: str
) -> None:
    """A run's log is the same bytes when numpy and BLAS take other CPU kernels (as on
    another machine): neither loop calls a library whose rounding depends on the CPU."""
    if mode == "compiled":
        _needs_compiled()
    exp = EXP / "hexapod_tripod.yaml"
    logs = []
    for name, extra in (("here", {}), ("other", env)):
        out = tmp_path / f"{name}.mcap"
        cli = ["-c", "from musclerun.cli import app; app()", "simulate", str(exp), "-o", str(out)]
        environ = {**os.environ, steploop.MODE_ENV: mode, **extra}
        proc = subprocess.run(
            [sys.executable, *cli, "-q", "--set", "duration_s=1.5"],
            env=environ,
            capture_output=True,
            text=True,
            check=False,
        )
        assert proc.returncode == 0, proc.stderr
        logs.append(out.read_bytes())
    assert logs[0] == logs[1]
