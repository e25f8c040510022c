"""Regenerate the reference logs of tests/test_reference.py.

Run only after a change that is *meant* to change results (and say so in the CHANGELOG):
``.venv/bin/python tests/data/make_reference.py``.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from musclerun.config import load_experiment
from musclerun.expand import resolve
from musclerun.record import read_log
from musclerun.simulate import simulate

HERE = Path(__file__).resolve().parent
EXPERIMENTS = HERE.parents[1] / "experiments"
CASES = {"single_leg": ["duration_s=2", "seed=3"], "hexapod_tripod": ["duration_s=1", "seed=3"]}


def reference_arrays(name: str, sets: list[str], out: Path) -> dict[str, np.ndarray]:
    """Every logged field of a short fixed-seed run, keyed ``topic:field``."""
    path = EXPERIMENTS / f"{name}.yaml"
    simulate(resolve(load_experiment(path, sets), path), out)
    log = read_log(out)
    arrays = {}
    for topic, stream in log.streams.items():
        arrays[f"{topic}:time_s"] = stream.time_s
        for field, values in stream.fields.items():
            arrays[f"{topic}:{field}"] = values
    return arrays


if __name__ == "__main__":
    with tempfile.TemporaryDirectory() as tmp:
        for name, sets in CASES.items():
            arrays = reference_arrays(name, sets, Path(tmp) / f"{name}.mcap")
            np.savez_compressed(HERE / f"reference_{name}.npz", **arrays)
            print(f"wrote {HERE / f'reference_{name}.npz'} ({len(arrays)} arrays)")
