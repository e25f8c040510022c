"""The per-process caches that keep a sweep's per-run overhead low change no output."""

from __future__ import annotations

import math
import random
import string
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest
import yaml

from musclerun import model_file as body_module
from musclerun.config import dump_yaml, load_experiment
from musclerun.model_file import load_model

ROOT = Path(__file__).resolve().parents[1]
HEXAPOD = ROOT / "models" / "hexapod.xml"

ALPHABET = string.printable + "äöüßβγ∑→😀\u00a0\u2028\u0085\ufeff\x00\x07\x7f\u200b"
ALPHABET += "'\"#:-?{}[],&*!|>%@`"


def _random_text(rng: random.Random) -> str:
    n = rng.randint(0, 40) if rng.random() < 0.6 else rng.randint(40, 200)
    text = "".join(rng.choice(ALPHABET) for _ in range(n))
    if rng.random() < 0.3:
        text = " ".join(text.split())
    if rng.random() < 0.2:
        text = f"{text}\n{text}"
    return text


def _random_value(rng: random.Random, depth: int = 0) -> object:
    r = rng.random()
    if depth < 3 and r < 0.15:
        return {_random_text(rng)[:8]: _random_value(rng, depth + 1) for _ in range(3)}
    if depth < 3 and r < 0.3:
        return [_random_value(rng, depth + 1) for _ in range(rng.randint(0, 3))]
    choices: list[object] = [None, True, False, 0, -1, 2**70, 1.5e-300, math.inf, -0.0, 0.0]
    choices += [math.nan, 1e16, 0.1 + 0.2, 3.0, "null", "yes", "1e3", "~", "", "- a", "a: b"]
    choices += [_random_text(rng)]
    return rng.choice(choices)


def test_dump_yaml_is_safe_dump_text() -> None:
    """Every experiment file, and fuzzed sections, dumps to yaml.safe_dump's exact text (the
    second time from the section cache)."""
    datas = []
    for path in sorted((ROOT / "experiments").glob("*.yaml")):
        exp = load_experiment(path)
        datas.append(exp.model_dump(mode="json", exclude={"sweep", "optimize"}))
        datas.append(exp.model_dump(mode="json"))
    rng = random.Random(0)
    for _ in range(300):
        data = dict(rng.choice(datas))
        for _ in range(rng.randint(0, 3)):
            key = rng.choice(list(data)) if rng.random() < 0.7 else _random_text(rng)[:10]
            data[key] = _random_value(rng)
        datas.append(data)
    for data in datas:
        for allow_unicode in (False, True):
            want = yaml.safe_dump(data, sort_keys=False, allow_unicode=allow_unicode)
            assert dump_yaml(data, allow_unicode=allow_unicode) == want
            assert dump_yaml(data, allow_unicode=allow_unicode) == want  # cached sections


def test_dump_yaml_falls_back_for_shared_and_foreign_values() -> None:
    shared = [1, 2]
    for data in ({"a": shared, "b": shared}, {"a": (1, 2)}, {1: "x"}, {}, [1, 2], "text"):
        try:
            want = yaml.safe_dump(data, sort_keys=False)
        except yaml.YAMLError as err:
            with pytest.raises(type(err)):
                dump_yaml(data)
        else:
            assert dump_yaml(data) == want
    assert "&id" in dump_yaml({"a": shared, "b": shared})  # the alias safe_dump writes
    assert dump_yaml({"a": 0.0}) != dump_yaml({"a": -0.0})
    assert dump_yaml({"a": 1}) != dump_yaml({"a": 1.0}) != dump_yaml({"a": True})


def test_load_model_hands_out_fresh_copies() -> None:
    """A cached model is a copy: changing one run's model changes no other run's."""
    source, first = load_model(HEXAPOD)
    first.actuator_gainprm[:] = 123.0
    first.opt.timestep = 0.5
    source2, second = load_model(HEXAPOD)
    fresh = mujoco.MjModel.from_xml_string(HEXAPOD.read_text())
    assert second is not first
    assert source2 == source and source2.xml == HEXAPOD.read_text()
    assert second.opt.timestep == fresh.opt.timestep
    np.testing.assert_array_equal(second.actuator_gainprm, fresh.actuator_gainprm)
    np.testing.assert_array_equal(second.body_mass, fresh.body_mass)


