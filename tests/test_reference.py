"""Optimisations must leave the logged values of a fixed-seed run unchanged.

The reference logs in tests/data were written by tests/data/make_reference.py; a change
that is meant to change results regenerates them and says so in the CHANGELOG.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

DATA = Path(__file__).resolve().parent / "data"
_spec = importlib.util.spec_from_file_location("make_reference", DATA / "make_reference.py")
assert _spec is not None and _spec.loader is not None
make_reference = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(make_reference)


@pytest.mark.parametrize("name", sorted(make_reference.CASES))
def test_logged_values_match_the_reference(tmp_path, name) -> None:
    reference = np.load(DATA / f"reference_{name}.npz")
    now = make_reference.reference_arrays(name, make_reference.CASES[name], tmp_path / "x.mcap")
    # the streams the reference has (a new stream needs no new reference; a lost one fails)
    assert set(reference.files) <= set(now), sorted(set(reference.files) - set(now))
    for key in reference.files:
        # bit-identical with the same MuJoCo and C library (no CPU-dependent kernel is in
        # the loop); the tolerance admits another C library's tanh or another MuJoCo
        # build, not a change of the numerics
        np.testing.assert_allclose(now[key], reference[key], rtol=1e-7, atol=1e-9, err_msg=key)
