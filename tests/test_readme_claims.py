"""Claims cannot go stale: the README's measured numbers are what the code computes now."""

from __future__ import annotations

import importlib
import re
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"


def _results() -> ModuleType:
    """studies/results.py, importable by name (its process pool's workers import it too)."""
    studies = str(ROOT / "studies")
    if studies not in sys.path:
        sys.path.insert(0, studies)
    return importlib.import_module("results")


def test_readme_has_every_results_block() -> None:
    results = _results()
    text = README.read_text()
    for name in results.BLOCKS:
        assert results.read_block(text, name).strip(), f"results block {name!r} is empty"


def test_block_replacement_round_trips() -> None:
    results = _results()
    text = "a\n<!-- results:x -->\nold\n<!-- /results:x -->\nb\n"
    new = results.replace_block(text, "x", "new\n")
    assert results.read_block(new, "x") == "new\n" and new.startswith("a\n") and new.endswith("b\n")
    with pytest.raises(KeyError):
        results.replace_block(text, "missing", "")


@pytest.mark.slow
def test_readme_results_are_what_the_code_computes() -> None:
    """Fresh runs (about 50 runs of 30 s and the two studies) give the README's tables."""
    results = _results()
    measured, studies = results.measure_all()
    text = README.read_text()
    for name, content in results.blocks(measured, studies).items():
        readme_block = results.read_block(text, name)
        if name == "session":  # wall times differ from machine to machine
            readme_block = results.without_wall_times(readme_block)
            content = results.without_wall_times(content)
        assert readme_block == content, (
            f"README block {name!r} is stale: run 'make results'\n--- README\n"
            f"{readme_block}--- now\n{content}"
        )
    _check_sole_prose(results, measured)
    # the science the onset table shows: the embodied estimate w_y + w_s = Hopf line holds
    # on the grid within one grid step (0.1)
    keys, rows = studies[results.SINGLE_JOINT_STUDY]
    for line in results.onset_table(keys, rows).splitlines()[2:]:
        w_s, onset, estimate, _ = (c.strip() for c in line.strip("|").split("|"))
        assert onset != "-", f"w_s {w_s}: the joint never oscillates on the grid"
        assert abs(float(onset) - float(estimate)) <= 0.1 + 1e-9, line


def test_readme_quadruped_table_is_what_the_code_computes() -> None:
    """The quadruped's table (15 runs of 30 s, about 10 s on 2 cores) from fresh runs; the
    sole variants' table is re-measured with every other block in the slow test above."""
    results = _results()
    measured = results.measure(results.QUADRUPED)
    readme_block = results.read_block(README.read_text(), "quadruped")
    content = results.quadruped_table(measured)
    assert readme_block == content, (
        f"README block 'quadruped' is stale: run 'make results'\n--- README\n"
        f"{readme_block}--- now\n{content}"
    )
    # what the prose says of the controls and of the trot
    trot = [measured[("quadruped_trot.yaml", s, ())] for s in results.QUADRUPED_SEEDS]
    assert all(m["gait_label"] == "trot" for m in trot)
    for s in results.QUADRUPED_SEEDS:
        no_interleg = measured[("quadruped_no_interleg.yaml", s, ())]
        assert no_interleg["forward_speed_body_lengths_per_s"] < 0.1  # "turns instead of walking"
        assert abs(no_interleg["heading_change_deg"]) > 90.0
        no_feedback = measured[("quadruped_no_feedback.yaml", s, ())]
        assert no_feedback["gait_label"] == "none"  # "nothing moves"


def test_readme_quadruped_facts() -> None:
    """The computed facts of the quadruped's prose: mass, sole, couplings, attractoring."""
    import xml.etree.ElementTree as ET

    from musclerun.body import Body
    from musclerun.config import load_experiment
    from musclerun.expand import resolve
    from musclerun.neuron import hopf_margin

    text = " ".join(README.read_text().split())
    section = text[text.index("## A quadruped") : text.index("## Sweeps and regime maps")]
    model = ROOT / "models" / "quadruped.xml"
    body = Body(model)
    assert f"total mass {body.mass_kg:.3f} kg" in section
    feet = [g for g in ET.parse(model).iter("geom") if g.get("name", "").endswith("_foot_geom")]
    assert len(feet) == 4
    for foot in feet:
        x0, y0, z0, x1, y1, z1 = (float(v) for v in foot.get("fromto", "").split())
        radius = float(foot.get("size", ""))
        assert foot.get("type") == "capsule" and (y0, z0) == (y1, z1) and x0 == -x1
        half_mm, radius_mm = x1 * 1000, radius * 1000
        assert f"a capsule of radius {radius_mm:g} mm along x over +-{half_mm:g} mm" in section
        assert f"({2 * (half_mm + radius_mm):g} mm long, {2 * radius_mm:g} mm wide)" in section
    trot = load_experiment(ROOT / "experiments" / "quadruped_trot.yaml")
    hexapod = load_experiment(ROOT / "experiments" / "hexapod_tripod.yaml")
    assert trot.neuron == hexapod.neuron and trot.muscle == hexapod.muscle
    assert trot.coupling.alpha == hexapod.coupling.alpha
    groups = {g.name: g.beta for g in trot.coupling.groups}
    assert f"(beta {groups['ipsilateral']:g} and {groups['contralateral']:g}," in section
    assert groups == {g.name: g.beta for g in hexapod.coupling.groups}
    assert np.all(hopf_margin(resolve(trot).neuron) > 0)  # "every isolated neuron is attractoring"


