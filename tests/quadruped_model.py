"""A four-legged test model for the gait analysis of robots with other legs than the hexapod's.

The model is models/hexapod.xml with its middle legs removed (bodies, torso sites, tendons,
muscles, sensors) and the others renamed L1 -> LF, R1 -> RF, L3 -> LH, R3 -> RH; the
experiment is experiments/hexapod_tripod.yaml with its couplings renamed. It need not walk
well: it exercises the pipeline on legs named otherwise.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import yaml

from musclerun.config import load_experiment
from musclerun.expand import resolve
from musclerun.simulate import simulate

ROOT = Path(__file__).resolve().parents[1]
RENAME = {"L1": "LF", "R1": "RF", "L3": "LH", "R3": "RH"}
REMOVED = ("L2", "R2")
QUADRUPED_DURATION_S = 12.0


def _names_removed_leg(element: ET.Element) -> bool:
    return any(
        str(value).startswith(tuple(f"{leg}_" for leg in REMOVED))
        for key, value in element.attrib.items()
        if key in ("name", "site", "tendon", "joint", "objname")
    )


def quadruped_model(path: Path) -> Path:
    """models/hexapod.xml without L2, R2 (bodies, sites, tendons, muscles, sensors) and with
    the other legs renamed after ``RENAME``."""
    tree = ET.parse(ROOT / "models" / "hexapod.xml")
    for parent in list(tree.iter()):
        for child in list(parent):
            if _names_removed_leg(child):
                parent.remove(child)
    text = ET.tostring(tree.getroot(), encoding="unicode")
    for old, new in RENAME.items():
        text = text.replace(f'"{old}_', f'"{new}_')
    path.write_text(text)
    return path


def quadruped_experiment(folder: Path, duration_s: float = QUADRUPED_DURATION_S) -> Path:
    """experiments/hexapod_tripod.yaml on the quadruped model, its couplings renamed."""
    spec = yaml.safe_load((ROOT / "experiments" / "hexapod_tripod.yaml").read_text())
    spec["name"] = "quadruped_test"
    spec["model"] = str(quadruped_model(folder / "quadruped.xml"))
    spec["duration_s"] = duration_s
    coupling = spec["coupling"]
    coupling["legs"] = ["LF", "LH", "RF", "RH"]
    for group in coupling["groups"]:
        group["pairs"] = (
            [["LF", "LH"], ["RF", "RH"]]
            if group["name"] == "ipsilateral"
            else [["LF", "RF"], ["LH", "RH"]]
        )
    path = folder / "quadruped_test.yaml"
    path.write_text(yaml.safe_dump(spec))
    return path


def simulate_quadruped(folder: Path, duration_s: float = QUADRUPED_DURATION_S) -> Path:
    experiment = quadruped_experiment(folder, duration_s)
    log = folder / "quadruped_test.mcap"
    simulate(resolve(load_experiment(experiment, []), experiment), log)
    return log


SIX_LEG_RENAME = {"L1": "fl", "L2": "ml", "L3": "hl", "R1": "fr", "R2": "mr", "R3": "hr"}


def simulate_renamed_hexapod(folder: Path, duration_s: float) -> Path:
    """experiments/hexapod_tripod.yaml on models/hexapod.xml with every leg renamed after
    ``SIX_LEG_RENAME`` (the same robot, logged under other leg names)."""
    text = (ROOT / "models" / "hexapod.xml").read_text()
    for old, new in SIX_LEG_RENAME.items():
        text = text.replace(f'"{old}_', f'"{new}_')
    model = folder / "renamed.xml"
    model.write_text(text)
    spec = yaml.safe_load((ROOT / "experiments" / "hexapod_tripod.yaml").read_text())
    spec["name"] = "renamed_hexapod"
    spec["model"] = str(model)
    spec["duration_s"] = duration_s
    coupling = spec["coupling"]
    coupling["legs"] = [SIX_LEG_RENAME[leg] for leg in coupling["legs"]]
    for group in coupling["groups"]:
        group["pairs"] = [[SIX_LEG_RENAME[a], SIX_LEG_RENAME[b]] for a, b in group["pairs"]]
    experiment = folder / "renamed_hexapod.yaml"
    experiment.write_text(yaml.safe_dump(spec))
    log = folder / "renamed_hexapod.mcap"
    simulate(resolve(load_experiment(experiment, []), experiment), log)
    return log
