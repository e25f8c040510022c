"""The tables bench.py prints: before and after side by side, median (min..max)."""

from __future__ import annotations

import statistics
import textwrap
from collections.abc import Callable, Sequence
from typing import Any

from profile_loop import PIECES

Cell = list[float]


def _values(items: Sequence[Any], get: Callable[[Any], float | None]) -> Cell:
    out = []
    for item in items:
        if item is None:
            continue
        try:
            value = get(item)
        except (KeyError, TypeError, ZeroDivisionError):
            continue
        if value is not None:
            out.append(float(value))
    return out


def _num(x: float, digits: int) -> str:
    if digits == 0:
        return f"{x:,.0f}".replace(",", " ")
    return f"{x:.{digits}f}"


def cell(values: Cell, digits: int = 0) -> str:
    if not values:
        return "n/a"
    med = statistics.median(values)
    if len(values) == 1:
        return _num(med, digits)
    return f"{_num(med, digits)} ({_num(min(values), digits)}..{_num(max(values), digits)})"


def _table(head: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return lines


class Report:
    """Builds the text and a JSON summary (label -> before/after medians) of one bench run."""

    def __init__(
        self,
        info: dict[str, Any],
        commits: dict[str, str],
        data: dict[str, dict[str, list[Any]]],
        precision: dict[str, Any] | None,
        duration_s: float,
    ) -> None:
        self.info, self.commits, self.data = info, commits, data
        self.precision, self.duration_s = precision, duration_s
        self.summary: dict[str, Any] = {}
        self.lines: list[str] = []

    def _pair(self, key: str, get: Callable[[Any], float | None]) -> dict[str, Cell]:
        return {label: _values(self.data[label].get(key, []), get) for label in ("before", "after")}

    def _row(
        self, name: str, key: str, get: Callable[[Any], float | None], digits: int, target: str = ""
    ) -> list[str]:
        pair = self._pair(key, get)
        self.summary[name.strip("*")] = {
            label: (
                {"median": statistics.median(v), "min": min(v), "max": max(v), "n": len(v)}
                if v
                else None
            )
            for label, v in pair.items()
        }
        return [name, cell(pair["before"], digits), cell(pair["after"], digits), target]

    # -- sections ---------------------------------------------------------------------------
    def header(self) -> None:
        i = self.info
        self.lines += [
            f"musclerun benchmark, {i['date']}: {i['cpu']}, {i['cores']} cores ({i['arch']}), "
            f"Python {i['python']}, mujoco {i['mujoco']}, numpy {i['numpy']}",
            f"before = {self.commits['before']}, after = {self.commits['after']}; "
            f"load average {i['load_average_before']:.2f} before the bench, "
            f"{i['load_average_after']:.2f} after; the whole bench took {i['bench_wall_s']:.0f} s",
            "cells: median (min..max) over the repetitions, before and after interleaved",
        ]

    def one_run(self) -> None:
        runs = [r for label in ("before", "after") for r in self.data[label].get("run", []) if r]
        if not runs:
            return
        r0 = runs[0]
        n = len(self.data["after"].get("run", []))
        dt, control_hz, log_hz = r0["timestep_s"], r0["control_hz"], r0["log_rate_hz"]
        physics_hz = r0["physics_hz"]
        self.lines += [
            "",
            f"## One run: hexapod_tripod, dt {dt * 1e3:g} ms, control {control_hz:g} Hz, "
            f"{self.duration_s:g} s simulated x {n} repetitions",
            "",
        ]
        R = "run"
        rows = [
            self._row(
                "raw mj_step, constant controls (standing) [steps/s]", R, lambda r: r["raw"], 0
            ),
            self._row(
                f"replay of the run's targets, control {control_hz:g} Hz (physics only) [steps/s]",
                R,
                lambda r: r["replay"],
                0,
            ),
            self._row("simulate, logging off [steps/s]", R, lambda r: r["off"]["steps_per_s"], 0),
            self._row(
                f"simulate, log {log_hz:g} Hz (default) [steps/s]",
                R,
                lambda r: r["default"]["steps_per_s"],
                0,
            ),
            self._row(
                "**simulate default / replay**",
                R,
                lambda r: r["default"]["steps_per_s"] / r["replay"],
                2,
                ">= 0.90",
            ),
            self._row(
                "simulate logging off / replay",
                R,
                lambda r: r["off"]["steps_per_s"] / r["replay"],
                2,
            ),
            self._row(
                "simulate default, Python step loop / replay",
                R,
                lambda r: r["default_python"]["steps_per_s"] / r["replay"],
                2,
            ),
            self._row(
                f"replay of the run's targets, control {physics_hz:g} Hz [steps/s]",
                R,
                lambda r: r["replay_physics"],
                0,
            ),
            self._row(
                f"simulate, control + log every physics step ({physics_hz:g} Hz) [steps/s]",
                R,
                lambda r: r["physics"]["steps_per_s"],
                0,
            ),
            self._row(
                "**simulate every physics step / its replay**",
                R,
                lambda r: r["physics"]["steps_per_s"] / r["replay_physics"],
                2,
                ">= 0.75",
            ),
            self._row(
                "simulate every physics step, Python step loop / its replay",
                R,
                lambda r: r["physics_python"]["steps_per_s"] / r["replay_physics"],
                2,
            ),
            self._row(
                "real-time factor, default log", R, lambda r: r["default"]["steps_per_s"] * dt, 0
            ),
            self._row(
                "log bytes per simulated s, default",
                R,
                lambda r: r["default"]["log_bytes"] / r["duration_s"],
                0,
            ),
            self._row(
                f"log bytes per simulated s, {physics_hz:g} Hz",
                R,
                lambda r: r["physics"]["log_bytes"] / r["duration_s"],
                0,
            ),
        ]
        self.lines += _table(["case", "before", "after", "target"], rows)

    def profile(self) -> None:
        pair = {
            label: [p for p in self.data[label].get("profile", []) if p]
            for label in ("before", "after")
        }
        if not any(pair.values()):
            return

        def scaled(p: dict[str, Any]) -> dict[str, float]:
            us = p["us_per_period"]
            rest = sum(us.values()) - us["physics"]
            factor = (p["plain_us_per_period"] - us["physics"]) / rest if rest > 0 else 1.0
            return {k: v if k == "physics" else v * factor for k, v in us.items()}

        self.lines += [
            "",
            "## Where the time goes per control period [us] (simulate, default log rate)",
            "",
            "cProfile of one whole simulate(); each function's own time goes to the first piece",
            "its call chain reaches (benchmarks/profile_loop.py), divided by the control periods.",
            "'scaled': the Python pieces scaled so that with physics as profiled they add up to",
            "the unprofiled wall time (cProfile slows Python calls, hardly C calls).",
            "",
        ]
        head = ["piece", "before cProfile", "before scaled", "after cProfile", "after scaled"]
        rows = []
        summary: dict[str, Any] = {}
        for name in (*PIECES, "sum", "unprofiled wall"):
            row = [name]
            for label in ("before", "after"):
                if name == "sum":
                    raw = [sum(p["us_per_period"].values()) for p in pair[label]]
                    sc = [sum(scaled(p).values()) for p in pair[label]]
                elif name == "unprofiled wall":
                    raw = [p["plain_us_per_period"] for p in pair[label]]
                    sc = raw
                else:
                    raw = [p["us_per_period"].get(name, 0.0) for p in pair[label]]
                    sc = [scaled(p).get(name, 0.0) for p in pair[label]]
                row += [cell(raw, 1), cell(sc, 1)]
                summary.setdefault(name, {})[label] = statistics.median(sc) if sc else None
            rows.append(row)
        self.summary["profile_us_per_control_period_scaled"] = summary
        self.lines += _table(head, rows)
        self.lines += [
            "",
            "pieces: physics = mj_step1/mj_step2/mj_step; controller = neuron.py; readouts =",
            "readouts.py (lengths, targets, foot forces, poses); sampler = building a sample;",
            "encoding = LogWriter.write/write_raw (records into buffers); writing = chunks,",
            "compression, file writes, close; scene = /tf and /scene; checks = NaN/warning",
            "checks; events = pushes and damage; loop = simulate()'s own lines; setup = opening",
            "the log, metadata, attachments (once per run); other = the rest.",
        ]

    def sweeps(self) -> None:
        keys = [k for k in self.data["after"] if k.startswith("sweep:")] + [
            k for k in self.data["before"] if k.startswith("sweep:")
        ]
        if not keys:
            return
        run0 = next(
            (
                s
                for label in ("after", "before")
                for k in keys
                for s in self.data[label].get(k, [])
                if s
            ),
            None,
        )
        runs = run0["runs"] if run0 else 16
        self.lines += [
            "",
            f"## Many runs: run_sweep of {runs} hexapod runs x {self.duration_s:g} s "
            "(experiments/study_hexapod_coupling.yaml; simulate, 100 Hz log, analysis) [runs/min]",
            "",
            "'fresh': the first sweep in a new process (starting the pool or the Dask",
            "cluster included, as a fresh `musclerun sweep` pays it); 'again': the second sweep of",
            "that process (Dask: on a cluster already running, warmed up by one sweep, given by",
            "its address). Physics-only rate of one core: the sweep's own runs, each run's",
            "logged targets replayed through mj_step (after the 1-worker sweep, in its process),",
            "60 s x runs / their summed replay time; the median over both trees' measurements",
            "(the same MuJoCo physics: one reference for both ratios, so that a noisy replay",
            "does not move a tree's ratio). The tripod run's replay is shown beside it.",
            "",
        ]

        def tripod_rate(label: str) -> list[float]:
            out = []
            for r in self.data[label].get("run", []):
                if r:
                    steps = r["duration_s"] / r["timestep_s"]
                    out.append(60.0 * r["replay"] / steps * self.duration_s / r["duration_s"])
            return out

        def sweep_rate(label: str) -> list[float]:
            return [
                60.0 * s["runs"] / s["physics_s"]
                for s in self.data[label].get(f"sweep:{SWEEPS[0][0]}", [])
                if s and s.get("physics_s")
            ]

        tripod = {label: tripod_rate(label) for label in ("before", "after")}
        rates = {label: sweep_rate(label) for label in ("before", "after")}
        if not any(rates.values()):  # measurements from before the sweep's own replay
            rates = tripod
        rows = [
            [
                "physics only, one core, the sweep's runs (replay) [runs/min]",
                cell(rates["before"]),
                cell(rates["after"]),
                "",
            ],
            [
                "physics only, one core, the tripod run (replay) [runs/min]",
                cell(tripod["before"]),
                cell(tripod["after"]),
                "",
            ],
        ]
        self.summary["physics_only_one_core_runs_per_min"] = {
            k: statistics.median(v) if v else None for k, v in rates.items()
        }
        self.summary["physics_only_one_core_tripod_runs_per_min"] = {
            k: statistics.median(v) if v else None for k, v in tripod.items()
        }
        # the replay in 2 processes at once (after tree only: the physics is the same)
        steps = [
            r["duration_s"] / r["timestep_s"]
            for label in ("before", "after")
            for r in self.data[label].get("run", [])
            if r
        ]
        together = [
            60.0 * sum(x["replay"] for x in pair) / steps[0]
            for pair in self.data["after"].get("replay_together", [])
            if pair and steps
        ]
        if together:  # the tripod run's replay: against the same replay on one core
            pooled = tripod["before"] + tripod["after"]
            one = statistics.median(pooled) if pooled else None
            rows.append(["physics only, 2 processes at once [runs/min]", "", cell(together), ""])
            ratio = [x / (2 * one) for x in together] if one else []
            name = "physics only, 2 processes at once / (2 x one core)"
            rows.append([f"**{name}**", "", cell(ratio, 2), ""])
            self.summary[name] = {
                "before": None,
                "after": statistics.median(ratio) if ratio else None,
            }
        for name, workers, _ in SWEEPS:
            key = f"sweep:{name}"
            for when, field in (("fresh", "first_s"), ("again", "second_s")):
                rows.append(
                    self._row(
                        f"{name}, {when} [runs/min]",
                        key,
                        lambda s, f=field: 60 * s["runs"] / s[f],
                        0,
                    )
                )

            for when, field in (("fresh", "first_s"), ("again", "second_s")):
                label_row = [f"**{name}, {when} / ({workers} x physics-only)**"]
                pooled = rates["before"] + rates["after"]
                for label in ("before", "after"):
                    phys = statistics.median(pooled) if pooled else None
                    vals = _values(
                        self.data[label].get(key, []),
                        lambda s, f=field, p=phys, n=workers: (
                            60 * s["runs"] / s[f] / (n * p) if p else None
                        ),
                    )
                    label_row.append(cell(vals, 2))
                    self.summary.setdefault(label_row[0].strip("*"), {})[label] = (
                        statistics.median(vals) if vals else None
                    )
                label_row.append(">= 0.80")
                rows.append(label_row)
        self.lines += _table(["case", "before", "after", "target"], rows)

    def commands(self) -> None:
        """The whole ``musclerun sweep`` command against the physics alone of its runs in two
        processes at once (after tree; measure.py ``command``)."""
        rows = []
        for name, _, _, workers, target in COMMAND_SWEEPS:
            items = [c for c in self.data["after"].get(f"command:{name}", []) if c]
            if not items:
                continue
            key = command_key(name, workers)
            rows.append(self._row(f"{name}, whole command [s]", f"command:{name}", _wall, 2))
            rows.append(
                self._row(f"{name}, of it run_sweep [s]", f"command:{name}", _sweep_wall, 1)
            )
            rows.append(self._row(f"**{key}**", f"command:{name}", _command_ratio, 2, target))
        if not rows:
            return
        self.lines += [
            "",
            "## Studies as a user runs them: the whole `musclerun sweep` command (after tree)",
            "",
            "A fresh `musclerun sweep` process (start-up, expansion and check of every run, the",
            "pool, the runs with their logs and analysis, summary.csv) of hexapod runs of",
            "experiments/study_hexapod_coupling.yaml (its coupling grid resized), against the",
            "physics alone of the same runs right after it: their logged targets replayed",
            "through mj_step in two processes started at once, half of the runs each (the",
            "mean of the two processes' replay time). run_sweep's own wall is the command's",
            "own report (0.1 s resolution); the rest is start-up, expansion and exit.",
            "",
        ]
        self.lines += _table(["case", "before", "after", "target"], rows)

    def budget(self) -> None:
        """Where a sweep run's CPU goes (after tree; measure.py ``budget``)."""
        items = [b for b in self.data["after"].get("budget", []) if b]
        if not items:
            return
        # means over the runs (the pieces of each run add up to its total); per repetition
        reps: list[dict[str, float]] = []
        for b in items:
            c = b["cpu_s"]
            n = len(c["total"])
            runs = [_budget_pieces({k: v[i] for k, v in c.items()}) for i in range(n)]
            reps.append({k: sum(r[k] for r in runs) / n * 1e3 for k in runs[0]})
        medians = {k: statistics.median(r[k] for r in reps) for k in reps[0]}
        ratio = [r["physics"] / r["total"] for r in reps]
        together = self.summary.get("physics only, 2 processes at once / (2 x one core)", {})
        scale = together.get("after") if together else None
        self.summary["sweep run CPU [ms]"] = medians
        self.summary["sweep run physics / total CPU"] = statistics.median(ratio)
        self.summary["sweep run ceiling, 2 workers"] = (
            statistics.median(ratio) * scale if scale else None
        )
        self.lines += [
            "",
            f"## Where a sweep run's CPU goes (after tree, the {items[0]['runs']} runs of the "
            "sweep above;",
            "process CPU of all threads, each call best of 3; mean over the runs) [ms per run]",
            "",
        ]
        rows = [[label, cell([r[key] for r in reps], 1)] for key, label in BUDGET_PIECES]
        rows.append(["physics / total", cell(ratio, 2)])
        self.lines += _table(["piece", "after"], rows)

    def start(self) -> None:
        keys = [k for k in self.data["after"] if k.startswith("start:")]
        if not keys:
            return
        targets = {
            "musclerun --help": "< 0.10",
            "musclerun analyze LOG --no-figures (60 s log)": "< 0.25",
        }
        self.lines += ["", "## Commands start: whole processes [s]", ""]
        rows = [
            self._row(
                k.removeprefix("start:"),
                k,
                lambda x: x,
                3,
                targets.get(k.removeprefix("start:"), ""),
            )
            for k in keys
        ]
        self.lines += _table(["command", "before", "after", "target"], rows)

    def compression(self) -> None:
        key = "compression"
        if not any(self.data[label].get(key) for label in ("before", "after")):
            return
        self.lines += [
            "",
            "## Log size: chunk compression (simulate at the default log rate)",
            "",
            "bytes per simulated s: of whole simulate() logs (all topics, /tf, metadata and",
            "attachments). Writer cost: the run's float64 samples (every topic but /tf)",
            "rewritten by LogWriter, close() included, best of 2, per logged sample (one",
            "message on each topic).",
            "",
        ]
        rows = []
        for name in ("none", "lz4", "zstd"):
            rows.append(
                self._row(
                    f"{name}: bytes per simulated s",
                    key,
                    lambda c, n=name: c[n]["bytes_per_sim_s"],
                    0,
                )
            )
            rows.append(
                self._row(
                    f"{name}: writer us per logged sample",
                    key,
                    lambda c, n=name: c[n]["writer_us_per_sample"],
                    2,
                )
            )
        rows.append(
            self._row(
                "zstd / lz4 bytes",
                key,
                lambda c: c["zstd"]["bytes_per_sim_s"] / c["lz4"]["bytes_per_sim_s"],
                3,
            )
        )
        rows.append(
            self._row(
                "zstd - lz4 bytes per simulated s",
                key,
                lambda c: c["zstd"]["bytes_per_sim_s"] - c["lz4"]["bytes_per_sim_s"],
                0,
            )
        )
        rows.append(
            self._row(
                "zstd - lz4 writer cost per simulated s [ms]",
                key,
                lambda c: (
                    (c["zstd"]["writer_us_per_sample"] - c["lz4"]["writer_us_per_sample"])
                    * c["samples"]
                    / self.duration_s
                    / 1e3
                ),
                2,
            )
        )
        for name in ("none", "lz4", "zstd"):
            row = [f"{name}: mcap's own reader (make_reader) reads every message"]
            for label in ("before", "after"):
                ok = [
                    c[name].get("mcap_reader_messages") is not None
                    and c[name]["mcap_reader_messages"] >= c[name].get("read_log_messages", 0)
                    for c in self.data[label].get(key, [])
                    if c and "mcap_reader_messages" in c.get(name, {})
                ]
                row.append(("yes" if all(ok) else "NO") if ok else "n/a")
            rows.append([*row, "yes"])
        self.lines += _table(["case", "before", "after", "target"], rows)

    def float32(self) -> None:
        p = self.precision
        if not p:
            self.lines += ["", "## float32 precision: n/a (the measurement failed)"]
            return
        self.lines += [
            "",
            f"## float32 instead of float64 (after tree, {p['duration_s']:.0f} s hexapod log at "
            "the default rate; musclerun logs float64)",
            "",
            "error of rounding each value to float32; 'of max' = max |error| / max |value| of",
            "the field",
            "",
        ]
        rows = []
        for name, f in p["fields"].items():
            rows.append(
                [
                    name,
                    f["unit"] or "-",
                    f"{f['max_abs']:.3g}",
                    f"{f['max_abs_error']:.2g}",
                    f"{f['max_error_rel_to_range']:.1e}",
                    f"{f['max_rel_error']:.1e}",
                ]
            )
        self.lines += _table(
            ["field", "unit", "max |value|", "max |error|", "of max", "max relative error"], rows
        )
        pay = p["payload_bytes"]
        dur = p["duration_s"]
        lines = []
        for comp in ("raw", "lz4", "zstd"):
            b64, b32 = pay["float64"][comp], pay["float32"][comp]
            est = (p["file_bytes"] - pay["float64"]["lz4"] + pay["float32"][comp]) / dur
            lines.append(
                f"- stream payloads, {comp}: float64 {_num(b64 / dur, 0)} B/sim s, float32 "
                f"{_num(b32 / dur, 0)} B/sim s ({b32 / b64:.2f}x); a float32 log with {comp} "
                f"chunks: about {_num(est, 0)} B/sim s against {_num(p['file_bytes'] / dur, 0)} "
                "today (lz4, float64)"
            )
        changed = p["metrics_changed"]
        worst = sorted(
            ((k, v) for k, v in changed.items() if "rel" in v), key=lambda kv: -kv[1]["rel"]
        )[:8]
        lines.append(
            f"- analysis metrics (analyze_log, figures off) on the float32-rounded log: "
            f"{len(changed)} of {p['metrics']} differ at all"
            + (
                "; largest relative changes: " + ", ".join(f"{k} {v['rel']:.1e}" for k, v in worst)
                if worst
                else ""
            )
        )
        self.lines += ["", *lines]
        self.summary["float32_metrics_changed"] = len(changed)

    def tanh(self) -> None:
        t = self.summary.get("tanh_numpy_vs_libm")
        if t:
            self.lines += [
                "",
                f"numpy's tanh and the C library's (the step loops') differ in {t['differ']} of "
                f"{t['values']} values in [-6, 6] (by at most {t['max_abs_difference']:.1e})",
            ]

    def text(self) -> str:
        self.lines = []
        self.header()
        self.one_run()
        self.profile()
        self.sweeps()
        self.commands()
        self.budget()
        self.start()
        self.compression()
        self.float32()
        self.tanh()
        return "\n".join(self.lines)


# (name, workers, dask) of the sweeps bench.py times
SWEEPS = (
    ("1 worker", 1, None),
    ("2 workers", 2, None),
    ("Dask local, 2 workers", 2, "local"),
)


# the whole `musclerun sweep` commands bench.py times (Report.commands):
# (name, runs, simulated s per run, workers, target of the ratio to the physics alone)
COMMAND_SWEEPS = (
    ("study sweep, 48 x 30 s", 48, 30.0, 2, ">= 0.90"),
    ("small sweep, 16 x 10 s", 16, 10.0, 2, ">= 0.70"),
)


def command_key(name: str, workers: int) -> str:
    """The summary key of a command sweep's ratio to the physics alone."""
    return f"musclerun sweep, {name}, {workers} workers / (physics alone, 2 processes at once)"


def _wall(c: dict[str, Any]) -> float:
    return float(c["command_s"])


def _sweep_wall(c: dict[str, Any]) -> float:
    return float(c["sweep_s"])


def _command_ratio(c: dict[str, Any]) -> float:
    return float(c["physics_2_processes_s"]) / float(c["command_s"])


# the pieces of a sweep run's CPU (Report.budget): (key, label)
BUDGET_PIECES = (
    ("physics", "physics (the run's targets replayed through mj_step)"),
    ("loop", "step loop beyond the physics (controller, readouts, checks)"),
    ("samples", "log: the samples (rows, chunks, lz4, writes, opening and closing)"),
    ("scene", "log: the /tf scene"),
    ("analysis", "analysis (metrics.json included)"),
    ("setup", "set-up and the run's files (model, config.yaml, run.json, sync)"),
    ("total", "the whole run (the sweep's worker function)"),
)


def _budget_pieces(c: dict[str, float]) -> dict[str, float]:
    """One run's pieces [s] from measure.py ``budget``'s process CPU of each call."""
    return {
        "physics": c["physics"],
        "loop": c["off"] - c["physics"],
        "samples": c["no_scene"] - c["off"],
        "scene": c["simulate"] - c["no_scene"],
        "analysis": c["analysis"],
        "setup": c["total"] - c["simulate"] - c["analysis"],
        "total": c["total"],
    }


# the README's Speed table (``<!-- results:speed -->``): (summary key, label, digits, target)
README_ROWS = (
    (
        "simulate default / replay",
        "`simulate`, default 100 Hz log / replay of the same motion",
        2,
        ">= 0.90",
    ),
    ("simulate logging off / replay", "`simulate`, logging off / the same replay", 2, ""),
    (
        "simulate default, Python step loop / replay",
        "`simulate`, default log, on the Python step loop (no compiler) / replay",
        2,
        "",
    ),
    (
        "simulate every physics step / its replay",
        "`simulate`, control and log every physics step / its replay",
        2,
        ">= 0.75",
    ),
    (
        "simulate every physics step, Python step loop / its replay",
        "the same on the Python step loop / its replay",
        2,
        "",
    ),
    (
        "1 worker, again / (1 x physics-only)",
        "sweep of 16 x 10 s hexapod runs, 1 worker / (physics-only rate of a core)",
        2,
        ">= 0.80",
    ),
    (
        "2 workers, again / (2 x physics-only)",
        "the same sweep, 2 workers / (2 x physics-only rate of a core)",
        2,
        ">= 0.80",
    ),
    (
        "Dask local, 2 workers, again / (2 x physics-only)",
        "the same sweep on a running Dask `local` cluster, 2 workers / (2 x physics-only)",
        2,
        ">= 0.80",
    ),
    (
        "Dask local, 2 workers, fresh / (2 x physics-only)",
        "the same with the cluster's start (`musclerun sweep --dask local`) / (2 x physics-only)",
        2,
        "",
    ),
    (
        "physics only, 2 processes at once / (2 x one core)",
        "physics only (the replay) in 2 processes at once / (2 x physics-only rate of a core)",
        2,
        "",
    ),
    *(
        (
            command_key(name, workers),
            f"`musclerun sweep` of {runs} x {duration_s:g} s hexapod runs, {workers} workers, "
            "the whole command / (the same runs' physics alone, 2 processes at once)",
            2,
            target,
        )
        for name, runs, duration_s, workers, target in COMMAND_SWEEPS
    ),
    ("musclerun --help", "`musclerun --help`, whole process [s]", 3, "< 0.10"),
    (
        "musclerun analyze LOG --no-figures (60 s log)",
        "`musclerun analyze LOG --no-figures`, 60 s log, whole process [s]",
        3,
        "< 0.25",
    ),
    ("log bytes per simulated s, default", "log bytes per simulated s (lz4, float64)", 0, ""),
)


def speed_block(bench: dict[str, Any]) -> str:
    """The README's Speed table from a bench JSON (``make bench``: figures/bench.json)."""
    m, trees, summary = bench["machine"], bench["trees"], bench["summary"]

    def median(value: Any) -> float | None:
        if isinstance(value, dict):
            return value.get("median")
        return value

    intro = (
        f"Measured {m['date']} by `make bench` on this {m['cores']}-core {m['arch']} machine "
        f"({m['cpu']}, Python {m['python']}, mujoco {m['mujoco']}, numpy {m['numpy']}); "
        f"before = `{trees['before']}`, after = `{trees['after']}`; medians of fresh processes:"
    )
    lines = [
        *textwrap.wrap(intro, 88, break_on_hyphens=False),
        "",
        "| case | before | after | target |",
        "|---|---|---|---|",
    ]
    for key, label, digits, target in README_ROWS:
        pair = summary.get(key, {})
        cells = []
        for side in ("before", "after"):
            v = median(pair.get(side)) if pair else None
            cells.append("n/a" if v is None else _num(v, digits))
        lines.append(f"| {label} | {cells[0]} | {cells[1]} | {target} |")
    pieces = summary.get("profile_us_per_control_period_scaled", {})
    if pieces:
        lines += [
            "",
            "Where the time of a default run goes, per control period of 5 physics steps [us]",
            "(cProfile of one `simulate`, each piece scaled so that they add up to the",
            "unprofiled wall time; `benchmarks/profile_loop.py` says which code is which piece):",
            "",
            "| piece | before | after |",
            "|---|---|---|",
        ]
        for name in (*PIECES, "unprofiled wall"):
            pair = pieces.get(name, {})
            if name in ("events", "other") or not pair:
                continue
            cells = [
                "n/a" if pair.get(k) is None else f"{round(pair[k], 1) + 0.0:.1f}"  # no "-0.0"
                for k in ("before", "after")
            ]
            lines.append(f"| {name} | {cells[0]} | {cells[1]} |")
    cpu = summary.get("sweep run CPU [ms]")
    if cpu:
        ratio = summary.get("sweep run physics / total CPU")
        ceiling = summary.get("sweep run ceiling, 2 workers")
        lines += [
            "",
            "Where a sweep run's CPU goes (after; process CPU of all threads, each call best of 3,",
            "mean over the sweep's 10 s runs; the pieces add up to the whole run) [ms per run]:",
            "",
            "| piece | ms |",
            "|---|---|",
        ]
        lines += [f"| {label} | {cpu[key]:.1f} |" for key, label in BUDGET_PIECES]
        text = (
            f"Physics is {ratio:.2f} of a run's CPU (all its threads): what N workers on N "
            "cores can reach at most, times what N processes of physics alone reach"
        )
        if ceiling is not None:
            text += f" (two workers: {ceiling:.2f} with the 2-process physics row)"
        text += (
            ". One worker can exceed it: its log's writer thread and the log's sync run on "
            "the other core."
        )
        lines += ["", *textwrap.wrap(text, 88)]
    comp = [
        (
            name,
            summary.get(f"{name}: bytes per simulated s", {}).get("after"),
            summary.get(f"{name}: writer us per logged sample", {}).get("after"),
        )
        for name in ("none", "lz4", "zstd")
    ]
    if all(b and w for _, b, w in comp):
        lines += [
            "",
            *textwrap.wrap(
                "Chunk compression (after): "
                + "; ".join(
                    f"{name} {_num(b['median'], 0)} bytes per simulated s, "
                    f"{w['median']:.1f} us per logged sample"
                    for name, b, w in comp
                )
                + ".",
                88,
            ),
        ]
    f32 = bench.get("float32")
    if f32:
        worst = max(f["max_rel_error"] for f in f32["fields"].values())
        changed = len(f32["metrics_changed"])
        text = (
            f"float32 instead of float64: the largest relative error of any logged field would "
            f"be {worst:.1e}, and {changed} of {f32['metrics']} analysis metrics would change."
        )
        lines += ["", *textwrap.wrap(text, 88)]
    tanh = summary.get("tanh_numpy_vs_libm")
    if tanh:
        text = (
            f"numpy's `tanh` and the C library's (which both step loops call) differ in "
            f"{tanh['differ']} of {tanh['values']} values in [-6, 6], by one rounding step "
            f"(at most {tanh['max_abs_difference']:.1e}): numpy's is an approximation of its "
            "own (SIMD code)."
        )
        lines += ["", *textwrap.wrap(text, 88)]
    return "\n".join(lines) + "\n"
