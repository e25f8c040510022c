"""The single-neuron muscle controller and the muscle force law (pure numpy, no MuJoCo).

Every muscle i has one neuron with membrane potential x_i and dynamical threshold b_i
(paper eqs. 1-2)::

    tau_x dx/dt = -x + w_s s_rel + w_y y          s_rel = (s - s_min) / (s_max - s_min)
    tau_b db/dt = y - y_b                         y = 1 / (1 + exp(a (b - x)))

The neuron sets the muscle's target length (eqs. 3, 5, 6) through the mixing matrix W
(force-mediated coupling; W is the identity without coupling)::

    s_t = s_min + (s_max - s_min) * (W @ y)

and the muscle pulls with (eq. 3, with the pull-only cut F -> F [1 - theta(F)])::

    F = min(0, -gamma ds/dt + K_s (s_t - s) / (s_max - s_min))

Integration scheme (one control period dt, inputs s_rel and y held fixed over the period):
x is advanced with the exact solution of its linear ODE (exponential Euler),
``x <- u + (x - u) exp(-dt / tau_x)`` with ``u = w_s s_rel + w_y y``, which is stable for any
dt; b is advanced with explicit Euler, ``b <- b + dt (y - y_b) / tau_b`` (tau_b >> dt).
Then y is recomputed from the new x and b.

The parameters are declared once, in :mod:`musclerun.neuron_parameters`. The step's
arithmetic is basic IEEE operations in a fixed order plus the C library's ``tanh``, and
``musclerun/_steploop.c`` does the same operations in the same order, so that the two
step loops give the same bits; no operation's rounding depends on the CPU (numpy's SIMD
``tanh`` and BLAS's matrix-vector product do): the coupling ``W y`` is summed over the
nonzero entries of each row in column order (:func:`sparse_rows`).

In the MuJoCo runs the force law is evaluated by MuJoCo itself at every physics step (a
``general`` tendon actuator with affine bias, see :mod:`musclerun.model_file`);
:func:`muscle_force` is the reference implementation the tests compare it with.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
from numpy.typing import ArrayLike, NDArray

from musclerun.neuron_parameters import KEYS

FloatArray = NDArray[np.float64]
IndexArray = NDArray[np.intp]


class NeuronParams:
    """Per-muscle neuron parameters: one float64 array of shape (n_muscles,) for every key
    of :data:`musclerun.neuron_parameters.PARAMETERS`, read as attributes (``params.w_s``)
    or by key (:meth:`items`).

    tau_x_s, tau_b_s: time constants [s]; a: sigmoid gain; w_s: sensory weight; w_y:
    self-coupling; y_b: target mean activity.
    """

    def __init__(self, **values: ArrayLike) -> None:
        missing = [k for k in KEYS if k not in values]
        unknown = [k for k in values if k not in KEYS]
        if missing or unknown:
            raise TypeError(
                f"NeuronParams takes the keys {', '.join(KEYS)}; missing {missing}, "
                f"unknown {unknown}"
            )
        arrays = {k: np.array(values[k], dtype=np.float64).reshape(-1) for k in KEYS}
        if len({a.shape for a in arrays.values()}) != 1:
            raise ValueError("every neuron parameter must have one value per muscle")
        for a in arrays.values():
            a.flags.writeable = False
        self._values = arrays

    def __getattr__(self, key: str) -> FloatArray:
        try:
            return self.__dict__["_values"][key]
        except KeyError:
            raise AttributeError(key) from None

    def items(self) -> Iterator[tuple[str, FloatArray]]:
        """(key, array) in the declaration's order."""
        return iter(self._values.items())

    @property
    def n(self) -> int:
        return int(self._values[KEYS[0]].shape[0])


def sigmoid_activity(x: FloatArray, b: FloatArray, a: FloatArray) -> FloatArray:
    """Neural activity y = 1 / (1 + exp(a (b - x))) in [0, 1], shape like x.

    Evaluated as (1 + tanh(a (x - b) / 2)) / 2, which is the same function and cannot
    overflow. For analysis; the controller's step uses the C library's tanh element by
    element (:func:`libm_tanh`), as the compiled step loop does.
    """
    return np.asarray(0.5 * (1.0 + np.tanh(0.5 * a * (x - b))), dtype=np.float64)


