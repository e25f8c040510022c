"""Antagonists declared (`body.antagonists`): the analysis pairs exactly the declared muscles,
in their order, where the names say nothing.

The model is written here: a two-joint arm in gravity whose four fixed tendons have
anatomical names (deltoid and latissimus on the shoulder, biceps and triceps on the elbow),
with no actuators (``body.muscles`` gives each musclerun's pull-only one). No name carries
a role of the analysis's name pairing, and there are more than two muscles, so without the
key the analysis finds no pairs.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from musclerun.analysis import analyze_log
from musclerun.config import load_experiment
from musclerun.provenance import load_run
from musclerun.record import read_log
from musclerun.simulate import simulate

ROOT = Path(__file__).resolve().parents[1]

ARM = """<mujoco model="arm">
  <worldbody>
    <light name="sun" pos="0 0 3" dir="0 0 -1"/>
    <body name="upper_arm" pos="0 0 1">
      <joint name="shoulder" type="hinge" axis="0 1 0" range="-60 60" damping="0.01"/>
      <geom name="humerus" type="capsule" fromto="0 0 0 0.3 0 0" size="0.02" mass="0.2"/>
      <body name="forearm" pos="0.3 0 0">
        <joint name="elbow" type="hinge" axis="0 1 0" range="-60 60" damping="0.01"/>
        <geom name="radius" type="capsule" fromto="0 0 0 0.3 0 0" size="0.02" mass="0.1"/>
      </body>
    </body>
  </worldbody>
  <tendon>
    <fixed name="deltoid"><joint joint="shoulder" coef="-0.05"/></fixed>
    <fixed name="latissimus"><joint joint="shoulder" coef="0.05"/></fixed>
    <fixed name="biceps"><joint joint="elbow" coef="-0.05"/></fixed>
    <fixed name="triceps"><joint joint="elbow" coef="0.05"/></fixed>
  </tendon>
</mujoco>
"""
MUSCLES = ["deltoid", "latissimus", "biceps", "triceps"]


def write_experiment(folder: Path, antagonists: object = None) -> Path:
    """The arm's experiment (8 s), with ``body.antagonists`` unless it is None."""
    (folder / "arm.xml").write_text(ARM)
    body: dict[str, object] = {"muscles": MUSCLES}
    if antagonists is not None:
        body["antagonists"] = antagonists
    data = {
        "name": "anatomical",
        "model": "arm.xml",
        "duration_s": 8.0,
        "body": body,
        "neuron": {"tau_x_s": 0.05, "tau_b_s": 0.5, "a": 10.0, "w_s": 1.0, "w_y": 0.05, "y_b": 0.5},
        "muscle": {"K_s_N": 100.0, "F_max_N": 50.0},
        "coupling": {"alpha": 0.0},
    }
    path = folder / "arm.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def metrics_of(folder: Path, antagonists: object = None) -> dict:
    """The analysis's metrics (as written to metrics.json) of an 8 s run of the arm."""
    folder.mkdir(exist_ok=True)
    simulate(load_run(write_experiment(folder, antagonists)), folder / "arm.mcap")
    result = analyze_log(folder / "arm.mcap", folder / "analysis", figures=False)
    assert result.metrics_path is not None
    return json.loads(result.metrics_path.read_text())


def test_without_the_key_anatomical_names_give_no_pairs(tmp_path: Path) -> None:
    metrics = metrics_of(tmp_path)
    assert metrics["muscles"] == MUSCLES
    assert metrics["antagonist_pairs"] == []
    assert metrics["antagonist_lag_deg"] == {}
    # the key is left out of the logged experiment when unset
    record = read_log(tmp_path / "arm.mcap").metadata["musclerun.experiment"]["json"]
    assert "antagonists" not in record


