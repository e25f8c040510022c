"""musclerun benchmark: the speed targets (README, Speed), before and after, in one run.

Run with ``make bench`` (or ``python benchmarks/bench.py [--reps N] [--json PATH]``).

"before" is the code at commit 7e477d0 (``git archive`` into a temporary folder), "after"
this working tree. Every measurement is a fresh process (benchmarks/measure.py) with
``PYTHONPATH`` set to the tree, and the two trees alternate (before, after, before, after,
...) on the same machine, so that drifts in load hit both alike. Each cell is the median
of the repetitions with min..max; ratios are taken per repetition, then the median.
Whatever a tree cannot do is "n/a". The whole ``musclerun sweep`` commands (report.py's
COMMAND_SWEEPS, against the physics alone of their runs) run on the after tree. Prints
Markdown tables and writes the raw numbers as JSON (``--json``, ``make bench``:
out/bench.json).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

from report import COMMAND_SWEEPS, SWEEPS, Report, speed_block  # noqa: E402
from trees import (  # noqa: E402
    BASE_COMMIT,
    Tree,
    checkout_base,
    measure,
    measure_together,
    process_seconds,
    remove,
    working_tree,
)


def machine() -> dict[str, Any]:
    import mujoco
    import numpy

    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {
        "date": time.strftime("%Y-%m-%d %H:%M"),
        "cpu": cpu,
        "cores": os.cpu_count(),
        "arch": platform.machine(),
        "python": platform.python_version(),
        "mujoco": mujoco.__version__,
        "numpy": numpy.__version__,
        "load_average_before": os.getloadavg()[0],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reps", type=int, default=5, help="repetitions of the one-run cases")
    parser.add_argument("--profile-reps", type=int, default=3)
    parser.add_argument("--sweep-reps", type=int, default=2)
    parser.add_argument("--start-reps", type=int, default=10, help="processes per start-up case")
    parser.add_argument("--duration", type=float, default=10.0, help="simulated s per run")
    parser.add_argument("--base", default=BASE_COMMIT, help="the 'before' commit")
    parser.add_argument("--json", type=Path, default=None, help="also write the results here")
    parser.add_argument("--no-sweep", action="store_true", help="skip the sweeps")
    parser.add_argument(
        "--readme",
        action="store_true",
        help="also write figures/bench.json and the README's Speed table from it",
    )
    args = parser.parse_args()
    t_start = time.perf_counter()
    info = machine()
    before, after = checkout_base(args.base), working_tree()
    trees = [before, after]
    data: dict[str, dict[str, list[Any]]] = {t.label: {} for t in trees}

    def add(tree: Tree, key: str, value: Any) -> None:
        data[tree.label].setdefault(key, []).append(value)

    def step(text: str) -> None:
        print(f"[{time.perf_counter() - t_start:5.0f} s] {text}", file=sys.stderr, flush=True)

    dur = ["--duration", f"{args.duration:g}"]
    tmp = Path(tempfile.mkdtemp(prefix="musclerun-bench-"))
    try:
        logs = {t.label: tmp / f"{t.label}-60s.mcap" for t in trees}
        for t in trees:
            where = measure(t, "where")
            step(f"{t.label} ({t.commit}) imports {where and where['musclerun']}")
            measure(t, "log", "--log", str(logs[t.label]), "--duration", "60")
        analyze_out = str(tmp / "analysis")
        start_cases: dict[str, Callable[[Tree], list[str]]] = {
            "python -c pass": lambda t: [sys.executable, "-c", "pass"],
            "musclerun --help": lambda t: t.command("--help"),
            "musclerun analyze LOG --no-figures (60 s log)": lambda t: t.command(
                "analyze", str(logs[t.label]), "-o", analyze_out, "--no-figures"
            ),
        }
        for rep in range(args.reps):
            step(f"one-run cases, repetition {rep + 1}/{args.reps}")
            for t in trees:  # interleaved: before, after, before, after ...
                add(t, "run", measure(t, "run", *dur))
                if rep < args.profile_reps:
                    add(t, "profile", measure(t, "profile", *dur))
                if rep < 2:
                    add(t, "compression", measure(t, "compression", *dur, "--reps", "2"))
                for name, cmd in start_cases.items():
                    for _ in range(max(1, round(args.start_reps / args.reps))):
                        add(t, f"start:{name}", process_seconds(t, cmd(t)))
        if not args.no_sweep:
            for rep in range(args.sweep_reps):
                step(f"physics only on 2 cores at once, repetition {rep + 1}/{args.sweep_reps}")
                start_at = f"{time.time() + 8:.3f}"  # after both have simulated their run
                together = measure_together(after, 2, "replay", *dur, "--start-at", start_at)
                add(after, "replay_together", together)
                step(f"sweeps, repetition {rep + 1}/{args.sweep_reps}")
                for t in trees:
                    for name, workers, dask in SWEEPS:
                        extra = ["--workers", str(workers)] + (["--dask", dask] if dask else [])
                        add(t, f"sweep:{name}", measure(t, "sweep", *dur, *extra))
                for name, runs, duration_s, workers, _ in COMMAND_SWEEPS:
                    step(f"{name}: the whole musclerun sweep command, then its physics alone")
                    study = ["--runs", str(runs), "--duration", f"{duration_s:g}"]
                    result = measure(
                        after, "command", *study, "--workers", str(workers), timeout=1200
                    )
                    add(after, f"command:{name}", result)
            step("where a sweep run's CPU goes (after tree)")
            add(after, "budget", measure(after, "budget", *dur))
        step("float32 precision (the after tree's 60 s log); numpy's tanh against libm's")
        precision = measure(after, "precision", "--log", str(logs["after"]))
        tanh = measure(after, "tanh")
    finally:
        remove(before)
        shutil.rmtree(tmp, ignore_errors=True)
    info["load_average_after"] = os.getloadavg()[0]
    info["bench_wall_s"] = time.perf_counter() - t_start
    report = Report(info, {t.label: t.commit for t in trees}, data, precision, args.duration)
    report.summary["tanh_numpy_vs_libm"] = tanh
    print(report.text())
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        out = {
            "machine": info,
            "trees": {t.label: {"commit": t.commit, "root": str(t.root)} for t in trees},
            "simulated_s_per_run": args.duration,
            "summary": report.summary,
            "raw": data,
            "float32": precision,
        }
        args.json.write_text(json.dumps(out, indent=2))
        print(f"\nwrote {args.json}")
    if args.readme:
        write_readme(info, {t.label: t.commit for t in trees}, report, args.duration, precision)


def write_readme(
    info: dict[str, Any],
    commits: dict[str, str],
    report: Report,
    duration_s: float,
    precision: dict[str, Any] | None,
) -> None:
    """figures/bench.json (the measurement, no paths) and the README block drawn from it."""
    root = Path(__file__).resolve().parents[1]
    sys.path.insert(0, str(root / "studies"))
    from results import replace_block

    record = {
        "machine": info,
        "trees": commits,
        "simulated_s_per_run": duration_s,
        "summary": report.summary,
        "float32": precision,
    }
    path = root / "figures" / "bench.json"
    path.write_text(json.dumps(record, indent=2) + "\n")
    readme = root / "README.md"
    readme.write_text(replace_block(readme.read_text(), "speed", speed_block(record)))
    print(f"wrote {path} and the README's Speed table")


if __name__ == "__main__":
    main()
