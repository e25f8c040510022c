"""Where the time of a ``simulate`` goes: cProfile totals attributed to the step loop's pieces.

Each function's own time (cProfile ``tottime``) goes to the first piece its call chain
reaches (the function itself, else its callers, split by the time each caller spent in
it): numpy called from ``Body.foot_forces`` counts as a readout, ``lz4`` called from the
chunk writer as writing. The compiled step loop (musclerun.steploop) is one piece: its
physics, neuron step, readouts and sample copies; the chunks a log's worker thread writes
are not in the profile (cProfile sees the main thread). Divided by the control periods
of the run this gives microseconds per control period. cProfile slows Python calls down
(C calls such as ``mj_step`` much less), so the pieces' sum exceeds the unprofiled wall
time: bench.py also prints them scaled so that, physics kept as profiled, they add up to the
unprofiled wall time.
"""

from __future__ import annotations

import cProfile
import pstats
from typing import Any

PIECES = (
    "physics",
    "compiled loop",
    "controller",
    "readouts",
    "sampler",
    "encoding",
    "writing",
    "scene",
    "checks",
    "events",
    "loop",
    "setup",
    "other",
)

Key = tuple[str, int, str]


def piece(key: Key) -> str | None:
    """The piece a function is, or None when it takes its callers' piece."""
    file, _, name = key
    module = file.replace("\\", "/").rsplit("/", 1)[-1]
    if file == "~":  # a C function
        if "_steploop" in name:  # musclerun.steploop's compiled periods: physics and the rest
            return "compiled loop"
        return "physics" if "mujoco" in name and "mj_step" in name else None
    if "/musclerun/" not in file.replace("\\", "/"):
        return None
    if "/musclerun/config/" in file.replace("\\", "/"):  # the experiment schema and loading
        return "setup"
    if module == "simulate.py":
        if name == "simulate":
            return "loop"
        if name in ("_instability", "_capture_mujoco_warnings"):  # the former: 7e477d0
            return "checks"
        if name in ("_open_log", "stream_specs"):
            return "setup"
        if name in ("capture", "write"):  # the sampler of 7e477d0 (simulate._Sampler)
            return "sampler"
        return None
    if module in ("body.py", "readouts.py"):
        return "checks" if name in ("warning_count", "warnings") else "readouts"
    if module == "neuron.py":
        return "controller"
    if module == "streams.py":
        return "setup" if name in ("stream_specs", "topics", "part_names") else "sampler"
    if "/musclerun/record/" in file.replace("\\", "/"):  # the log package
        if name in (
            "_end_chunk",
            "_write_chunk",
            "_drain",
            "submit",
            "end_chunk",
            "flush",
            "close",
            "_summary_and_footer",
            "_emit",
            "group",
        ):
            return "writing"
        if name in ("__init__", "add_metadata", "add_attachment", "_register_schema"):
            return "setup"
        return "encoding"
    if module == "scene.py":
        return "scene"
    if module == "events.py":
        return "events"
    if module == "steploop.py":
        return "checks" if name == "instability" else "loop"
    if module in ("provenance.py", "expand.py", "world.py"):
        return "setup"
    return None


def attribute(prof: cProfile.Profile) -> dict[str, float]:
    """Seconds of own time per piece."""
    stats: dict[Key, Any] = pstats.Stats(prof).stats  # type: ignore[attr-defined]
    memo: dict[Key, dict[str, float]] = {}

    def share(key: Key, depth: int = 0) -> dict[str, float]:
        if key in memo:
            return memo[key]
        own = piece(key)
        if own is not None:
            result = {own: 1.0}
        else:
            callers = stats[key][4] if key in stats else {}
            total = sum(edge[3] for edge in callers.values())  # time spent in key per caller
            if not callers or total <= 0 or depth > 60:
                result = {"other": 1.0}
            else:
                memo[key] = {"other": 1.0}  # a recursion ends here
                result = {}
                for caller, edge in callers.items():
                    for name, part in share(caller, depth + 1).items():
                        result[name] = result.get(name, 0.0) + part * edge[3] / total
        memo[key] = result
        return result

    seconds = dict.fromkeys(PIECES, 0.0)
    for key, (_, _, tottime, _, _) in stats.items():
        for name, part in share(key).items():
            seconds[name] += tottime * part
    return seconds