def test_load_model_sees_a_changed_file(tmp_path: Path) -> None:
    """The cache is keyed by the file's text (and its asset files' bytes)."""
    path = tmp_path / "m.xml"
    path.write_text(HEXAPOD.read_text())
    _, before = load_model(path)
    changed = HEXAPOD.read_text().replace("<option ", '<option gravity="0 0 -5" ', 1)
    assert changed != HEXAPOD.read_text()
    path.write_text(changed)
    source, after = load_model(path)
    assert source.xml == changed
    assert after.opt.gravity[2] == -5.0 != before.opt.gravity[2]


def test_load_model_rereads_changed_assets(tmp_path: Path) -> None:
    """A model with a mesh: a changed mesh file is compiled anew, not taken from the cache."""
    mesh = tmp_path / "box.obj"

    def write_mesh(scale: float) -> None:
        corners = [(x, y, z) for x in (0, scale) for y in (0, scale) for z in (0, scale)]
        faces = ["1 3 2", "2 3 4", "5 6 7", "6 8 7", "1 2 5", "2 6 5"]
        faces += ["3 7 4", "4 7 8", "1 5 3", "3 5 7", "2 4 6", "4 8 6"]
        lines = [f"v {x} {y} {z}" for x, y, z in corners] + [f"f {f}" for f in faces]
        mesh.write_text("\n".join(lines) + "\n")

    path = tmp_path / "mesh.xml"
    path.write_text(
        '<mujoco><asset><mesh name="box" file="box.obj"/></asset><worldbody>'
        '<body><freejoint/><geom type="mesh" mesh="box"/></body></worldbody></mujoco>'
    )
    write_mesh(1.0)
    source, small = load_model(path)
    assert set(source.assets) == {"box.obj"}
    assert any(key[0] == str(path.resolve()) for key in body_module._MODELS)
    write_mesh(2.0)
    source2, large = load_model(path)
    assert source2.assets["box.obj"] == mesh.read_bytes() != source.assets["box.obj"]
    assert large.body_mass[1] > small.body_mass[1]


def test_load_model_does_not_cache_a_model_that_includes(tmp_path: Path) -> None:
    """An included file can change without the including file changing: never cached."""
    part = tmp_path / "part.xml"
    part.write_text('<mujoco><worldbody><geom name="a" size="0.1"/></worldbody></mujoco>')
    path = tmp_path / "main.xml"
    path.write_text('<mujoco><include file="part.xml"/></mujoco>')
    _, first = load_model(path)
    assert not any(key[0] == str(path.resolve()) for key in body_module._MODELS)
    part.write_text('<mujoco><worldbody><geom name="a" size="0.3"/></worldbody></mujoco>')
    _, second = load_model(path)
    assert second.geom_size[0][0] == 0.3 != first.geom_size[0][0]


def test_pool_workers_use_one_blas_thread(monkeypatch) -> None:
    """A sweep worker is one simulation on one core: its numpy BLAS starts no threads of its
    own (they took the other workers' cores), unless the user chose otherwise."""
    import os
    from concurrent.futures import ProcessPoolExecutor

    from musclerun.sweep import executors
    from musclerun.threads import limit_blas_threads

    monkeypatch.setenv("MKL_NUM_THREADS", "3")  # the user's setting stands
    limit_blas_threads()
    assert os.environ["MKL_NUM_THREADS"] == "3"
    with ProcessPoolExecutor(1, mp_context=executors._mp_context()) as pool:
        got = pool.submit(os.getenv, "OPENBLAS_NUM_THREADS").result(timeout=60)
    assert got == "1"


@pytest.mark.parametrize("command", ["sweep", "optimize"])
def test_many_run_commands_load_numpy_with_one_blas_thread(tmp_path, command) -> None:
    """`musclerun sweep` and `optimize` run --workers 1 runs in their own process: numpy is
    first imported there with one BLAS thread (OpenBLAS's threads spun for about 0.1 s of
    CPU after every run's analysis)."""
    experiment = {"sweep": "study_hexapod_coupling.yaml", "optimize": "search_tripod.yaml"}
    code = f"""
import os, sys
for name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.pop(name, None)
seen = []
class Watch:
    def find_spec(self, name, path=None, target=None):
        if name == "numpy":
            seen.append(os.environ.get("OPENBLAS_NUM_THREADS"))
        return None
sys.meta_path.insert(0, Watch())
from typer.testing import CliRunner
from musclerun.cli import app
assert "numpy" not in sys.modules
result = CliRunner().invoke(
    app, ["{command}", {str(ROOT / "experiments" / experiment[command])!r}, "-o",
          {str(tmp_path / "out")!r}, "--set", "nope=1"]
)
assert result.exit_code != 0  # an unknown key: it stops before any run
print(seen[:1])
"""
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True
    )
    assert out.stdout.strip() == "['1']", out.stdout + out.stderr
