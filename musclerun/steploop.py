"""The control periods of the step loop, compiled or in Python, with the same results.

:func:`musclerun.simulate.simulate` runs a run's control periods in segments and does
between two segments what happens only now and then (events, the end of a chunk,
progress, a stop request). Within a segment, :meth:`Periods.run` does, for each control
period ``k``::

    mj_step1 -> /tf sample (k % scene.every == 0) -> muscle lengths -> neuron step
    -> actuator controls -> the sample's state (k % log_every == 0) -> mj_step2
    -> the sample's applied forces -> mj_step x (substeps - 1)
    -> state check (k % check_every == 0, and the last period)

Two implementations do this:

- :class:`PythonPeriods`: numpy and the mujoco bindings, period by period.
- :class:`CompiledPeriods`: ``musclerun/_steploop.c``, built when musclerun is installed
  with a C compiler. It calls MuJoCo's C functions on the same ``mjModel``/``mjData`` and
  does the neuron step's arithmetic in C operation by operation as
  :meth:`musclerun.neuron.NeuronController.step` does it (IEEE, no fused multiply-add; the
  C library's tanh, which Python's ``math.tanh`` is; the coupling summed over its nonzero
  entries in a fixed order); so a segment runs without the GIL, and the log's chunk
  writer runs on another core meanwhile. It reads every array by name
  (:meth:`musclerun.neuron.NeuronController.arrays`, the sampler's rows and gathers, the
  scene's buffers) and checks each one's element type and shape, and that a gather reads
  the run's ``mjData`` itself. Every logged value and every byte of the log is the Python
  loop's (``tests/test_steploop.py``).

Neither loop calls a library whose rounding depends on the CPU (numpy's SIMD tanh,
BLAS's matrix-vector product): a run's log is the same on every machine with the same
MuJoCo and C library.

The compiled loop is used where it applies: the extension is built from the sources as
they are (its C file and the declaration of the neuron's parameters), its MuJoCo header is
the loaded library's version, its tanh is ``math.tanh`` (checked once per process), and
every logged readout is a gather
(:attr:`musclerun.streams.Sampler.reads_only_gathers`; obstacle and geom-contact readouts
are Python). ``MUSCLERUN_STEP_LOOP=python`` forces the Python loop, ``compiled`` makes a
run fail when the compiled loop cannot run it (for tests and benchmarks); ``auto`` (the
default) takes the compiled loop where it applies. :func:`compiled_status` says which.

A compiled loop older than its source is never run: where ``musclerun/_steploop.c`` lies
beside the package (a source checkout, an editable install), a build of another version
of it is refused (:mod:`musclerun.extensions`), and :func:`compiled_status` names the file
and the command that rebuilds it.
"""

from __future__ import annotations

import ctypes
import glob
import math
import os
from functools import cache
from typing import TYPE_CHECKING, Any, Protocol

import mujoco
import numpy as np

from musclerun import extensions
from musclerun.errors import MusclerunError

if TYPE_CHECKING:
    from musclerun.body import Body
    from musclerun.neuron import NeuronController
    from musclerun.scene import SceneRecorder
    from musclerun.streams import Sampler

MODE_ENV = "MUSCLERUN_STEP_LOOP"
# the MuJoCo functions the compiled loop calls, by their names in the library
MUJOCO_FUNCTIONS = ("mj_step1", "mj_step2", "mj_step", "mju_setLogHandler")
# the controller's arrays besides its neuron parameters (NeuronController.arrays())
CONTROLLER_FIXED: tuple[str, ...] = (
    *("x", "b", "y", "s_rel", "target", "u", "tmp"),
    *("decay", "db_gain", "half_a", "inv_span", "s_min", "mix_value", "mix_column"),
)
MODES = ("auto", "python", "compiled")


class MujocoStop(Exception):
    """MuJoCo raised an error (``mju_error``) in control period ``period``; the periods
    before it are complete, and so are the logged samples of the sampler and the scene."""

    def __init__(self, period: int, text: str) -> None:
        super().__init__(text)
        self.period, self.text = period, text


class Periods(Protocol):
    """Runs control periods ``k0 .. k1 - 1``; returns the period after the last one run and
    whether the state check failed (the run then stops after that period). Raises
    :class:`MujocoStop` when MuJoCo stops with an error."""

    kind: str

    def run(self, k0: int, k1: int) -> tuple[int, bool]: ...


