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
        "fig_time_series",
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


# ------------------------------------------------------------------ figure content


@pytest.fixture
def captured(monkeypatch: pytest.MonkeyPatch) -> list:
    """The figures the plot functions save, kept (with their Axes) before they are cleared."""
    figures: list = []
    save = plots.figure.save

    def keep(fig, stem, formats):
        figures.append(
            [
                {
                    "texts": [t.get_text() for t in ax.texts],
                    "title": ax.get_title(),
                    "visible": ax.get_visible(),
                    "yticklabels": [t.get_text() for t in ax.get_yticklabels()],
                    "xlabel": ax.get_xlabel(),
                    "ylabel": ax.get_ylabel(),
                    "lines": len(ax.lines),
                    "collections": [type(c).__name__ for c in ax.collections],
                    "patches": [type(p).__name__ for p in ax.patches],
                    "legend": [t.get_text() for t in ax.get_legend().get_texts()]
                    if ax.get_legend()
                    else [],
                    "suptitle": fig._suptitle.get_text() if fig._suptitle else "",
                    "supxlabel": fig._supxlabel.get_text() if fig._supxlabel else "",
                }
                for ax in fig.axes
            ]
        )
        return save(fig, stem, formats)

    for module in (plots.run, plots.sweep, plots.search):  # each saves its figures
        monkeypatch.setattr(module, "save", keep)
    return figures


def test_regime_map_writes_values_marks_the_cap_and_the_base_point(tmp_path, captured) -> None:
    xs, ys = np.array([0.0, 0.1, 0.33]), np.array([0.0, 0.5])
    grid = np.array([[0.0, 12.3456, 45.0], [3.0, 44.9, np.nan]])
    written = plots.plot_regime_map(
        xs, ys, grid, "w_s (sensory weight)", "w_y", "amplitude [deg]", tmp_path / "m",
        cap=(45.0, "hinge range -45..45 deg"), marker=plots.Marker(0.1, 0.5, "base (0.1, 0.5)"),
        caption="one run (seed 0); runs of 8 s",
    )  # fmt: skip
    _check_png(written[0])
    ax = captured[0][0]
    assert sorted(ax["texts"]) == sorted(["0", "12.3", "45.0", "3.0", "44.9", "-"])
    assert any("at the cap" in t for t in ax["legend"])  # 45.0 and 44.9 (>= 99 % of 45)
    assert ax["patches"].count("Rectangle") >= 2 + 2  # two hatched cells, the base cell outline
    assert "base (0.1, 0.5)" in ax["legend"]
    assert "seed 0" in captured[0][0]["supxlabel"] and "colour scale" in ax["supxlabel"]


def test_sweep_figures_name_the_axes_and_draw_one_key_as_a_line(tmp_path, captured) -> None:
    from musclerun import sweep as sw
    from musclerun.errors import ConfigError

    out = tmp_path / "sweep"
    out.mkdir()
    rows = ["run_id,neuron.w_s,seed,status,error,m"]
    for i, w in enumerate((0.0, 0.5, 1.0)):
        for seed in range(3):
            rows.append(f"r{i}{seed},{w},{seed},completed,,{w * 10 + seed}")
    (out / "summary.csv").write_text("\n".join(rows) + "\n")
    written = sw.plot_sweep(out, "neuron.w_s", None, "m", path=tmp_path / "line")
    _check_png(written[0])
    ax = captured[0][0]
    assert ax["xlabel"] == "w_s (sensory weight of s_rel)"
    assert ax["lines"] >= 2 and any("Poly" in c for c in ax["collections"])  # mean, runs, band
    assert "QuadMesh" not in ax["collections"]
    assert "mean over 3 seeds (0-2)" in ax["supxlabel"]
    (out / "summary.csv").write_text(
        "run_id,neuron.w_s,neuron.w_y,status,error,m\na,0,0,completed,,1\nb,1,0.5,completed,,2\n"
    )
    with pytest.raises(ConfigError, match="also varies neuron.w_y"):
        sw.plot_sweep(out, "neuron.w_s", None, "m", path=tmp_path / "line2")
    (out / "summary.csv").write_text(
        "run_id,neuron.w_s,neuron.w_y,status,error,m\na,0,0,completed,,1\nb,1,0,completed,,2\n"
    )
    sw.plot_sweep(out, "neuron.w_s", None, "m", path=tmp_path / "line3")  # w_y is one value
    sw.plot_sweep(out, "neuron.w_s", "neuron.w_y", "m", path=tmp_path / "map")
    assert "QuadMesh" in captured[-1][0]["collections"]
    assert sorted(captured[-1][0]["texts"]) == ["1.00", "2.00"]