def libm_tanh(values: FloatArray) -> None:
    """tanh of every element, in place, by the C library's ``tanh`` (Python's
    ``math.tanh``): the function ``_steploop.c`` calls, so that both step loops give the
    same bits on every machine (numpy's own tanh is a SIMD approximation of its own)."""
    values[:] = list(map(math.tanh, values.tolist()))


def hopf_line_w_y(a: float, tau_x_s: float, tau_b_s: float) -> float:
    """Self-coupling w_y at the Hopf bifurcation of the isolated neuron (eq. 7, y_b = 1/2)."""
    return 4.0 / a + tau_x_s / tau_b_s


def hopf_margin(params: NeuronParams) -> FloatArray:
    """Hopf line minus w_y per neuron: > 0 attractoring (no self-oscillation), < 0 CPG."""
    return np.asarray(4.0 / params.a + params.tau_x_s / params.tau_b_s - params.w_y)


def sparse_rows(matrix: FloatArray) -> tuple[FloatArray, IndexArray]:
    """The nonzero entries of every row of ``matrix`` (n, n), as ``values`` and ``columns``
    of shape (k, n) (k = the most nonzeros of a row; entry j of every row in row j, in
    ascending column order; a shorter row is padded with the value 0 at its own column).

    ``matrix @ v`` is then ``sum_j values[j] * v[columns[j]]``, added in the order of j:
    basic IEEE operations in a fixed order (:meth:`NeuronController.step` and
    ``_steploop.c``), where BLAS's order depends on the CPU.
    """
    n = matrix.shape[0]
    nonzero = [np.flatnonzero(row) for row in matrix]
    k = max(1, max(len(c) for c in nonzero))
    values = np.zeros((k, n))
    columns = np.tile(np.arange(n, dtype=np.intp), (k, 1))
    for i, cols in enumerate(nonzero):
        values[: len(cols), i] = matrix[i, cols]
        columns[: len(cols), i] = cols
    return values, columns


