"""Every figure of ``analyze_log`` is a real, non-blank image of the stated size."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread

from musclerun import gait, plots
from musclerun.analysis import analyze_log
from musclerun.config import load_experiment
from musclerun.expand import resolve
from musclerun.simulate import simulate

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"
WIDTH_PX = round(plots.FIGSIZE_IN[0] * plots.DPI)  # 960
HEIGHT_PX = round(plots.FIGSIZE_IN[1] * plots.DPI)  # 540
MIN_PIXEL_STD = 0.03  # of values in [0, 1]; a blank white or single-colour image is ~0

FIGURES = {
    "hexapod": {
        "fig_leg_angles",
        "fig_footfall",
        "fig_relative_phase",
        "fig_limit_cycles",
        "fig_r_tri",
    },
    "joint": {"fig_neuron_portrait", "fig_activities", "fig_joint_angle"},
    "leg": {"fig_neuron_portrait", "fig_activities", "fig_foot_loop"},
}
EXPERIMENT_OF = {"hexapod": "hexapod_tripod", "joint": "single_joint", "leg": "single_leg"}


@pytest.fixture(scope="module", params=sorted(FIGURES))
def analysed(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory):
    kind = request.param
    name = EXPERIMENT_OF[kind]
    yaml = EXPERIMENTS / f"{name}.yaml"
    folder = tmp_path_factory.mktemp(name)
    duration = 30 if kind == "hexapod" else 12
    simulate(resolve(load_experiment(yaml, [f"duration_s={duration}"]), yaml), folder / "x.mcap")
    formats = ("png", "svg") if kind == "joint" else ("png",)
    return kind, analyze_log(folder / "x.mcap", folder / "out", formats=formats)


def _check_png(path: Path) -> None:
    image = imread(path)
    assert image.shape[:2] == (HEIGHT_PX, WIDTH_PX), path.name
    assert image.shape[2] in (3, 4)
    rgb = image[..., :3]
    assert float(rgb.std()) > MIN_PIXEL_STD, path.name
    # something besides the white background: a few percent of dark-ish pixels (lines, text)
    dark = np.mean(rgb.mean(axis=2) < 0.5)
    assert dark > 0.005, path.name


def test_every_figure_is_written_and_is_a_real_image(analysed) -> None:
    kind, result = analysed
    assert result.kind == kind
    pngs = [p for p in result.figures if p.suffix == ".png"]
    assert {p.stem for p in pngs} == FIGURES[kind]
    for path in pngs:
        assert path.parent == result.out_dir and path.stat().st_size > 10_000
        _check_png(path)


def test_requested_extra_formats_are_written(analysed) -> None:
    kind, result = analysed
    svgs = [p for p in result.figures if p.suffix == ".svg"]
    if kind != "joint":
        assert not svgs
        return
    assert {p.stem for p in svgs} == FIGURES[kind]
    for path in svgs:
        text = path.read_text()
        assert text.lstrip().startswith("<?xml") and "<svg" in text


def test_figures_differ_from_each_other(analysed) -> None:
    """No figure is a copy of another (each plots its own data)."""
    _, result = analysed
    images = [imread(p)[..., :3] for p in result.figures if p.suffix == ".png"]
    for i in range(len(images)):
        for j in range(i + 1, len(images)):
            assert not np.array_equal(images[i], images[j])


def test_plot_functions_on_synthetic_signals(tmp_path) -> None:
    """The functions work on plain arrays: a sine per leg, tripod offsets."""
    t = np.arange(0.0, 10.0, 0.01)
    offsets = np.array(gait.TEMPLATES["tripod"])
    p = 0.4 * np.sin(2 * np.pi * (1.0 * t[:, None] + offsets[None, :]))
    lift = 0.3 * np.cos(2 * np.pi * (1.0 * t[:, None] + offsets[None, :]))
    window = t >= 3.0
    written = plots.leg_angles(t, p, gait.LEGS, tmp_path / "a", window=window, span_s=None)
    written += plots.limit_cycles(
        p, lift, gait.LEGS, window, tmp_path / "b", formats=("png", "pdf")
    )
    assert [w.name for w in written] == ["a.png", "b.png", "b.pdf"]
    for path in written[:2]:
        _check_png(path)
    assert written[2].read_bytes().startswith(b"%PDF")
    with pytest.raises(ValueError, match="gif"):
        plots.leg_angles(t, p, gait.LEGS, tmp_path / "c", formats=("gif",))
