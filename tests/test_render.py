"""Rendering a log to video (musclerun.render), read back with imageio.

Needs an offscreen OpenGL backend (EGL or OSMesa; CI installs Debian's libosmesa6). The
rendering tests are skipped, with the reason, only when no backend works.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest
from PIL import Image

import musclerun.render as render
from musclerun.config import load_experiment
from musclerun.expand import resolve
from musclerun.render import GLBackendError, RenderError, frame_indices, render_log
from musclerun.simulate import simulate

ROOT = Path(__file__).resolve().parents[1]
HEXAPOD = ROOT / "experiments" / "hexapod_tripod.yaml"
DURATION_S = 2.0


@pytest.fixture(scope="module")
def gl_backend() -> str:
    try:
        return render.ensure_gl_backend()
    except GLBackendError as err:
        pytest.skip(f"no offscreen OpenGL: {err}")


@pytest.fixture(scope="module")
def hexapod_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("render") / "h.mcap"
    simulate(resolve(load_experiment(HEXAPOD, [f"duration_s={DURATION_S}"]), HEXAPOD), path)
    return path


def _frames(path: Path) -> np.ndarray:
    return np.asarray(iio.imread(path, index=None, plugin="FFMPEG"))


def _orange(frame: np.ndarray) -> np.ndarray:
    """Pixels of the torso's colour (rgba 0.8 0.6 0.3, lit): red well above blue."""
    rgb = frame.astype(int)
    return (rgb[..., 0] - rgb[..., 2] > 60) & (rgb[..., 0] > 120)


def test_frame_indices_hold_the_previous_sample() -> None:
    t = np.arange(300) / 100.0  # 3 s at 100 Hz: 0 .. 2.99
    times, idx = frame_indices(t, 30.0)
    assert len(times) == 90
    np.testing.assert_array_equal(idx, np.floor(np.arange(90) * 100 / 30 + 1e-6).astype(int))
    assert np.all(t[idx] <= times + 1e-12) and np.all(times - t[idx] < 0.01)
    times, idx = frame_indices(t, 10.0, start_s=0.995, end_s=2.0)
    assert times[0] == 0.995 and idx[0] == 99 and len(times) == 11  # 0.995 .. 1.995
    with pytest.raises(RenderError, match="after"):
        frame_indices(t, 10.0, start_s=2.0, end_s=1.0)
    with pytest.raises(RenderError, match="no samples"):
        frame_indices(t, 10.0, start_s=5.0)