def test_axis_labels_name_coupling_groups_in_both_key_forms() -> None:
    from musclerun import sweep as sw

    base = sw.expand_base(EXPERIMENTS / "study_hexapod_coupling.yaml")
    by_index = sw.axis_label("coupling.groups.0.beta", base)
    assert by_index == "beta ipsilateral (coupling.groups.0.beta)"
    named = "coupling.groups.contralateral.beta"
    assert sw.axis_label(named, base) == f"beta contralateral ({named})"
    assert sw.base_value(base, "coupling.groups.0.beta") == 0.33
    assert sw.base_value(base, "coupling.groups.ipsilateral.beta") == 0.33
    assert sw.axis_label("neuron.w_s") == "w_s (sensory weight of s_rel)"
    assert sw.axis_label("neuron.tau_b_s") == "tau_b [s] (threshold time constant)"
    assert sw.metric_label("r_tri").startswith("R_tri")
    assert sw.metric_label("joint_amplitude_deg.hinge") == (
        "joint amplitude [deg] of hinge (joint_amplitude_deg.hinge)"
    )
    joint = sw.expand_base(EXPERIMENTS / "study_single_joint_regime.yaml")
    cap = sw.metric_cap(joint, "joint_amplitude_deg.hinge")
    assert cap is not None and cap[0] == pytest.approx(45.0) and "-45..45" in cap[1]
    assert sw.metric_cap(joint, "r_tri") is None


def test_loops_show_their_direction_and_the_footfall_its_window(tmp_path, captured) -> None:
    from types import SimpleNamespace

    t = np.arange(0.0, 10.0, 0.01)
    offsets = np.array(gait.TEMPLATES["tripod"])
    p = 0.4 * np.sin(2 * np.pi * (t[:, None] + offsets[None, :]))
    lift = 0.3 * np.cos(2 * np.pi * (t[:, None] + offsets[None, :]))
    window = t >= 3.0
    plots.limit_cycles(p, lift, gait.LEGS, window, tmp_path / "lc")
    plots.foot_loop(p[:, :1], lift[:, :1], ["L1"], window, tmp_path / "fl")
    for figure in captured:
        for ax in figure:
            assert ax["texts"].count("") == plots.ARROWS  # the arrowheads (empty annotations)
    analysis = SimpleNamespace(
        time_s=t, window=window, stance=np.sin(2 * np.pi * p) > 0, legs=gait.LEGS
    )
    plots.footfall(analysis, tmp_path / "ff", span_s=4.0)
    ff = captured[-1][0]
    assert "6.0-10.0 s" in captured[-1][0]["suptitle"]
    assert "last 4 s of the analysed window 3.0-10.0 s" in ff["xlabel"]


def _synthetic_legs(legs: tuple[str, ...]):
    """A GaitAnalysis-like record of legs stepping at 1 Hz, leg j a fraction j/len later."""
    from types import SimpleNamespace

    t = np.arange(0.0, 10.0, 0.01)
    lag = np.arange(len(legs)) / len(legs)
    cycle = t[:, None] - lag[None, :]
    stance = np.mod(cycle, 1.0) < 0.6
    phase = 2 * np.pi * cycle
    p = 0.4 * np.cos(2 * np.pi * cycle)
    lift = 0.3 * np.sin(2 * np.pi * cycle)
    window = t >= 3.0
    analysis = SimpleNamespace(time_s=t, window=window, stance=stance, phase_rad=phase, legs=legs)
    return analysis, p, lift


@pytest.mark.parametrize(
    "legs", [("LF", "RF", "LH", "RH"), ("P1", "P2", "P3", "P4", "P5"), gait.LEGS]
)
def test_leg_figures_have_one_panel_or_row_per_leg(tmp_path, captured, legs) -> None:
    analysis, p, lift = _synthetic_legs(legs)
    hexapod = legs == gait.LEGS
    written = plots.footfall(analysis, tmp_path / "ff")
    written += plots.relative_phase(analysis, tmp_path / "rp")
    written += plots.limit_cycles(p, lift, legs, analysis.window, tmp_path / "lc")
    written += plots.leg_angles(analysis.time_s, p, legs, tmp_path / "la")
    for path in written:
        _check_png(path)
    footfall, phases, cycles, angles = captured
    assert footfall[0]["yticklabels"] == list(legs)
    assert bool(footfall[0]["legend"]) == hexapod  # the tripod colours only for the hexapod
    for figure in (phases, cycles):
        shown = [ax for ax in figure if ax["visible"]]
        assert len(shown) == len(legs)
    assert [ax["title"].split(":")[0] for ax in phases[: len(legs)]] == list(legs)
    assert [ax["title"] for ax in cycles[: len(legs)]] == list(legs)
    assert f"phase lead over {legs[0]}" in phases[0]["suptitle"]
    assert ("tripod" in phases[0]["suptitle"]) == hexapod
    # every leg is drawn in the angle panels: left and right, or one panel for other names
    drawn = [name for ax in angles for name in ax["legend"]]
    assert sorted(drawn) == sorted(legs)
    assert len(angles) == (2 if all(leg[0] in "LR" for leg in legs) else 1)