# What a pointer out of the repository looks like: a temporary or machine path, or the
# notes kept beside the project. Spelled in parts so that this line is not one itself.
_OUTSIDE_PARTS = (("/", "tmp/"), ("../", "shared"), ("GAIT_", "METRICS"), ("FINDINGS", ".md"),
                  ("STYLE", ".md"), ("/", "work/"))  # fmt: skip
OUTSIDE = re.compile("|".join(re.escape(a + b) for a, b in _OUTSIDE_PARTS))


def test_nothing_points_outside_the_repository() -> None:
    listed = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True)
    if listed.returncode == 0:
        files = listed.stdout.split()
    else:  # a copy of the tree without its .git (as make mutation makes)
        skip = {".venv", "out", ".git", ".pytest_cache", ".mypy_cache", ".ruff_cache"}
        files = [
            p.relative_to(ROOT).as_posix()
            for p in ROOT.rglob("*")
            if p.is_file() and not skip & set(p.relative_to(ROOT).parts)
        ]
    me = Path(__file__).relative_to(ROOT).as_posix()
    offenders = []
    for name in files:
        path = ROOT / name
        if name == me or path.suffix not in {".py", ".md", ".yaml", ".yml", ".xml", ".toml", ""}:
            continue
        if not path.is_file():
            continue
        for n, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
            if OUTSIDE.search(line):
                offenders.append(f"{name}:{n}: {line.strip()}")
    assert not offenders, "\n".join(offenders)


def test_readme_model_and_parameter_facts() -> None:
    """The computed facts the README's prose states: Hopf margin, couplings, masses."""
    from musclerun.body import Body
    from musclerun.config import load_experiment
    from musclerun.expand import resolve
    from musclerun.neuron import hopf_margin

    text = " ".join(README.read_text().split())
    exp = load_experiment(ROOT / "experiments" / "hexapod_tripod.yaml")
    margin = float(hopf_margin(resolve(exp).neuron).min())
    assert f"attractoring, margin {margin:.2f}" in text
    groups = {g.name: g.beta for g in exp.coupling.groups}
    assert f"alpha {exp.coupling.alpha:g} within a leg along `[up, back, down, fwd]`" in text
    assert f"beta {groups['ipsilateral']:g} between ipsilateral neighbours" in text
    assert f"beta {groups['contralateral']:g} between left and right" in text
    body = Body(ROOT / "models" / "hexapod.xml")
    assert f"total mass {body.mass_kg:.1f} kg" in text
    assert f"body length {body.body_length_m:.2f} m" in text


def test_readme_metric_thresholds_are_the_code_s() -> None:
    from musclerun import gait

    text = " ".join(README.read_text().split())
    settings = gait.GaitSettings()
    assert f"two nearest templates ({gait.label_max_distance():.2f} rad)" in text
    assert f"fewer than {settings.min_window_strides:g} strides" in text.replace("three", "3")
    assert f"fewer than {settings.min_samples_per_stride:g} samples per stride" in text


def test_readme_speed_table_is_the_committed_bench() -> None:
    """The Speed table is drawn from figures/bench.json, the measurement `make bench` wrote."""
    import json

    benchmarks = str(ROOT / "benchmarks")
    if benchmarks not in sys.path:
        sys.path.insert(0, benchmarks)
    report = importlib.import_module("report")
    bench = json.loads((ROOT / "figures" / "bench.json").read_text())
    assert _results().read_block(README.read_text(), "speed") == report.speed_block(bench)
    assert set(bench["trees"]) == {"before", "after"} and "summary" in bench


def _check_sole_prose(results: ModuleType, measured: dict) -> None:
    """The numbers the quadruped's prose gives of the sphere feet and the 20-25 mm soles."""
    text = " ".join(README.read_text().split())

    def runs(mm: int) -> list[dict]:
        variant = (f"{results.VARIANT}{mm / 1000!r}",)
        return [measured[("quadruped_trot.yaml", s, variant)] for s in results.QUADRUPED_SEEDS]

    def span(values: list[float], spec: str) -> str:
        return f"{format(min(values), spec)}-{format(max(values), spec)}"

    sphere = runs(0)
    hind = [m[key][leg] for m in sphere for key in ("duty_factor",) for leg in ("LH", "RH")]
    locked = [m["plv"][leg] for m in sphere for leg in ("LH", "RH")]
    assert f"short swings (duty factor {span(hind, '.2f')})" in text
    assert f"locked to the fore legs (PLV {span(locked, '.2f')})" in text
    assert all(
        m["gait_label"] == "unclassified" and m["nearest_template"] == "pace" for m in sphere
    )
    pace = [m["template_distance_rad"] for m in sphere]
    assert f"phases are {span(pace, '.2f')} rad from the nearest template (the pace)" in text
    for leg in ("LH", "RH"):
        leads = span([m["relative_phase_deg"][leg] for m in sphere], ".0f")
        assert leads in text, (leg, leads)
    loose = runs(20) + runs(25)
    assert all("not phase-locked" in m["gait_label_reason"] for m in loose)
    hind_plv = [m["plv"][leg] for m in loose for leg in ("LH", "RH")]
    assert f"(PLV {span(hind_plv, '.2f')} against LF for the hind legs)" in text
