"""The README's robustness table from the ladders' sweep folders: ``make robustness``.

``make robustness`` runs every ladder ``experiments/study_robustness_<name>.yaml`` (a sweep
of one environment key over its levels, 20 seeds per level, the tripod of
hexapod_tripod.yaml) with ``musclerun sweep`` into ``out/robustness/<name>/`` (a second
run resumes: finished runs are skipped) and draws ``figures/robustness/<name>.png`` with
``musclerun plot-sweep`` (speed and survival against the level; the push ladder in two
slices, fore-aft and lateral, with the recovery time); the README shows those commands.
This script then reads the finished folders (it runs nothing) and writes:

- the README block ``<!-- results:robustness-ladders -->``: per ladder and level the
  survival rate (and how the others failed: flip or collapse), and over the runs that
  survived the forward speed [body lengths/s], R_tri, TCS, cost of transport and heading
  drift (medians, with the 10th-90th percentile range of the speed), and for pushes the
  recovery time (median over the runs that recovered, and how many recovered);
- ``figures/robustness.json``: the aggregated numbers.

The metrics are those of ``musclerun analyze`` over its default window (the last two
thirds of each 30 s run: 10-30 s), so a push at 15 s and a leg lost at 10 s fall inside
it; ``survived`` looks at the whole run. tests/test_readme_claims.py reruns one level of
each ladder on a few seeds and checks the block against them.

Run: ``.venv/bin/python studies/robustness.py [--out out/robustness] [--ladders rough,slope]``
after the sweeps.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "studies"))
from results import replace_block  # noqa: E402 - the README block mechanism

EXPERIMENTS = ROOT / "experiments"
OUT = ROOT / "out" / "robustness"
BLOCK = "robustness-ladders"


@dataclass(frozen=True)
class Ladder:
    name: str
    title: str  # the table's group heading
    key: str  # the swept key
    unit: str  # how a level is written

    @property
    def file(self) -> Path:
        return EXPERIMENTS / f"study_robustness_{self.name}.yaml"

    def level(self, value: Any) -> str:
        if self.name == "push":
            fx, fy, _ = value
            return f"{max(fx, fy):g} N s {'fore-aft' if fx else 'lateral'}"
        if self.name == "rough":
            return f"+-{1000 * value:g} mm"
        if self.name == "leg_loss":
            return f"{value} amputated"
        return f"{value:g}{self.unit}"

    def x(self, value: Any) -> float:
        """The level on the figure's x axis."""
        if self.name == "push":
            return float(max(value[0], value[1]))
        if self.name == "rough":
            return 1000.0 * float(value)
        if self.name == "leg_loss":
            return float(["L1", "L2", "L3"].index(value) + 1)
        return float(value)


LADDERS = (
    Ladder("rough", "rough ground", "environment.terrain.amplitude_m", ""),
    Ladder("slope", "slope", "environment.terrain.slope_deg", " deg"),
    Ladder("push", "push at 15 s", "environment.pushes.0.impulse_N_s", ""),
    Ladder("payload", "payload", "environment.payload_kg", " kg"),
    Ladder("leg_loss", "one leg lost at 10 s", "environment.damage.0.leg", ""),
    Ladder("friction", "ground friction", "environment.friction", ""),
)


def run_ladder(ladder: Ladder, out: Path = OUT) -> list[dict[str, Any]]:
    """Every run of a ladder's finished sweep folder ``out/<name>``: its level value, seed,
    status and metrics (the study as its sweep.yaml records it; nothing is run)."""
    from musclerun.sweep import RUN_FILE, SWEEP_FILE, expand_study

    folder = out / ladder.name
    if not (folder / SWEEP_FILE).is_file():
        raise SystemExit(
            f"{folder}: no {SWEEP_FILE}; run the ladder first: musclerun sweep {ladder.file} "
            f"-o {folder} (or make robustness)"
        )
    runs = []
    for spec in expand_study(folder / SWEEP_FILE).runs:
        try:
            record = json.loads((folder / spec.run_id / RUN_FILE).read_text())
        except (OSError, ValueError):
            record = {"status": "pending", "metrics": {}}
        runs.append(
            {
                "value": spec.overrides[ladder.key],
                "seed": spec.overrides.get("seed"),
                "status": record.get("status", "failed"),
                "metrics": record.get("metrics") or {},
            }
        )
    return runs


def _median(values: Sequence[float]) -> float | None:
    return float(np.median(values)) if values else None


def _num(m: Mapping[str, Any], key: str) -> float | None:
    v = m.get(key)
    if isinstance(v, bool) or v is None:
        return None
    f = float(v)
    return f if math.isfinite(f) else None


def recovery(m: Mapping[str, Any]) -> float | None:
    """The recovery time of a run's first push [s], or None (none, or never recovered)."""
    pushes = m.get("pushes") or []
    return _num(pushes[0], "recovery_time_s") if pushes else None