class NeuronController:
    """Vectorised neuron dynamics for n muscles with a fixed control period.

    The state (x, b, y) and the outputs (s_rel, target) are the rows of one preallocated
    block, :attr:`state` (shape (5, n)), updated in place (``step`` allocates nothing),
    because at 24 muscles the cost of a control step is the number of numpy calls, not the
    arithmetic. :meth:`arrays` names every array the step reads or writes: the compiled
    step loop (``musclerun/_steploop.c``) reads them by these names.
    """

    def __init__(
        self,
        params: NeuronParams,
        mixing: FloatArray,
        s_min_m: FloatArray,
        s_max_m: FloatArray,
        dt_s: float,
        x0: FloatArray,
        b0: FloatArray,
    ) -> None:
        n = params.n
        if mixing.shape != (n, n):
            raise ValueError(f"mixing matrix must be ({n}, {n}), got {mixing.shape}")
        self.params = params
        self.mixing = np.ascontiguousarray(mixing, dtype=np.float64)
        self.s_min = np.ascontiguousarray(s_min_m, dtype=np.float64)
        self.span = np.asarray(s_max_m, dtype=np.float64) - self.s_min
        self.dt = float(dt_s)
        # x, b, y, s_rel and target are the rows of one block (``state``), so that a logged
        # sample copies the controller's state with one call
        self.state = np.zeros((5, n))
        self.x, self.b, self.y, self.s_rel, self.target = self.state
        # constants of the update, precomputed once
        self.decay = np.exp(-self.dt / params.tau_x_s)
        self.db_gain = self.dt / params.tau_b_s
        self.half_a = params.a * 0.5
        self.inv_span = 1.0 / self.span
        # s_t = s_min + span * (W y) = s_min + (span W) y, (span W) by its nonzero entries
        self.mix_value, self.mix_column = sparse_rows(self.span[:, None] * self.mixing)
        self.u = np.empty(n)
        self.tmp = np.empty(n)
        self._gathered = np.empty(self.mix_value.shape)
        self.x[:] = np.asarray(x0, dtype=np.float64)
        self.b[:] = np.asarray(b0, dtype=np.float64)
        self._activity()
        self._targets()

    def arrays(self) -> dict[str, np.ndarray]:
        """Every array of the step by name: the state rows, the parameters (one per key of
        :data:`musclerun.neuron_parameters.KEYS`, shape (n,)), the update's constants, the
        work rows and the coupling's ``mix_value``/``mix_column`` (k, n)."""
        n = self.params.n
        params = {k: np.ascontiguousarray(np.broadcast_to(v, (n,))) for k, v in self.params.items()}
        return {
            "x": self.x,
            "b": self.b,
            "y": self.y,
            "s_rel": self.s_rel,
            "target": self.target,
            **params,
            "decay": self.decay,
            "db_gain": self.db_gain,
            "half_a": self.half_a,
            "inv_span": self.inv_span,
            "s_min": self.s_min,
            "u": self.u,
            "tmp": self.tmp,
            "mix_value": self.mix_value,
            "mix_column": self.mix_column,
        }

    def relative_length(self, length_m: FloatArray) -> FloatArray:
        """s_rel = (s - s_min) / (s_max - s_min), shape (n_muscles,)."""
        return np.asarray((length_m - self.s_min) / self.span)

    def step(self, length_m: FloatArray) -> FloatArray:
        """Advance the neurons by one control period given muscle lengths s [m], shape (n,).

        Returns the target lengths s_t [m], shape (n,) (the array is reused between calls).
        ``neuron_step()`` in ``musclerun/_steploop.c`` is the same arithmetic, operation by
        operation in the same order: a change here is made there too.
        """
        p, u, tmp, x, y = self.params, self.u, self.tmp, self.x, self.y
        s_rel = np.subtract(length_m, self.s_min, out=self.s_rel)
        s_rel *= self.inv_span
        # x <- u + (x - u) exp(-dt/tau_x),  u = w_s s_rel + w_y y
        np.multiply(p.w_s, s_rel, out=u)
        np.multiply(p.w_y, y, out=tmp)
        u += tmp
        x -= u
        x *= self.decay
        x += u
        # b <- b + dt (y - y_b) / tau_b
        np.subtract(y, p.y_b, out=tmp)
        tmp *= self.db_gain
        self.b += tmp
        self._activity()
        self._targets()
        return self.target

    def _activity(self) -> None:
        """y = 1 / (1 + exp(a (b - x))) = (1 + tanh(a (x - b) / 2)) / 2, from x and b."""
        tmp = self.tmp
        np.subtract(self.x, self.b, out=tmp)
        tmp *= self.half_a  # a (x - b) / 2: the same bits as * a then * 0.5 (exact halving)
        libm_tanh(tmp)
        tmp += 1.0
        np.multiply(tmp, 0.5, out=self.y)

    def _targets(self) -> None:
        """s_t = s_min + sum_j mix_value[j] * y[mix_column[j]], added in the order of j."""
        g, target = self._gathered, self.target
        np.multiply(self.y[self.mix_column], self.mix_value, out=g)
        if len(g) == 1:
            np.add(g[0], self.s_min, out=target)
            return
        np.add(g[0], g[1], out=target)
        for j in range(2, len(g)):
            target += g[j]
        target += self.s_min


def muscle_force(
    length_m: FloatArray,
    velocity_m_per_s: FloatArray,
    target_m: FloatArray,
    K_s_N: FloatArray,
    gamma_N_s_per_m: FloatArray,
    span_m: FloatArray,
    F_max_N: FloatArray | float = np.inf,
) -> FloatArray:
    """Reference force law (eq. 3 with the pull-only cut) [N], shape (n,): <= 0 pulls."""
    f = -gamma_N_s_per_m * velocity_m_per_s + K_s_N * (target_m - length_m) / span_m
    return np.asarray(np.clip(f, -np.asarray(F_max_N), 0.0))


def simulate_isolated(
    params: NeuronParams,
    duration_s: float,
    dt_s: float,
    x0: FloatArray,
    b0: FloatArray,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Integrate isolated neurons (w_s ignored: s_rel = 0) with the controller's scheme.

    Returns (x, b, y) trajectories, each of shape (n_steps, n).
    """
    n_steps = int(round(duration_s / dt_s))
    n = params.n
    ctrl = NeuronController(
        params, np.eye(n), np.zeros(n), np.ones(n), dt_s, np.asarray(x0), np.asarray(b0)
    )
    xs = np.empty((n_steps, n))
    bs = np.empty((n_steps, n))
    ys = np.empty((n_steps, n))
    zero = np.zeros(n)
    for k in range(n_steps):
        ctrl.step(zero)
        xs[k], bs[k], ys[k] = ctrl.x, ctrl.b, ctrl.y
    return xs, bs, ys
