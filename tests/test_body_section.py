"""A `body:` section maps any model onto muscles, legs and a torso.

The model here is written for the test: the hexapod with every name changed (legs fl, ml,
hl, fr, mr, hr; joints `*_yaw`/`*_pitch`; muscles `*_raise`, `*_lower`, `*_pro`,
`*_retro`; torso `chassis`), no actuators, no sensors (the feet are geoms), no body-length
number, and one joint axis flipped (its sign is -1 in the body section). Physically it is
the same robot, so it must walk as the hexapod does, logged under its own names.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from musclerun.provenance import load_run
from musclerun.record import read_log
from musclerun.simulate import simulate

ROOT = Path(__file__).resolve().parents[1]
LEGS = {"L1": "fl", "L2": "ml", "L3": "hl", "R1": "fr", "R2": "mr", "R3": "hr"}
ROLES = {"up": "raise", "down": "lower", "fwd": "pro", "back": "retro"}


def renamed_hexapod(folder: Path) -> Path:
    xml = (ROOT / "models" / "hexapod.xml").read_text()
    xml = re.sub(r"\s*<actuator>.*?</actuator>", "", xml, flags=re.DOTALL)
    xml = re.sub(r"\s*<sensor>.*?</sensor>", "", xml, flags=re.DOTALL)
    xml = re.sub(r"\s*<custom>.*?</custom>", "", xml, flags=re.DOTALL)
    # fr's yaw axis is flipped: its angle reads backward, which body.legs corrects (sign -1)
    xml = xml.replace('<joint name="R1_swing" axis="0 0 1"', '<joint name="R1_swing" axis="0 0 -1"')
    for old, new in LEGS.items():
        xml = xml.replace(f"{old}_swing", f"{new}_yaw").replace(f"{old}_lift", f"{new}_pitch")
        for role, name in ROLES.items():
            xml = xml.replace(f'"{old}_{role}"', f'"{new}_{name}"')
            xml = xml.replace(f"{old}_{role}_", f"{new}_{name}_")
        xml = xml.replace(f"{old}_foot_geom", f"{new}_toe")
        xml = re.sub(rf"\b{old}_", f"{new}_", xml)
    xml = xml.replace('"torso', '"chassis')
    leftover = re.findall(r"\S*(?:L1|R3|torso)\S*", xml)
    assert not leftover and "<general name" not in xml, leftover[:5]
    path = folder / "bug.xml"
    path.write_text(xml)
    return path


def experiment(folder: Path, duration_s: float) -> Path:
    data = yaml.safe_load((ROOT / "experiments" / "hexapod_tripod.yaml").read_text())
    data["name"] = "bug"
    data["model"] = str(renamed_hexapod(folder))
    data["duration_s"] = duration_s
    legs = {}
    for new in LEGS.values():
        legs[new] = {
            "protraction": {"joint": f"{new}_yaw", "sign": -1} if new == "fr" else f"{new}_yaw",
            "lift": f"{new}_pitch",
            "foot": f"{new}_toe",
            "muscles": {role: f"{new}_{name}" for role, name in ROLES.items()},
        }
    data["body"] = {"torso": "chassis", "muscles": ["*"], "legs": legs}
    coupling = data["coupling"]
    coupling["legs"] = list(LEGS.values())
    for group in coupling["groups"]:
        group["pairs"] = [[LEGS[a], LEGS[b]] for a, b in group["pairs"]]
    path = folder / "bug.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory):
    folder = tmp_path_factory.mktemp("body")
    exp = experiment(folder, 3.0)
    simulate(load_run(exp), folder / "bug.mcap")
    hexapod = ROOT / "experiments" / "hexapod_tripod.yaml"
    simulate(load_run(hexapod, ["duration_s=3"]), folder / "hexapod.mcap")
    return exp, read_log(folder / "bug.mcap"), read_log(folder / "hexapod.mcap")


def test_the_log_speaks_the_model_s_names(logs) -> None:
    _, bug, _ = logs
    muscles = [f"{new}_{name}" for new in LEGS.values() for name in ROLES.values()]
    assert bug.stream("/neurons").names == bug.stream("/muscles").names
    assert sorted(bug.stream("/muscles").names) == sorted(muscles)
    assert bug.stream("/legs").names == list(LEGS.values())
    assert bug.stream("/contacts").names == list(LEGS.values())
    assert bug.stream("/body").names == ["chassis"]
    joints = bug.stream("/joints").names
    assert "fl_yaw" in joints and "hr_pitch" in joints
    # the actuators musclerun added are in the model the log carries
    assert b'tendon="fl_raise"' in bug.attachments["model.xml"]
    body = bug.metadata["musclerun.body"]
    assert float(body["body_length_m"]) == pytest.approx(0.24)  # the chassis' extent along x


def test_the_renamed_robot_moves_as_the_hexapod(logs) -> None:
    """Same physics, other names (and one flipped axis read with sign -1): the same walk,
    to within what writing the built model out again changes."""
    _, bug, hexapod = logs
    a, b = bug.stream("/legs"), hexapod.stream("/legs")
    np.testing.assert_array_equal(a.time_s, b.time_s)
    for field in ("protraction", "lift"):
        # measured: at most 1e-6 rad over 3 s (the floats MjSpec.to_xml rounds)
        assert np.abs(a.fields[field] - b.fields[field]).max() < 1e-4, field
    # the flipped joint: the log reads forward as positive, as for every other leg
    fr = list(LEGS.values()).index("fr")
    assert np.corrcoef(a.fields["protraction"][:, fr], b.fields["protraction"][:, fr])[0, 1] > 0.99
    # foot geoms carry the load the touch sensors saw: the same stance, sample by sample
    force_a = bug.stream("/contacts").fields["normal_force"]
    force_b = hexapod.stream("/contacts").fields["normal_force"]
    assert (force_a > 1.0).any()
    np.testing.assert_allclose(force_a, force_b, atol=0.05)


def test_body_section_errors_name_the_field_and_the_valid_names(logs, tmp_path: Path) -> None:
    exp, _, _ = logs
    data = yaml.safe_load(exp.read_text())
    cases = {
        "legs.fl.lift": ("body.legs.fl.lift", "no hinge or slide joint 'nope'"),
        "legs.fl.foot": ("body.legs.fl.foot", "no touch sensor or geom 'nope'"),
        "legs.fl.muscles.up": ("body.legs.fl.muscles.up", "'nope' is not a muscle"),
        "torso": ("body.torso", "no body 'nope'"),
        "muscles": ("body.muscles", "no tendon matches 'nope'"),
    }
    for key, needles in cases.items():
        broken = yaml.safe_load(yaml.safe_dump(data))
        node = broken["body"]
        *parents, last = key.split(".")
        for part in parents:
            node = node[part]
        node[last] = ["nope"] if key == "muscles" else "nope"
        path = tmp_path / f"{key}.yaml"
        path.write_text(yaml.safe_dump(broken))
        proc = subprocess.run(
            [sys.executable, "-m", "musclerun.cli", "validate", str(path)],
            capture_output=True, text=True, timeout=120,
        )  # fmt: skip
        lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
        assert proc.returncode == 2 and len(lines) == 1, (key, proc.stderr)
        assert "Traceback" not in proc.stderr
        for needle in needles:
            assert needle in lines[0], (key, lines[0])


def test_a_built_model_reruns_identically(logs, tmp_path: Path) -> None:
    """The log carries the model with the added actuators: rerun adds nothing, changes
    nothing."""
    exp, bug, _ = logs
    log = exp.parent / "bug.mcap"
    again = tmp_path / "again.mcap"
    proc = subprocess.run(
        [sys.executable, "-m", "musclerun.cli", "rerun", str(log), "-o", str(again), "-q"],
        capture_output=True, text=True, timeout=120, cwd=tmp_path,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    rerun = read_log(again)
    assert rerun.attachments["model.xml"] == bug.attachments["model.xml"]
    for topic in ("/neurons", "/muscles", "/legs", "/contacts", "/body"):
        for name, values in bug.stream(topic).fields.items():
            np.testing.assert_array_equal(rerun.stream(topic).fields[name], values)


def test_the_renamed_robot_is_analysed_under_its_own_names(tmp_path: Path) -> None:
    """Gait analysis of the body-section robot: its legs by their names, the gait of the
    hexapod (the six legs in role order L1..R3 are fl, ml, hl, fr, mr, hr)."""
    from musclerun.analysis import analyze_log

    exp = experiment(tmp_path, 15.0)
    simulate(load_run(exp), tmp_path / "bug.mcap")
    hexapod = ROOT / "experiments" / "hexapod_tripod.yaml"
    simulate(load_run(hexapod, ["duration_s=15"]), tmp_path / "hexapod.mcap")
    bug = analyze_log(tmp_path / "bug.mcap", tmp_path / "a", figures=False).metrics
    ref = analyze_log(tmp_path / "hexapod.mcap", tmp_path / "b", figures=False).metrics
    assert bug["legs"] == list(LEGS.values())
    assert bug["gait_label"] == ref["gait_label"] == "tripod"
    for old, new in LEGS.items():
        lead = (bug["relative_phase_deg"][new] - ref["relative_phase_deg"][old] + 180) % 360
        assert abs(lead - 180) < 2.0, (new, bug["relative_phase_deg"][new])
        assert bug["duty_factor"][new] == pytest.approx(ref["duty_factor"][old], abs=0.02)
    assert bug["forward_speed_m_per_s"] == pytest.approx(ref["forward_speed_m_per_s"], rel=0.02)