def aggregate(ladder: Ladder, runs: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per level (in file order): survival and the medians over the surviving runs."""
    levels: dict[str, dict[str, Any]] = {}
    for r in runs:
        key = json.dumps(r["value"])
        row = levels.setdefault(key, {"value": r["value"], "runs": []})
        row["runs"].append(r)
    out = []
    for row in levels.values():
        done = [r for r in row["runs"] if r["status"] == "completed"]
        alive = [r["metrics"] for r in done if r["metrics"].get("survived")]
        speeds = [
            v for v in (_num(m, "forward_speed_body_lengths_per_s") for m in alive) if v is not None
        ]
        rec = [recovery(m) for m in alive]
        out.append(
            {
                "level": ladder.level(row["value"]),
                "x": ladder.x(row["value"]),
                "value": row["value"],
                "runs": len(row["runs"]),
                "completed": len(done),
                "survived": len(alive),
                "speed": _median(speeds),
                "speed_p10": float(np.percentile(speeds, 10)) if speeds else None,
                "speed_p90": float(np.percentile(speeds, 90)) if speeds else None,
                "r_tri": _median([v for v in (_num(m, "r_tri") for m in alive) if v is not None]),
                "tcs": _median([v for v in (_num(m, "tcs_mean") for m in alive) if v is not None]),
                "cot": _median(
                    [v for v in (_num(m, "cost_of_transport") for m in alive) if v is not None]
                ),
                "heading_drift": _median(
                    [
                        v
                        for v in (_num(m, "heading_drift_deg_per_s") for m in alive)
                        if v is not None
                    ]
                ),
                "failures": dict(
                    sorted(
                        Counter(
                            str(r["metrics"].get("failure_kind") or r["status"])
                            for r in row["runs"]
                            if not (r["status"] == "completed" and r["metrics"].get("survived"))
                        ).items()
                    )
                ),
                "recovered": sum(v is not None for v in rec),
                "recovery_s": _median([v for v in rec if v is not None]),
            }
        )
    return out


def _f(v: float | None, spec: str) -> str:
    return "-" if v is None else format(v, spec)


def table(results: Mapping[str, Sequence[Mapping[str, Any]]]) -> str:
    lines = [
        "| condition | survived | speed [BL/s] (10-90 %) | R_tri | TCS | cost of transport "
        "| heading drift [deg/s] | recovery [s] (recovered) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for ladder in LADDERS:
        rows = results.get(ladder.name)
        if rows is None:
            continue
        for r in rows:
            speed = _f(r["speed"], ".3f")
            if r["speed"] is not None:
                speed += f" ({r['speed_p10']:.2f}-{r['speed_p90']:.2f})"
            rec = "-"
            if ladder.name == "push":
                rec = f"{_f(r['recovery_s'], '.1f')} ({r['recovered']}/{r['survived']})"
            failed = ", ".join(f"{n} {kind}" for kind, n in r["failures"].items())
            survived = f"{r['survived']}/{r['runs']}" + (f" ({failed})" if failed else "")
            lines.append(
                f"| {ladder.title}: {r['level']} | {survived} | {speed} | "
                f"{_f(r['r_tri'], '.3f')} | {_f(r['tcs'], '.2f')} | {_f(r['cot'], '.2f')} | "
                f"{_f(r['heading_drift'], '+.1f')} | {rec} |"
            )
    return "\n".join(lines) + "\n"


RUN_KEYS = (
    "survived",
    "failure_kind",
    "forward_speed_body_lengths_per_s",
    "r_tri",
    "tcs_mean",
    "cost_of_transport",
    "heading_drift_deg_per_s",
)


def run_record(r: Mapping[str, Any]) -> dict[str, Any]:
    """What figures/robustness.json keeps of one run (tests rerun some and compare)."""
    m = r["metrics"]
    return {
        "value": r["value"],
        "seed": r["seed"],
        "status": r["status"],
        **{k: m.get(k) for k in RUN_KEYS},
        "recovery_time_s": recovery(m),
    }


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=OUT, help="the ladders' sweep folders")
    parser.add_argument("--ladders", default=",".join(ladder.name for ladder in LADDERS))
    parser.add_argument("--readme", type=Path, default=ROOT / "README.md")
    args = parser.parse_args(argv)
    chosen = [ladder for ladder in LADDERS if ladder.name in args.ladders.split(",")]
    results = {}
    runs = {}
    for ladder in chosen:
        ladder_runs = run_ladder(ladder, args.out)
        runs[ladder.name] = [run_record(r) for r in ladder_runs]
        results[ladder.name] = aggregate(ladder, ladder_runs)
        print(f"{ladder.name}: {sum(r['runs'] for r in results[ladder.name])} runs", flush=True)
    if len(chosen) == len(LADDERS):
        text = args.readme.read_text()
        args.readme.write_text(replace_block(text, BLOCK, table(results)))
        out = ROOT / "figures" / "robustness.json"
        record = {"levels": results, "runs": runs}
        out.write_text(json.dumps(record, indent=1, sort_keys=True) + "\n")
        print(f"{args.readme}: robustness block written; {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