def test_render_shows_the_robot_walking(hexapod_log: Path, gl_backend: str, tmp_path: Path) -> None:
    fractions: list[float] = []
    res = render_log(
        hexapod_log,
        tmp_path / "walk.mp4",
        fps=30,
        size=(320, 240),
        gif=True,
        progress=fractions.append,
    )
    frames = _frames(res.path)
    assert abs(len(frames) - DURATION_S * 30) <= 1 and res.frames == len(frames)
    assert res.seconds == pytest.approx(res.frames / 30)
    assert frames.shape[1:] == (240, 320, 3)
    assert fractions[-1] == 1.0 and len(fractions) > 10
    assert res.backend == gl_backend
    # the robot moves: later frames differ from the first
    first, last = frames[0].astype(float), frames[-1].astype(float)
    assert np.mean(np.abs(last - first)) > 2.0
    assert np.mean(np.any(np.abs(frames[len(frames) // 2] - first) > 30, axis=-1)) > 0.01
    # the first frame shows the torso near the centre, not only floor and sky
    h, w = first.shape[:2]
    centre = _orange(frames[0][h // 4 : 3 * h // 4, w // 4 : 3 * w // 4])
    assert centre.mean() > 0.05
    assert _orange(frames[0][: h // 8]).mean() < 0.001  # the far floor and the sky
    floor = frames[0][-h // 8 :].reshape(-1, 3).astype(int)  # the near floor: blue-grey
    assert np.median(floor[:, 2] - floor[:, 0]) > 5
    # the framed camera: the robot fills the frame (the model's own camera left ~4.5 % torso)
    assert _orange(frames[0]).mean() > 0.07
    # the far floor below the time overlay: no sky, no dark specks of false shadow
    far = frames[:, h // 8 : h // 4].astype(int).sum(axis=-1)
    assert np.mean(far < 150) < 0.001
    # the simulated time is stamped top left: it changes from frame to frame
    corner = frames[:, : h // 10, : w // 3].astype(int)
    assert np.mean(np.abs(corner[0] - corner[-1]) > 60) > 0.002
    # the GIF: at most 10 s, 10 frames/s, half the size
    assert res.gif_path == res.path.with_suffix(".gif")
    with Image.open(res.gif_path) as gif:
        assert gif.size == (160, 120)
        assert gif.n_frames == len(range(0, res.frames, 3))
        gif.seek(0)
        assert _orange(np.asarray(gif.convert("RGB"))).mean() > 0.01


def test_render_span_and_camera(hexapod_log: Path, gl_backend: str, tmp_path: Path) -> None:
    res = render_log(
        hexapod_log, tmp_path / "side.mp4", fps=10, size=(160, 120), start_s=1, end_s=1.5,
        camera="side",
    )  # fmt: skip
    frames = _frames(res.path)
    assert len(frames) == res.frames == 6  # 1.0, 1.1, .. 1.5 s
    assert frames.shape[1:] == (120, 160, 3) and res.gif_path is None
    assert _orange(frames[0]).mean() > 0.02


def test_render_argument_errors(hexapod_log: Path, gl_backend: str, tmp_path: Path) -> None:
    with pytest.raises(RenderError, match="even"):
        render_log(hexapod_log, tmp_path / "a.mp4", size=(321, 240))
    with pytest.raises(RenderError, match=r"\.mp4"):
        render_log(hexapod_log, tmp_path / "a.avi")
    with pytest.raises(RenderError, match="cameras: track, side"):
        render_log(hexapod_log, tmp_path / "a.mp4", camera="nope", size=(16, 16))
    with pytest.raises(RenderError, match="after"):
        render_log(hexapod_log, tmp_path / "a.mp4", start_s=2, end_s=1, size=(16, 16))
    with pytest.raises(render.LogFormatError, match="no such file"):
        render_log(tmp_path / "missing.mcap", tmp_path / "a.mp4")


def test_no_backend_names_the_package(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("MUJOCO_GL", raising=False)
    monkeypatch.setattr(render.backend, "GL_CANDIDATES", ("no_such_backend",))
    with pytest.raises(GLBackendError, match="libosmesa6"):
        render.ensure_gl_backend()
    assert "MUJOCO_GL" not in os.environ


def test_fresh_process_picks_the_backend_itself(
    hexapod_log: Path, gl_backend: str, tmp_path: Path
) -> None:
    """The CLI case: nothing imported mujoco yet, MUJOCO_GL unset; rendering stays in-process."""
    script = (
        "import sys; from musclerun.render import render_log, mujoco_backend; "
        f"r = render_log({str(hexapod_log)!r}, {str(tmp_path / 'f.mp4')!r}, fps=5, "
        "size=(64, 48), end_s=1); print(r.frames, r.backend, mujoco_backend())"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    proc = subprocess.run(
        [sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == 0, proc.stderr
    frames, backend, imported = proc.stdout.split()
    assert frames == "6" and backend in render.GL_CANDIDATES and imported == backend


def test_backend_fallback_order(monkeypatch: pytest.MonkeyPatch, gl_backend: str) -> None:
    """A candidate that fails is passed over; the first that works is set in MUJOCO_GL."""
    monkeypatch.delenv("MUJOCO_GL", raising=False)
    monkeypatch.setattr(render.backend, "GL_CANDIDATES", ("no_such_backend", gl_backend))
    assert render.ensure_gl_backend() == gl_backend
    assert os.environ["MUJOCO_GL"] == gl_backend


def test_time_overlay_stamps_the_time_and_the_force_key() -> None:
    overlay = render.Overlay(480, ("0 N", "20 N"))
    blank = np.full((480, 640, 3), 100, dtype=np.uint8)
    a = overlay.draw(blank.copy(), 1.0)
    b = overlay.draw(blank.copy(), 2.5)
    changed = np.any(a != b, axis=-1)
    assert changed.any() and not changed[60:420].any()  # only the time text differs
    assert np.any(a[:40, :200] == 255) and np.all(a[200:300, 200:400] == 100)
    key = a[-40:, :250].reshape(-1, 3).astype(int)
    assert np.any((key[:, 0] > 200) & (key[:, 1] < 60))  # the red end of the force key
    tiny = render.Overlay(16, None).draw(np.zeros((16, 16, 3), dtype=np.uint8), 12.34)
    assert tiny.shape == (16, 16, 3)  # clipped to a small frame


def test_force_reference_is_a_round_number() -> None:
    assert [render.nice_ceil(v) for v in (0.0, 0.7, 13.0, 20.0, 23.0, 41.0)] == [
        1.0, 0.8, 15.0, 20.0, 25.0, 50.0,
    ]  # fmt: skip


def _without_gl_env() -> dict[str, str]:
    """The environment of a machine without offscreen OpenGL: no backend to try."""
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    env[render.GL_BACKENDS_ENV] = ""
    return env


def test_no_gl_backend_is_reported_not_raised_when_asked() -> None:
    script = (
        "import musclerun.render as r; print(r.available_gl_backend()); "
        "print(r.gl_candidates()); print(r.no_gl_line('musclerun render x.mcap'))"
    )
    proc = subprocess.run(
        [sys.executable, "-c", script], env=_without_gl_env(), capture_output=True, text=True,
        timeout=120,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    backend, candidates, line = proc.stdout.splitlines()
    assert backend == "None" and candidates == "()"
    assert "libosmesa6" in line and line.endswith("run: musclerun render x.mcap")
    env = _without_gl_env()
    env[render.GL_BACKENDS_ENV] = "no_such_backend, osmesa"
    proc = subprocess.run(
        [sys.executable, "-c", "import musclerun.render as r; print(r.gl_candidates())"],
        env=env, capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert proc.stdout.strip() == "('no_such_backend', 'osmesa')"


def test_render_if_available_without_gl_exits_0_with_one_line(
    hexapod_log: Path, tmp_path: Path
) -> None:
    """``make reproduce-figure`` on a machine without EGL and OSMesa: no video, one line."""
    video = tmp_path / "v.mp4"
    args = ["render", str(hexapod_log), "-o", str(video), "--gif", "--if-available"]
    proc = subprocess.run(
        [sys.executable, "-m", "musclerun.cli", *args], env=_without_gl_env(),
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.strip().splitlines()
    assert len(lines) == 1 and "libosmesa6" in lines[0] and "--if-available" not in lines[0]
    assert not video.exists()
    proc = subprocess.run(
        [sys.executable, "-m", "musclerun.cli", *args[:-1]], env=_without_gl_env(),
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert proc.returncode == 2 and "libosmesa6" in proc.stderr  # without the flag: an error
