"""Crash loss is bounded: what a killed run leaves is exact, and misses at most one flush."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from test_simulate import _long_run_writing

from musclerun.provenance import load_run
from musclerun.record import LogRecoveryWarning, read_log
from musclerun.simulate import simulate

ROOT = Path(__file__).resolve().parents[1]
SINGLE_JOINT = ROOT / "experiments" / "single_joint.yaml"
FLUSH_S = 0.5
KILL_AT_S = 7.3
SETS = ["duration_s=30", f"log.flush_interval_s={FLUSH_S}"]


def _killed_run(tmp_path: Path, pause_s: float) -> tuple[Any, float]:
    """A run SIGKILLed ``pause_s`` (wall) after its first progress report at or past
    KILL_AT_S simulated seconds; the recovered log and that simulated time."""
    killed, stamp = tmp_path / f"killed{pause_s}.mcap", tmp_path / f"t{pause_s}"
    script = textwrap.dedent(
        f"""
        import os, signal, time
        from musclerun.provenance import load_run
        from musclerun.simulate import simulate

        def progress(t):
            if t >= {KILL_AT_S}:
                with open({str(stamp)!r}, "w") as f:
                    f.write(repr(t))
                time.sleep({pause_s})
                os.kill(os.getpid(), signal.SIGKILL)

        simulate(load_run({str(SINGLE_JOINT)!r}, {SETS!r}), {str(killed)!r}, progress=progress)
        """
    )
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, timeout=120)
    assert proc.returncode == -signal.SIGKILL, proc.stderr.decode()
    with pytest.warns(LogRecoveryWarning):
        recovered = read_log(killed)
    assert not recovered.complete
    return recovered, float(stamp.read_text())


@pytest.mark.parametrize(("pause_s", "flushes"), [(0.0, 2), (0.2, 1)])
def test_sigkill_loses_at_most_one_flush_interval(
    tmp_path: Path, pause_s: float, flushes: int
) -> None:
    """SIGKILL at a known simulated time, just after a chunk's end (the first progress
    report at or past KILL_AT_S comes one period after the chunk that ends at 7.5 s): the
    recovered log reaches back to within
    ``flush_interval_s`` of it once the log's writer thread has written what it holds
    (within milliseconds: given 0.2 s here); killed at once, the chunk that ended then and
    the one before may still be in the thread, and everything earlier is in the file.
    Every recovered value equals a clean run's."""
    recovered, t_kill = _killed_run(tmp_path, pause_s)
    clean = tmp_path / "clean.mcap"
    simulate(load_run(SINGLE_JOINT, SETS + [f"duration_s={t_kill + 1.0}"]), clean)
    reference = read_log(clean)
    for topic in ("/neurons", "/muscles", "/joints"):
        got, want = recovered.stream(topic), reference.stream(topic)
        n = len(got.time_s)
        assert got.time_s[-1] >= t_kill - flushes * FLUSH_S - 0.01, f"{topic}: lost too much"
        np.testing.assert_array_equal(got.time_s, want.time_s[:n])
        for name, values in got.fields.items():
            np.testing.assert_array_equal(values, want.fields[name][:n], err_msg=f"{topic}.{name}")


@pytest.mark.parametrize("count", [1, 2, 3])
def test_a_killed_log_of_a_few_messages_recovers(tmp_path: Path, count: int) -> None:
    """Each flushed chunk reaches the file at once: even 1-3 messages survive a SIGKILL."""
    path = tmp_path / "few.mcap"
    script = textwrap.dedent(
        f"""
        import os, signal
        import numpy as np
        from musclerun.record import LogWriter, StreamSpec
        spec = StreamSpec("/s", "musclerun/msg/S", (("a", 3),))
        w = LogWriter({str(path)!r}, [spec], flush_interval_messages=1)
        for k in range({count}):
            w.write("/s", k * 1000, [np.full(3, k + 0.5)])
        os.kill(os.getpid(), signal.SIGKILL)
        """
    )
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, timeout=60)
    assert proc.returncode == -signal.SIGKILL, proc.stderr.decode()
    with pytest.warns(LogRecoveryWarning):
        log = read_log(path)
    stream = log.stream("/s")
    np.testing.assert_array_equal(stream.time_s, np.arange(count) * 1e-6)
    np.testing.assert_array_equal(
        stream.fields["a"], np.repeat(np.arange(count) + 0.5, 3).reshape(-1, 3)
    )


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_an_interrupted_simulate_exits_130_with_a_finished_log(tmp_path: Path, sig) -> None:
    out = tmp_path / "run.mcap"
    proc = _long_run_writing(out, SINGLE_JOINT, 20_000)
    os.kill(proc.pid, sig)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr and "interrupted" in stdout
    log = read_log(out)
    assert log.complete and log.metadata["musclerun.run"]["status"] == "interrupted"
