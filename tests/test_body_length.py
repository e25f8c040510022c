"""The body length that speeds in body lengths/s (and the push-recovery band) divide by.

Documented order (musclerun.config.BodyConfig.body_length_m): the experiment's
``body.body_length_m``, else the model's ``<numeric name="body_length_m">``, else the
torso's extent along x. The bundled models have the numeric equal to the torso's extent
(0.24 m), so here a copy of the hexapod says 0.30 m while its torso box stays 0.24 m long.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from musclerun.analysis import analyze_log
from musclerun.provenance import load_run
from musclerun.record import read_log
from musclerun.simulate import simulate

ROOT = Path(__file__).resolve().parents[1]
HEXAPOD = ROOT / "experiments" / "hexapod_tripod.yaml"
NUMERIC = '<numeric name="body_length_m" data="0.24"/>'
TORSO_M = 0.24  # the torso box: size 0.12 (half) along x


def _model(tmp_path: Path, numeric: str | None) -> Path:
    text = (ROOT / "models" / "hexapod.xml").read_text()
    assert text.count(NUMERIC) == 1
    replaced = "" if numeric is None else f'<numeric name="body_length_m" data="{numeric}"/>'
    path = tmp_path / "hexapod.xml"
    path.write_text(text.replace(NUMERIC, replaced))
    return path


@pytest.mark.parametrize(
    ("numeric", "sets", "expected"),
    [
        ("0.3", [], 0.3),  # the model's number, not its torso's extent
        (None, [], TORSO_M),  # no number: the torso's extent along x
        ("0.3", ["body.body_length_m=0.5"], 0.5),  # the experiment's value over both
    ],
    ids=["the-models-number", "the-torsos-extent", "the-experiments-value"],
)
def test_the_body_length_default_follows_the_documented_order(
    tmp_path, numeric, sets, expected
) -> None:
    model = _model(tmp_path, numeric)
    run = load_run(HEXAPOD, [f"model={model}", *sets], duration_s=0.1)
    assert run.body.body_length_m == pytest.approx(expected, rel=1e-12)


def test_speeds_in_body_lengths_divide_by_the_models_number(tmp_path) -> None:
    run = load_run(HEXAPOD, [f"model={_model(tmp_path, '0.3')}"], duration_s=12.0)
    log = simulate(run, tmp_path / "h.mcap").log_path
    assert float(read_log(log).metadata["musclerun.body"]["body_length_m"]) == 0.3
    m = analyze_log(log, write=False).metrics
    assert m["body_length_m"] == 0.3
    assert m["forward_speed_m_per_s"] > 0.05  # it walks
    assert m["forward_speed_body_lengths_per_s"] == pytest.approx(
        m["forward_speed_m_per_s"] / 0.3, rel=1e-12
    )
