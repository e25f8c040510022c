"""Start-up cost of ``musclerun analyze``: what it does not import, and that the shortcuts
taken for it give exactly what they replace (typer's option conversion, numpy's median,
percentile and unique)."""

from __future__ import annotations

import os
import subprocess
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import typer
import typer.main

from musclerun import analysis, cli, cli_errors, gait

_coercion = pytest.importorskip("typer._coercion")


def test_analyze_without_figures_imports_no_pydantic_matplotlib_or_numpy_ma(
    tmp_path: Path, single_joint_yaml: Path
) -> None:
    log = tmp_path / "sj.mcap"
    env = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"}
    subprocess.run(
        [sys.executable, "-m", "musclerun.cli", "simulate", str(single_joint_yaml), "-o",
         str(log), "-q", "--duration", "2"],
        check=True, capture_output=True, env=env,
    )  # fmt: skip
    probe = (
        "import sys\n"
        "from musclerun.cli import app\n"
        "try:\n"
        "    app(sys.argv[1:])\n"
        "except SystemExit as e:\n"
        "    assert not e.code, e.code\n"
        "heavy = ('pydantic', 'matplotlib', 'numpy.ma', 'mujoco')\n"
        "heavy = [m for m in heavy if m in sys.modules]\n"
        "print('HEAVY', heavy, file=sys.stderr)\n"
    )
    run = subprocess.run(
        [sys.executable, "-c", probe, "analyze", str(log), "--no-figures", "-o",
         str(tmp_path / "a")],
        capture_output=True, text=True, env=env,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr
    assert "HEAVY []" in run.stderr, run.stderr
    assert (tmp_path / "a" / "metrics.json").is_file()


def test_every_command_converts_its_options_without_pydantic() -> None:
    group = typer.main.get_command(cli.app)
    assert isinstance(group, cli_errors.OneLineErrors)
    for name, command in group.commands.items():  # type: ignore[attr-defined]
        assert isinstance(command, cli_errors.PlainCommand), name


def _params() -> dict[tuple[str, str], Any]:
    group = typer.main.get_command(cli.app)
    return {
        (name, p.name): p
        for name, command in group.commands.items()  # type: ignore[attr-defined]
        for p in command.params
    }


# (command, option) -> values typed on a command line or given as defaults
CASES: dict[tuple[str, str], list[Any]] = {
    ("analyze", "from_s"): ["1", "-2.5", "+3", ".5", "1.", "1e3", "1E-3", "-0", "007", "1_0",
                            " 1", "inf", "nan", "1e400", "abc", "", "0x10", 2.0, 3],
    ("analyze", "log"): ["out/x.mcap", "", "-", " a ", "~/x", "a\x00b", Path("p")],
    ("analyze", "formats"): ["png", "png,svg", "", " x "],
    ("render", "fps"): ["30", "1", "240", "0", "241", "-1", "+5", "007", "1_0", "1.0", "x", 30,
                        " 3", "99999999999999999999"],
    ("sweep", "workers"): ["1", "0", "4", "-3"],
    ("simulate", "set_"): [("a=1", "b=2"), ["x=1"]],
    ("compare", "logs"): [("a.mcap", "b.mcap"), ["c.mcap"]],
}  # fmt: skip


def _outcome(runtime: Any, param: Any, value: Any) -> tuple[str, Any]:
    ctx = typer.Context(typer.main.get_command(cli.app))
    try:
        return ("ok", runtime.coerce(value, param=param, ctx=ctx))
    except Exception as err:  # the error itself is compared
        return (type(err).__name__, getattr(err, "message", str(err)))


@pytest.mark.parametrize("key", sorted(CASES))
def test_plain_conversion_gives_typers_result_and_errors(key: tuple[str, str]) -> None:
    param = _params()[key]
    typers = _coercion.build_runtime_param(param.type_descriptor)
    plain = param._runtime_param  # installed by get_params
    if plain is None:
        cli_errors.plain_conversion([param])
        plain = param._runtime_param
    assert type(plain).__name__ == "_PlainRuntimeParam"
    for value in CASES[key]:
        got, want = _outcome(plain, param, value), _outcome(typers, param, value)
        assert repr(got) == repr(want), (key, value, got, want)  # repr: nan == nan
        assert type(got[1]) is type(want[1]), (key, value)
        param._runtime_param = plain  # a fallback replaces it with typer's own


def test_plain_value_leaves_unusual_inputs_to_typer() -> None:
    desc = _params()[("analyze", "from_s")].type_descriptor
    for value in ["1_0", " 1", "inf", "nan", "1e400", "abc", 3]:
        assert cli_errors.plain_value(desc, value) is cli_errors._UNSET, value
    assert cli_errors.plain_value(desc, "2.5") == 2.5


def _same(a: Any, b: Any) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def _with_warnings(f: Any, *args: Any, **kwargs: Any) -> tuple[Any, list[str]]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        value = f(*args, **kwargs)
    return value, [str(w.message) for w in caught]


def _samples(rng: np.random.Generator, n: int, trial: int) -> np.ndarray:
    pool = np.array([0.0, -0.0, 1.0, -1.0, 2.5, 1e-300, 3.0, 0.1, 1e300, -1e300])
    kind = trial % 4
    if kind == 0:
        return rng.normal(size=n)
    if kind == 1:
        return rng.choice(pool, n)
    if kind == 2:
        return np.round(rng.random(n) * 4, 1)
    return rng.normal(size=n) * 10.0 ** float(rng.integers(-8, 8))


def test_median_and_percentile_are_numpys_bit_for_bit() -> None:
    rng = np.random.default_rng(7)
    for trial in range(3000):
        n = int(rng.integers(1, 40)) if trial % 5 else int(rng.integers(40, 3000))
        x = _samples(rng, n, trial)
        assert _same(gait.np_median(x), np.median(x)), x
        assert _same(gait.np_median(list(x)), np.median(list(x))), x
        assert _same(gait.np_percentile(x, [2.0, 98.0]), np.percentile(x, [2.0, 98.0])), x
        q = [float(v) for v in rng.random(3) * 100] + [0.0, 100.0]
        assert _same(gait.np_percentile(x, q), np.percentile(x, q)), (x, q)
        m = rng.normal(size=(n, 3))
        m[rng.random((n, 3)) < 0.2] = np.nan
        got = _with_warnings(gait.np_nanpercentile, m, [2.0, 98.0], axis=0)
        want = _with_warnings(np.nanpercentile, m, [2.0, 98.0], axis=0)
        assert _same(got[0], want[0]) and got[1] == want[1], m


@pytest.mark.parametrize(
    "x",
    [
        np.array([np.nan, 1.0]),
        np.array([np.inf, -np.inf]),
        np.array([np.inf, 1.0, 2.0]),
        np.array([]),
        np.array([1, 2, 3, 4]),
        [1.0, 2.0],
        [1, 2],
        np.array([[1.0, 2.0], [3.0, np.nan]]),
        np.array([[1.0, 2.0], [3.0, 5.0]]),
        np.float64(3.0),
        np.array([True, False]),
    ],
    ids=repr,
)
def test_median_and_percentile_edge_cases_are_numpys(x: Any) -> None:
    for ours, theirs, args in [
        (gait.np_median, np.median, ()),
        (gait.np_percentile, np.percentile, ([2.0, 98.0],)),
    ]:
        try:
            want = _with_warnings(theirs, x, *args)
        except Exception as err:  # the same error is expected
            with pytest.raises(type(err)):
                ours(x, *args)
            continue
        got = _with_warnings(ours, x, *args)
        assert _same(got[0], want[0]) and got[1] == want[1], (ours, x, got, want)


def test_nanpercentile_all_nan_column_warns_as_numpy() -> None:
    m = np.array([[1.0, np.nan], [2.0, np.nan], [np.inf, np.nan]])
    for a in (m, m[:, 1:], np.array([[1.0, 2.0], [3.0, np.nan]])):
        got = _with_warnings(gait.np_nanpercentile, a, [2.0, 98.0], axis=0)
        want = _with_warnings(np.nanpercentile, a, [2.0, 98.0], axis=0)
        assert _same(got[0], want[0]) and got[1] == want[1], a


def test_sorted_unique_is_np_unique() -> None:
    rng = np.random.default_rng(3)
    pool = np.array([0.0, -0.0, 1.0, 2.5, np.nan, np.inf, -np.inf, 1e-300, 3.0])
    for trial in range(2000):
        n = int(rng.integers(0, 30))
        x = rng.choice(pool, n) if trial % 2 else np.round(rng.random(n) * 5, 1)
        assert _same(analysis.part._sorted_unique(x), np.unique(x)), x
    t = np.arange(0.0, 5.0, 0.01)
    assert _same(analysis.part._sorted_unique(t), np.unique(t))
