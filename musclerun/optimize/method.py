"""The search method: CMA-ES from ``cma`` (pycma, N. Hansen's reference implementation),
driven through its ask/tell interface.

Coordinates are normalised to [0, 1]^d and pycma's ``BoundTransform`` keeps every candidate
inside the box (so every candidate is a valid point of the bounds). Its random draws come
from a ``numpy.random.Generator`` seeded with ``method.seed`` (pycma's option ``randn``),
not from numpy's global state: the candidates depend on the seed and on the losses told,
nothing else. A search therefore replays exactly: :func:`replay` rebuilds the state after
the finished generations of a history by asking and telling them again, which is how an
interrupted search resumes (no pickled state, and a check that the replay asks the
recorded candidates). pycma's own stopping rules (``tolfun``, flat fitness) are not used:
the budget decides when a search ends. pycma does not support one dimension: a search of
one parameter runs in two, the second coordinate a dummy that nothing reads (the workaround
pycma's issues 86 and 302 suggest).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt


class CMAES:
    """CMA-ES on [0, 1]^d (see the module docstring)."""

    def __init__(self, x0: npt.ArrayLike, sigma0: float, population: int, seed: int) -> None:
        import cma

        rng = np.random.default_rng(seed)
        start = np.asarray(x0, dtype=float).ravel()
        self.dimension = start.size
        if start.size == 1:
            start = np.array([start[0], 0.5])  # a dummy second coordinate (see above)
        self._asked: np.ndarray | None = None
        options = {
            "popsize": int(population),
            "bounds": [0.0, 1.0],
            "seed": np.nan,  # pycma leaves numpy's global state alone
            "randn": lambda lam, n: rng.standard_normal((lam, n)),
            "verbose": -9,
            "verb_log": 0,
            "verb_disp": 0,
        }
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            self.es = cma.CMAEvolutionStrategy(start, float(sigma0), options)

    @property
    def sigma(self) -> float:
        """The current overall step size (normalised units)."""
        return float(self.es.sigma)

    def ask(self) -> np.ndarray:
        """The next generation's candidates, shape (population, d), inside [0, 1]^d."""
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            self._asked = np.array(self.es.ask(), dtype=float)
        return self._asked[:, : self.dimension].copy()

    def tell(self, candidates: np.ndarray, losses: Sequence[float]) -> None:
        """The losses of the candidates the last ``ask`` gave (smaller is better)."""
        asked = self._asked
        if asked is None or not np.array_equal(asked[:, : self.dimension], candidates):
            raise ValueError("tell() takes the candidates of the last ask()")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # flat fitness and similar notes
            self.es.tell(list(asked), [float(v) for v in losses])
        self._asked = None


def replay(
    method: CMAES, generations: Sequence[tuple[np.ndarray, Sequence[float]]], atol: float = 1e-9
) -> int:
    """Ask and tell the recorded generations again, in order; returns how many matched.

    Each recorded generation is (candidates in normalised coordinates, losses). Replaying
    stops at the first generation whose candidates differ from what the method asks (more
    than ``atol``): the history then comes from another method state (another pycma version,
    or another definition) and is not continued.
    """
    for n, (recorded, losses) in enumerate(generations):
        asked = method.ask()
        if asked.shape != recorded.shape or not np.allclose(asked, recorded, rtol=0, atol=atol):
            return n
        method.tell(asked, losses)
    return len(generations)