class Loop:
    """What both implementations need: the run's parts and its period counts."""

    def __init__(
        self,
        body: Body,
        ctrl: NeuronController,
        sampler: Sampler | None,
        scene: SceneRecorder | None,
        substeps: int,
        log_every: int,
        check_every: int,
        n_control: int,
    ) -> None:
        self.body, self.ctrl, self.sampler, self.scene = body, ctrl, sampler, scene
        self.substeps, self.log_every = substeps, log_every
        self.check_every, self.n_control = check_every, n_control


class PythonPeriods:
    """The control periods in Python (numpy and the mujoco bindings)."""

    kind = "python"

    def __init__(self, loop: Loop) -> None:
        self.loop = loop

    def run(self, k0: int, k1: int) -> tuple[int, bool]:
        lp = self.loop
        body, ctrl, sampler, scene = lp.body, lp.ctrl, lp.sampler, lp.scene
        m, d = body.model, body.data
        substeps, log_every, check_every, last = (
            lp.substeps,
            lp.log_every,
            lp.check_every,
            lp.n_control - 1,
        )
        k = k0
        try:
            for k in range(k0, k1):
                mujoco.mj_step1(m, d)
                if scene is not None and k % scene.every == 0:
                    scene.record(d)  # body poses of this instant (kinematics of mj_step1)
                length = body.muscle_lengths()
                target = ctrl.step(length)
                body.set_targets(target)
                log_now = sampler is not None and k % log_every == 0
                if sampler is not None and log_now:
                    sampler.capture(d.time, length)  # the state before the step
                mujoco.mj_step2(m, d)
                if sampler is not None and log_now:
                    sampler.write()  # with the forces MuJoCo applied from that state
                if substeps > 1:
                    mujoco.mj_step(m, d, substeps - 1)  # the rest of the period, in C
                if (k % check_every == 0 or k == last) and instability(body, ctrl):
                    return k + 1, True
        except mujoco.FatalError as err:  # in period k: the periods before it are complete
            raise MujocoStop(k, str(err)) from None
        return k1, False


def instability(body: Body, ctrl: NeuronController) -> str:
    """A description of a numerical problem (a MuJoCo warning so far, or NaN/Inf in qacc, x
    or b), '' when there is none. ``_steploop.c``'s ``unstable()`` makes the same test."""
    if body.warning_count():
        warns = body.warnings()
        return "MuJoCo warning " + ", ".join(f"{k} x{v}" for k, v in warns.items())
    d = body.data
    if not (np.isfinite(d.qacc).all() and np.isfinite(ctrl.x).all() and np.isfinite(ctrl.b).all()):
        return "NaN or Inf in the state"
    return ""


class CompiledPeriods:
    """The control periods in C (``musclerun/_steploop.c``), on one plan of the run's
    arrays by name (:func:`compiled_plan`; the plan holds views of them while it lives)."""

    kind = "compiled"

    def __init__(self, loop: Loop, module: Any, library: ctypes.CDLL) -> None:
        self.loop, self._module = loop, module
        plan = compiled_plan(loop, library)
        self._keep = (loop, plan)  # the model and data behind the plan's addresses
        self._plan = module.prepare(plan, loop.ctrl.arrays())

    def run(self, k0: int, k1: int) -> tuple[int, bool]:
        lp = self.loop
        rows = lp.sampler.n if lp.sampler is not None else 0
        taken = lp.scene.count if lp.scene is not None else 0
        k, rows, taken, bad, error = self._module.run(self._plan, k0, k1, rows, taken)
        if lp.sampler is not None:
            lp.sampler.n = rows
        if lp.scene is not None:
            lp.scene.count = taken
        if error is not None:
            raise MujocoStop(k, error)
        return k, bool(bad)


