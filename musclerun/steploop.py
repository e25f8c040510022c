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
  with a C compiler. It calls MuJoCo's C functions on the same ``mjModel``/``mjData``, does
  the neuron step's arithmetic in C operation by operation as numpy does it (IEEE, no fused
  multiply-add), and calls numpy's own float64 inner loops of ``tanh`` and ``matmul`` for
  the two operations whose rounding belongs to a library, with the arguments a ufunc call
  passes them; so a segment runs without the GIL, and the log's chunk writer runs on
  another core meanwhile. Every logged value and every byte of the log is the Python
  loop's (``tests/test_steploop.py``).

The compiled loop is used where it applies: the extension is built, its MuJoCo header is
the loaded library's version, numpy's inner loops give the ufunc calls' bits (checked once
per process), and every logged readout is a gather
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
    """The control periods in C (``musclerun/_steploop.c``), on one plan of pointers into
    the run's arrays (which this object keeps alive)."""

    kind = "compiled"

    def __init__(self, loop: Loop, module: Any, library: ctypes.CDLL) -> None:
        self.loop, self._module = loop, module
        body, ctrl, sampler, scene = loop.body, loop.ctrl, loop.sampler, loop.scene
        p = ctrl.params
        keep: list[Any] = []

        def f64(a: Any) -> np.ndarray:
            arr = np.ascontiguousarray(np.asarray(a, dtype=np.float64))
            keep.append(arr)
            return arr

        def ip(a: Any) -> np.ndarray:
            arr = np.ascontiguousarray(np.asarray(a, dtype=np.intp).reshape(-1))
            keep.append(arr)
            return arr

        def at(a: np.ndarray) -> int:
            return int(a.ctypes.data)

        n = p.n
        self._length = f64(np.zeros(n))
        tendon, actuator = ip(body.tendon_ids), ip(body.actuator_ids)
        params = [p.w_s, p.w_y, p.y_b, ctrl._decay, ctrl._db_gain, ctrl._half_a]
        params += [ctrl._inv_span, ctrl.s_min]
        params_f = [f64(np.broadcast_to(v, (n,))) for v in params]
        rows = [ctrl.x, ctrl.b, ctrl.y, ctrl.s_rel, ctrl.target]
        addrs = [n, *(at(r) for r in rows), *(at(v) for v in params_f)]
        addrs += [at(ctrl._u), at(ctrl._tmp), at(self._length), at(tendon), at(actuator)]
        mix = ctrl._mix_span  # target = mix @ y + s_min
        addrs += [at(mix), *mix.strides]
        keep += [ctrl, body, mix]
        fns = (
            _fn(library, "mj_step1"),
            _fn(library, "mj_step2"),
            _fn(library, "mj_step"),
            ctypes.addressof(ctypes.c_void_p.in_dll(library, "mju_user_error")),
        )
        if sampler is not None:
            keep.append(sampler)

            def gathers(items: list[tuple[int, np.ndarray, np.ndarray]]) -> tuple[Any, ...]:
                return tuple((col, at(src), at(ip(idx)), len(idx)) for col, src, idx in items)

            smp = (
                at(sampler.rows),
                at(sampler.times),
                sampler.rows.shape[1],
                sampler.batch,
                at(ctrl.state),
                sampler.ctrl_columns.start,
                sampler.length_columns.start,
                gathers(sampler.state_gathers),
                gathers(sampler.applied_gathers),
            )
        else:
            smp = (0, 0, 0, 0, 0, 0, 0, (), ())
        if scene is not None:
            keep.append(scene)
            xpos, xquat, xmat, times = scene.buffers()
            sc = (scene.every, len(times), at(xpos), at(xquat), at(xmat), at(times))
        else:
            sc = (1, 0, 0, 0, 0, 0)
        loop_counts = (loop.substeps, loop.log_every, loop.check_every, loop.n_control)
        md = (body.model._address, body.data._address)
        ufuncs = (np.tanh, np.matmul)
        self._plan = module.prepare(fns, md, tuple(addrs), ufuncs, loop_counts, smp, sc, keep)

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
    why = _inner_loops_differ(_steploop)
    if why:
        return None, None, why
    return _steploop, library, ""


def _inner_loops_differ(module: Any) -> str:
    """'' when numpy's float64 inner loops of tanh and matmul, called as the compiled loop
    calls them, give the bits of the ufunc calls (``np.tanh(a, out=a)``,
    ``np.matmul(M, v, out=o)``) on test arrays of several sizes; else what differs."""
    rng = np.random.default_rng(0)
    for n in (1, 3, 8, 24, 37, 100):
        a = rng.normal(scale=4.0, size=n)
        m = np.ascontiguousarray(rng.normal(size=(n, n)))
        v = rng.uniform(size=n)
        a_loop, o_loop = a.copy(), np.empty(n)
        try:
            module.inner_ops(
                np.tanh,
                np.matmul,
                a_loop.ctypes.data,
                n,
                m.ctypes.data,
                *m.strides,
                v.ctypes.data,
                o_loop.ctypes.data,
            )
        except (TypeError, ValueError) as err:
            return f"numpy's inner loops cannot be called: {err}"
        a_ufunc, o_ufunc = a.copy(), np.empty(n)
        np.tanh(a_ufunc, out=a_ufunc)
        np.matmul(m, v, out=o_ufunc)
        if a_loop.tobytes() != a_ufunc.tobytes() or o_loop.tobytes() != o_ufunc.tobytes():
            return f"numpy's tanh or matmul inner loop differs from the ufunc call (n = {n})"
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
