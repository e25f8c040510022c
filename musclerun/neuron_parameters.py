"""The neuron's parameters, declared once (paper eqs. 1-2).

Every muscle's neuron has the parameters of :data:`PARAMETERS`. This declaration is the
only list of them: the ``neuron:`` section of an experiment and its per-muscle overrides
(:mod:`musclerun.config`), the arrays of :class:`musclerun.neuron.NeuronParams`, the
``validate`` report, ``--set neuron.KEY=...``, the JSON schema and its docs, and the
fields the compiled step loop reads by name (``setup.py`` writes them into the header
``neuron_parameters.h`` that ``musclerun/_steploop.c`` includes) follow from it.

Adding a parameter is one entry here plus its arithmetic: one line in
:meth:`musclerun.neuron.NeuronController.step` and the same line in ``neuron_step()`` of
``musclerun/_steploop.c`` (``tests/test_steploop.py`` checks that the two loops agree to
the bit).

This module imports nothing but the standard library: ``setup.py`` reads it before any
dependency is installed.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Parameter:
    """One neuron parameter.

    key: the experiment's key under ``neuron:`` (with its unit, e.g. ``tau_x_s``);
    symbol: the paper's symbol; unit: ``s`` or ``1``; default: its value in every muscle's
    neuron unless set; meaning: a few words; gt, lt: open bounds of its valid values
    (None: unbounded).
    """

    key: str
    symbol: str
    unit: str
    default: float
    meaning: str
    gt: float | None = None
    lt: float | None = None

    @property
    def description(self) -> str:
        """``tau_x: membrane time constant [s]``, as the schema and the docs say it."""
        return f"{self.symbol}: {self.meaning} [{self.unit}]"


PARAMETERS: tuple[Parameter, ...] = (
    Parameter("tau_x_s", "tau_x", "s", 0.05, "membrane time constant", gt=0),
    Parameter("tau_b_s", "tau_b", "s", 0.5, "threshold time constant", gt=0),
    Parameter("a", "a", "1", 10.0, "sigmoid gain", gt=0),
    Parameter("w_s", "w_s", "1", 1.0, "sensory weight of s_rel"),
    Parameter("w_y", "w_y", "1", 0.05, "excitatory self-coupling"),
    Parameter("y_b", "y_b", "1", 0.5, "target mean activity", gt=0, lt=1),
)

KEYS: tuple[str, ...] = tuple(p.key for p in PARAMETERS)

HEADER = "neuron_parameters.h"  # what setup.py writes for musclerun/_steploop.c


def c_header() -> str:
    """The C header of the declaration: ``NEURON_PARAMETERS(X)`` applies ``X`` to every key
    (``_steploop.c`` declares one ``const double *`` field per key with it)."""
    items = " ".join(f"X({key})" for key in KEYS)
    return (
        "/* Written by setup.py from musclerun/neuron_parameters.py: do not edit. */\n"
        f"#define NEURON_PARAMETERS(X) {items}\n"
    )