def compiled_plan(loop: Loop, library: ctypes.CDLL) -> dict[str, Any]:
    """What ``_steploop.prepare`` reads by name besides the controller's arrays: the MuJoCo
    functions, the model and data, the muscles' tendons, actuators and lengths, the loop's
    counts, and the sampler's and the scene's arrays (absent without a log or a scene)."""
    body, ctrl, sampler, scene = loop.body, loop.ctrl, loop.sampler, loop.scene

    def ids(values: Any) -> np.ndarray:
        return np.ascontiguousarray(np.asarray(values, dtype=np.intp).reshape(-1))

    plan: dict[str, Any] = {
        **{name: _fn(library, name) for name in MUJOCO_FUNCTIONS},
        "model": body.model._address,
        "data": body.data._address,
        "tendon": ids(body.tendon_ids),
        "actuator": ids(body.actuator_ids),
        "length": np.zeros(ctrl.params.n),
        "substeps": loop.substeps,
        "log_every": loop.log_every,
        "check_every": loop.check_every,
        "n_control": loop.n_control,
    }
    if sampler is not None:

        def gathers(items: list[tuple[int, np.ndarray, np.ndarray]]) -> list[Any]:
            return [(col, src, ids(idx)) for col, src, idx in items]

        plan |= {
            "rows": sampler.rows,
            "times": sampler.times,
            "controller_state": ctrl.state,
            "controller_column": sampler.ctrl_columns.start,
            "length_column": sampler.length_columns.start,
            "state_gathers": gathers(sampler.state_gathers),
            "applied_gathers": gathers(sampler.applied_gathers),
        }
    if scene is not None:
        xpos, xquat, xmat, times = scene.buffers()
        plan |= {
            "scene_every": scene.every,
            "scene_times": times,
            "scene_xpos": xpos,
            "scene_xquat": xquat,
            "scene_xmat": xmat,
        }
    return plan


def _fn(library: ctypes.CDLL, name: str) -> int:
    value = ctypes.cast(getattr(library, name), ctypes.c_void_p).value
    assert value is not None
    return value


def mode() -> str:
    """``MUSCLERUN_STEP_LOOP`` (auto, python or compiled); MusclerunError names what is valid."""
    value = os.environ.get(MODE_ENV, "auto").strip().lower() or "auto"
    if value not in MODES:
        raise MusclerunError(f"{MODE_ENV}={value!r}: valid values are {', '.join(MODES)}")
    return value


@cache
def _compiled() -> tuple[Any, ctypes.CDLL | None, str]:
    """The extension module and the MuJoCo library, or why the compiled loop is not there."""
    _steploop, why, _ = extensions.load("_steploop")
    if _steploop is None:
        return None, None, why
    folder = os.path.dirname(mujoco.__file__)
    found = sorted(glob.glob(os.path.join(folder, "libmujoco.so*")))
    found += sorted(glob.glob(os.path.join(folder, "libmujoco*.dylib")))
    if not found:
        return None, None, f"no MuJoCo library in {folder}"
    library = ctypes.CDLL(found[0])
    version = int(library.mj_version())
    if version != _steploop.MJVERSION_HEADER:
        return (
            None,
            None,
            f"built for MuJoCo {_steploop.MJVERSION_HEADER}, the library is {version}",
        )
    why = _declaration_differs(_steploop) or _tanh_differs(_steploop)
    if why:
        return None, None, why
    return _steploop, library, ""


def _declaration_differs(module: Any) -> str:
    """'' when the compiled loop reads the arrays the controller has (the neuron parameters
    of the declaration it was built from), else what differs."""
    from musclerun.neuron_parameters import KEYS

    wanted = set(CONTROLLER_FIXED) | set(KEYS)
    built = set(module.CONTROLLER_ARRAYS)
    if built != wanted:
        return (
            f"the compiled loop was built for the controller arrays {sorted(built)}, "
            f"the controller has {sorted(wanted)}; rebuild it"
        )
    return ""


def _tanh_differs(module: Any) -> str:
    """'' when the C library's tanh, as the compiled loop calls it, is Python's
    ``math.tanh`` (which the Python loop calls) on test values; else what differs."""
    rng = np.random.default_rng(0)
    values = [*rng.normal(scale=4.0, size=2000).tolist(), 0.0, -0.0, 1e-300, 20.0, -20.0]
    for v in values:
        if math.tanh(v).hex() != module.c_tanh(v).hex():
            return f"the C library's tanh({v!r}) differs from Python's math.tanh"
    return ""


def compiled_status() -> str:
    """'' when the compiled loop can run here, else why not."""
    return _compiled()[2]


def periods(loop: Loop) -> Periods:
    """The compiled periods where they apply (and ``MUSCLERUN_STEP_LOOP`` allows), else
    the Python ones. MusclerunError when ``compiled`` is asked for and cannot run this."""
    wanted = mode()
    if wanted == "python":
        return PythonPeriods(loop)
    module, library, why = _compiled()
    if not why and loop.sampler is not None and not loop.sampler.reads_only_gathers:
        why = "a logged readout is not a gather (obstacles or foot geoms)"
    if why or module is None or library is None:
        if wanted == "compiled":
            raise MusclerunError(
                f"{MODE_ENV}=compiled: the compiled step loop cannot run this: {why}"
            )
        return PythonPeriods(loop)
    return CompiledPeriods(loop, module, library)
