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

In the MuJoCo runs the force law is evaluated by MuJoCo itself at every physics step (a
``general`` tendon actuator with affine bias, see ``body.py``); :func:`muscle_force` is the
reference implementation the tests compare it with.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class NeuronParams:
    """Per-muscle neuron parameters, each an array of shape (n_muscles,).

    tau_x_s, tau_b_s: time constants [s]; a: sigmoid gain; w_s: sensory weight; w_y:
    self-coupling; y_b: target mean activity.
    """

    tau_x_s: FloatArray
    tau_b_s: FloatArray
    a: FloatArray
    w_s: FloatArray
    w_y: FloatArray
    y_b: FloatArray

    @property
    def n(self) -> int:
        return int(self.tau_x_s.shape[0])


def sigmoid_activity(x: FloatArray, b: FloatArray, a: FloatArray) -> FloatArray:
    """Neural activity y = 1 / (1 + exp(a (b - x))) in [0, 1], shape like x.

    Evaluated as (1 + tanh(a (x - b) / 2)) / 2, which is the same function and cannot
    overflow.
    """
    return np.asarray(0.5 * (1.0 + np.tanh(0.5 * a * (x - b))), dtype=np.float64)


def hopf_line_w_y(a: float, tau_x_s: float, tau_b_s: float) -> float:
    """Self-coupling w_y at the Hopf bifurcation of the isolated neuron (eq. 7, y_b = 1/2)."""
    return 4.0 / a + tau_x_s / tau_b_s


def hopf_margin(params: NeuronParams) -> FloatArray:
    """Hopf line minus w_y per neuron: > 0 attractoring (no self-oscillation), < 0 CPG."""
    return np.asarray(4.0 / params.a + params.tau_x_s / params.tau_b_s - params.w_y)


class NeuronController:
    """Vectorised neuron dynamics for n muscles with a fixed control period.

    The state (x, b, y) and the outputs (s_rel, target) are the rows of one preallocated
    block, :attr:`state` (shape (5, n)), updated in place (``step`` allocates nothing),
    because at 24 muscles the cost of a control step is the number of numpy calls, not the
    arithmetic.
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
        self.s_min = np.asarray(s_min_m, dtype=np.float64)
        self.span = np.asarray(s_max_m, dtype=np.float64) - self.s_min
        self.dt = float(dt_s)
        # x, b, y, s_rel and target are the rows of one block (``state``), so that a logged
        # sample copies the controller's state with one call
        self.state = np.zeros((5, n))
        self.x, self.b, self.y, self.s_rel, self.target = self.state
        self.x[:] = np.asarray(x0, dtype=np.float64)
        self.b[:] = np.asarray(b0, dtype=np.float64)
        self.y[:] = sigmoid_activity(self.x, self.b, params.a)
        self.target[:] = self.s_min + self.span * (self.mixing @ self.y)
        # constants of the update, precomputed once
        self._decay = np.exp(-self.dt / params.tau_x_s)
        self._db_gain = self.dt / params.tau_b_s
        self._half_a = params.a * 0.5
        self._inv_span = 1.0 / self.span
        self._mix_span = np.ascontiguousarray(self.span[:, None] * self.mixing)
        self._u = np.empty(n)
        self._tmp = np.empty(n)

    def relative_length(self, length_m: FloatArray) -> FloatArray:
        """s_rel = (s - s_min) / (s_max - s_min), shape (n_muscles,)."""
        return np.asarray((length_m - self.s_min) / self.span)

    def step(self, length_m: FloatArray) -> FloatArray:
        """Advance the neurons by one control period given muscle lengths s [m], shape (n,).

        Returns the target lengths s_t [m], shape (n,) (the array is reused between calls).
        """
        p, u, tmp, x, y = self.params, self._u, self._tmp, self.x, self.y
        s_rel = np.subtract(length_m, self.s_min, out=self.s_rel)
        s_rel *= self._inv_span
        # x <- u + (x - u) exp(-dt/tau_x),  u = w_s s_rel + w_y y
        np.multiply(p.w_s, s_rel, out=u)
        np.multiply(p.w_y, y, out=tmp)
        u += tmp
        x -= u
        x *= self._decay
        x += u
        # b <- b + dt (y - y_b) / tau_b
        np.subtract(y, p.y_b, out=tmp)
        tmp *= self._db_gain
        self.b += tmp
        # y = 1 / (1 + exp(a (b - x))) = (1 + tanh(a (x - b) / 2)) / 2
        np.subtract(x, self.b, out=tmp)
        tmp *= self._half_a  # a (x - b) / 2: the same bits as * a then * 0.5 (exact halving)
        np.tanh(tmp, out=tmp)
        tmp += 1.0
        np.multiply(tmp, 0.5, out=y)
        # s_t = s_min + span * (W y)
        np.matmul(self._mix_span, y, out=self.target)
        self.target += self.s_min
        return self.target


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