def test_declared_pairs_are_analysed_in_their_order_in_anti_phase(tmp_path: Path) -> None:
    metrics = metrics_of(tmp_path, [["biceps", "triceps"], ["deltoid", "latissimus"]])
    assert metrics["antagonist_pairs"] == [["biceps", "triceps"], ["deltoid", "latissimus"]]
    lags = metrics["antagonist_lag_deg"]
    assert list(lags) == ["biceps/triceps", "deltoid/latissimus"]
    for key, lag in lags.items():
        assert abs(abs(lag) - 180.0) < 10.0, (key, lag)  # measured: 180.0
        assert metrics["antagonist_plv"][key] > 0.9, key  # measured: 1.00
        assert metrics["antagonist_anti_phase_error_deg"][key] < 10.0, key


def test_a_pair_across_two_joints_is_analysed_as_declared(tmp_path: Path) -> None:
    """The analysis reads the declared pair, not the anatomy: biceps against deltoid (elbow
    against shoulder, which oscillate at 0.66 and 0.56 Hz) is far from anti-phase, and the
    lag is of the second muscle against the first (measured: 106 and -107 deg)."""
    forward = metrics_of(tmp_path / "a", [["biceps", "deltoid"]])
    backward = metrics_of(tmp_path / "b", [["deltoid", "biceps"]])
    assert forward["antagonist_pairs"] == [["biceps", "deltoid"]]
    assert backward["antagonist_pairs"] == [["deltoid", "biceps"]]
    lag = forward["antagonist_lag_deg"]["biceps/deltoid"]
    assert forward["antagonist_anti_phase_error_deg"]["biceps/deltoid"] > 45.0
    assert lag > 45.0 and backward["antagonist_lag_deg"]["deltoid/biceps"] < -45.0


def test_the_key_is_left_out_of_the_dump_when_unset(tmp_path: Path) -> None:
    exp = load_experiment(write_experiment(tmp_path))
    assert "antagonists" not in exp.model_dump(mode="json")["body"]
    declared = load_experiment(write_experiment(tmp_path, [["biceps", "triceps"]]))
    assert declared.model_dump(mode="json")["body"]["antagonists"] == [["biceps", "triceps"]]


@pytest.mark.parametrize(
    ("antagonists", "needles"),
    [
        ([["biceps", "nope"]], ["body.antagonists", "'nope' is not a muscle", ", ".join(MUSCLES)]),
        ([["biceps", "biceps"]], ["body.antagonists", "'biceps' is paired with itself"]),
        ([["biceps"]], ["body.antagonists.0", "at least 2 items"]),
        ([["biceps", "triceps"], ["triceps", "biceps"]], ["body.antagonists", "given twice"]),
    ],
)
def test_bad_pairs_are_one_error_line(tmp_path: Path, antagonists: object, needles: list) -> None:
    path = write_experiment(tmp_path, antagonists)
    for command in ("validate", "simulate"):
        proc = subprocess.run(
            [sys.executable, "-m", "musclerun.cli", command, str(path)],
            capture_output=True, text=True, timeout=120, cwd=tmp_path,
        )  # fmt: skip
        lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
        assert proc.returncode == 2 and len(lines) == 1, (command, proc.stderr)
        assert "arm.yaml" in lines[0] and "Traceback" not in proc.stderr
        for needle in needles:
            assert needle in lines[0], (command, lines[0])


def test_a_walking_robot_s_declared_pairs_are_not_dropped_silently(tmp_path: Path) -> None:
    """A robot with a torso has no antagonist analysis: declared pairs are warned about."""
    from musclerun.analysis.muscles import UnanalysedAntagonistsWarning

    hexapod = ROOT / "experiments" / "hexapod_tripod.yaml"
    run = load_run(hexapod, ["duration_s=3", "body.antagonists=[[L1_up, L1_down]]"])
    simulate(run, tmp_path / "hexapod.mcap")
    with pytest.warns(UnanalysedAntagonistsWarning, match="body.antagonists: a hexapod log"):
        analyze_log(tmp_path / "hexapod.mcap", figures=False, write=False)
