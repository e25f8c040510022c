"""The ``musclerun`` command line: parse, call the library, print.

Heavy imports (mujoco, matplotlib) happen inside the commands. Every user error is a
:class:`~musclerun.errors.MusclerunError` and is printed as one line with exit code 2.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Any

import typer

from musclerun.errors import MusclerunError

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    help="Self-organized control of muscle-driven robots: simulate, validate, analyse.",
)


@contextmanager
def user_errors() -> Iterator[None]:
    """Turn user errors into one line on stderr and exit code 2 (no traceback)."""
    try:
        yield
    except MusclerunError as err:
        typer.echo(f"error: {err}", err=True)
        raise typer.Exit(2) from None


def _fmt_bytes(n: int) -> str:
    for unit in ("B", "KB", "MB", "GB"):
        if n < 1024 or unit == "GB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024  # type: ignore[assignment]
    return f"{n} B"


def _progress(total_s: float, label: str) -> tuple[Callable[[float], None], Callable[[], None]]:
    """A progress bar over simulated time (to stderr), and a function that closes it."""
    bar = typer.progressbar(length=1000, label=label, file=sys.stderr, show_eta=True)
    bar.__enter__()
    state = {"done": 0}

    def update(t: float) -> None:
        target = min(1000, int(1000 * t / total_s)) if total_s > 0 else 1000
        if target > state["done"]:
            bar.update(target - state["done"])
            state["done"] = target

    def close() -> None:
        bar.__exit__(None, None, None)

    return update, close


@app.command()
def simulate(
    experiment: Annotated[Path, typer.Argument(help="experiment YAML file")],
    output: Annotated[Path | None, typer.Option("-o", "--output", help="MCAP log path")] = None,
    set_: Annotated[
        list[str] | None,
        typer.Option("--set", help="override a key: dotted.key=value (repeatable)"),
    ] = None,
    seed: Annotated[int | None, typer.Option(help="override the seed")] = None,
    duration: Annotated[float | None, typer.Option(help="override duration_s [s]")] = None,
    no_log: Annotated[bool, typer.Option("--no-log", help="do not write a log")] = False,
    quiet: Annotated[bool, typer.Option("-q", "--quiet", help="no progress bar")] = False,
) -> None:
    """Run one experiment headless and write its MCAP log."""
    with user_errors():
        from musclerun.config import load_experiment
        from musclerun.errors import ConfigError
        from musclerun.expand import resolve
        from musclerun.simulate import simulate as run_simulation

        exp = load_experiment(experiment, set_, seed=seed, duration_s=duration)
        if exp.sweep is not None:
            raise ConfigError(
                f"{experiment}: sweep: this file expands into many runs; run it with "
                f"'musclerun sweep {experiment}', or remove the sweep section"
            )
        run = resolve(exp, experiment)
        _print_gamma(run)
        update, close = (None, None) if quiet else _progress(exp.duration_s, "simulating")
        try:
            result = run_simulation(
                run, output, progress=update, log_enabled=False if no_log else None
            )
        finally:
            if close is not None:
                close()
        where = f"{result.log_path} ({_fmt_bytes(result.log_bytes)})" if result.log_path else "-"
        typer.echo(
            f"{result.status}: {result.steps} steps, {result.sim_time_s:.3f} s simulated in "
            f"{result.wall_time_s:.2f} s wall (real-time factor {result.real_time_factor:.1f}); "
            f"log: {where}"
        )
        if result.message:
            typer.echo(result.message)
        if result.status == "interrupted":
            raise typer.Exit(130)


def _print_gamma(run: Any) -> None:
    if run.experiment.muscle.gamma_N_s_per_m == "critical":
        g = run.muscle.gamma_N_s_per_m
        typer.echo(
            f"gamma: critical damping resolved to {g.min():.1f}..{g.max():.1f} N s/m", err=True
        )


@app.command()
def validate(
    experiment: Annotated[Path, typer.Argument(help="experiment YAML file")],
    set_: Annotated[
        list[str] | None,
        typer.Option("--set", help="override a key: dotted.key=value (repeatable)"),
    ] = None,
    show_matrix: Annotated[bool, typer.Option("--matrix/--no-matrix")] = True,
) -> None:
    """Check an experiment, print it resolved, and where each neuron sits w.r.t. the Hopf line."""
    with user_errors():
        import numpy as np

        from musclerun.config import load_experiment
        from musclerun.expand import resolve
        from musclerun.neuron import hopf_margin

        exp = load_experiment(experiment, set_)
        if exp.sweep is not None:
            from musclerun.sweep import expand_study

            study = expand_study(experiment, set_)
            ids = [r.run_id for r in study.runs]
            typer.echo(f"sweep: {len(ids)} runs, all valid; run ids:")
            for run_id in ids[:5]:
                typer.echo(f"  {run_id}")
            if len(ids) > 5:
                typer.echo(f"  ... and {len(ids) - 5} more")
            typer.echo("the base experiment (without the sweep's overrides):")
        run = resolve(exp, experiment)
        typer.echo(f"experiment {exp.name}: {experiment}")
        typer.echo(f"model: {exp.model}")
        typer.echo(
            f"duration {exp.duration_s} s, timestep {exp.timestep_s} s, control period "
            f"{exp.control_dt_s} s ({exp.substeps} step(s)), log {exp.log.rate_hz:g} Hz, "
            f"seed {exp.seed}"
        )
        margin = hopf_margin(run.neuron)
        typer.echo(
            "muscle            s_min[m]  s_max[m]  m_eff[kg]  gamma[N s/m]  w_y   Hopf w_y  regime"
        )
        for i, name in enumerate(run.muscle_names):
            hopf = run.neuron.w_y[i] + margin[i]
            regime = "attractoring" if margin[i] > 0 else "CPG (self-oscillating)"
            if abs(run.neuron.y_b[i] - 0.5) > 1e-12:
                regime += " (Hopf line exact only for y_b=0.5)"
            typer.echo(
                f"{name:16s} {run.s_min_m[i]:9.5f} {run.s_max_m[i]:9.5f} "
                f"{run.effective_mass_kg[i]:10.3f} {run.muscle.gamma_N_s_per_m[i]:12.2f}  "
                f"{run.neuron.w_y[i]:5.3f}  {hopf:7.3f}  {regime} (margin {margin[i]:+.3f})"
            )
        n_cpg = int(np.sum(margin <= 0))
        typer.echo(
            f"{len(margin) - n_cpg} of {len(margin)} neurons attractoring, {n_cpg} above the "
            "Hopf line"
        )
        if show_matrix:
            typer.echo("mixing matrix (row: muscle target, entries: weight of neuron column):")
            typer.echo(format_mixing(run.muscle_names, run.mixing))


def format_mixing(names: list[str], mixing: Any) -> str:
    """Compact rows ``target: self 0.55 | L1_down 0.15 ...`` of the mixing matrix."""
    lines = []
    for i, name in enumerate(names):
        parts = [f"self {mixing[i, i]:.2f}"]
        parts += [
            f"{names[j]} {mixing[i, j]:.2f}"
            for j in range(len(names))
            if j != i and mixing[i, j] > 0
        ]
        lines.append(f"  {name:10s} " + " | ".join(parts))
    return "\n".join(lines)


@app.command()
def info(
    log: Annotated[Path, typer.Argument(help="MCAP log written by simulate")],
    as_json: Annotated[bool, typer.Option("--json", help="print as JSON")] = False,
) -> None:
    """Topics, message counts, duration and the embedded experiment of a log."""
    with user_errors():
        import warnings

        from musclerun.record import log_summary, read_log

        summary = log_summary(log)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            meta = read_log(log, topics=[]).metadata
        experiment = json.loads(meta.get("musclerun.experiment", {}).get("json", "{}"))
        if as_json:
            summary["experiment"] = experiment
            summary["metadata_records"] = meta
            typer.echo(json.dumps(summary, indent=2, default=str))
            return
        state = "complete" if summary["complete"] else f"UNFINISHED ({summary['problem']})"
        typer.echo(f"log: {log} ({state}, {_fmt_bytes(summary['size_bytes'])})")
        typer.echo(
            f"time: {summary['start_s']:.3f} .. {summary['end_s']:.3f} s simulated, "
            f"{summary['message_count']} messages"
        )
        typer.echo("topics:")
        for topic, t in summary["topics"].items():
            fields = " ".join(f"{k}[{n}]" for k, n in t["fields"].items())
            typer.echo(f"  {topic:10s} {t['messages']:7d} messages  {t['schema']}  {fields}")
        run = meta.get("musclerun.run", {})
        if run:
            typer.echo(f"run: {run.get('status')} {run.get('message', '')}".rstrip())
        if experiment:
            typer.echo(
                f"experiment: {experiment.get('name')} (model {Path(experiment['model']).name}, "
                f"duration {experiment.get('duration_s')} s, seed {experiment.get('seed')})"
            )
        versions = meta.get("musclerun.versions", {})
        if versions:
            typer.echo("versions: " + ", ".join(f"{k} {v}" for k, v in versions.items()))
        typer.echo("attachments: " + ", ".join(summary["attachments"]))


@app.command()
def analyze(
    log: Annotated[Path, typer.Argument(help="MCAP log written by simulate")],
    output: Annotated[
        Path | None,
        typer.Option("-o", "--output", help="output folder (default: <log>_analysis/)"),
    ] = None,
    from_s: Annotated[
        float | None, typer.Option("--from", help="window start [s] (default: 1/3 of the run)")
    ] = None,
    to_s: Annotated[float | None, typer.Option("--to", help="window end [s]")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="print metrics as JSON")] = False,
    formats: Annotated[
        str, typer.Option("--format", help="figure formats, comma separated: png,svg,pdf")
    ] = "png",
    no_figures: Annotated[bool, typer.Option("--no-figures", help="metrics only")] = False,
) -> None:
    """Gait metrics (metrics.json) and figures of a log."""
    with user_errors():
        import warnings

        from musclerun.analysis import analyze_log, format_table
        from musclerun.errors import ConfigError

        fmts = tuple(f.strip().lower() for f in formats.split(",") if f.strip())
        bad = [f for f in fmts if f not in ("png", "svg", "pdf")]
        if bad:
            raise ConfigError(f"--format: unknown format {bad[0]!r}; valid: png, svg, pdf")
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            result = analyze_log(
                log, output, start_s=from_s, end_s=to_s, formats=fmts, figures=not no_figures
            )
        for w in caught:
            typer.echo(f"warning: {w.message}", err=True)
        if as_json:
            typer.echo(json.dumps(result.metrics, indent=2))
        else:
            typer.echo(format_table(result.metrics, result.kind))
        typer.echo(f"metrics: {result.metrics_path}", err=as_json)
        for fig in result.figures:
            typer.echo(f"figure: {fig}", err=as_json)


@app.command()
def render(
    log: Annotated[Path, typer.Argument(help="MCAP log written by simulate")],
    output: Annotated[
        Path | None, typer.Option("-o", "--output", help="MP4 path (default: LOG.mp4)")
    ] = None,
    fps: Annotated[int, typer.Option(min=1, max=240, help="frames per second")] = 30,
    size: Annotated[str, typer.Option(help="frame size WIDTHxHEIGHT")] = "640x480",
    from_s: Annotated[float | None, typer.Option("--from", help="start [s]")] = None,
    to_s: Annotated[float | None, typer.Option("--to", help="end [s]")] = None,
    camera: Annotated[
        str | None, typer.Option(help="model camera (default: tracks the torso)")
    ] = None,
    gif: Annotated[bool, typer.Option("--gif", help="also write a short GIF")] = False,
    quiet: Annotated[bool, typer.Option("-q", "--quiet", help="no progress bar")] = False,
) -> None:
    """Replay a log as a video (no re-simulation); muscles coloured by their force."""
    with user_errors():
        # no mujoco import before the GL backend is chosen (MUJOCO_GL is read at import)
        from musclerun.render import RenderError, ensure_gl_backend, render_log

        ensure_gl_backend()
        try:
            w, h = (int(v) for v in size.lower().split("x"))
        except ValueError:
            raise RenderError(f"--size {size!r}: expected WIDTHxHEIGHT, e.g. 640x480") from None
        update, close = (None, None) if quiet else _progress(1.0, "rendering")
        try:
            res = render_log(
                log,
                output or log.with_suffix(".mp4"),
                fps=fps,
                size=(w, h),
                start_s=from_s,
                end_s=to_s,
                camera=camera,
                gif=gif,
                progress=update,
            )
        finally:
            if close is not None:
                close()
        typer.echo(
            f"{res.path}: {res.frames} frames, {res.seconds:.1f} s at {res.fps:g} fps, "
            f"{w}x{h}, {res.wall_time_s:.1f} s wall ({res.backend})"
            + (f"; GIF {res.gif_path}" if res.gif_path else "")
        )


@app.command()
def sweep(
    experiment: Annotated[Path, typer.Argument(help="experiment YAML file with a sweep section")],
    output: Annotated[
        Path | None, typer.Option("-o", "--output", help="output folder (default: out/<name>)")
    ] = None,
    set_: Annotated[
        list[str] | None,
        typer.Option("--set", help="override a key of the base experiment (repeatable)"),
    ] = None,
    workers: Annotated[
        int | None, typer.Option(min=1, help="parallel runs (default: the number of cores)")
    ] = None,
    dask: Annotated[
        str | None,
        typer.Option(help="run on Dask: 'local' (a LocalCluster) or a scheduler tcp://host:port"),
    ] = None,
    no_resume: Annotated[
        bool, typer.Option("--no-resume", help="re-run runs that completed before")
    ] = False,
    quiet: Annotated[bool, typer.Option("-q", "--quiet", help="no progress bar")] = False,
) -> None:
    """Expand an experiment's sweep into runs, run them all, write OUT/summary.csv."""
    with user_errors():
        from musclerun.sweep import expand_study, run_sweep

        study = expand_study(experiment, set_)
        out = output or Path("out") / study.name
        typer.echo(f"sweep {study.name}: {len(study)} runs -> {out}", err=True)
        bar = None if quiet else typer.progressbar(length=len(study), label="runs", file=sys.stderr)
        if bar is not None:
            bar.__enter__()
        try:
            result = run_sweep(
                study,
                out,
                workers=workers,
                dask=dask,
                resume=not no_resume,
                progress=(lambda outcome, done, total: bar.update(1)) if bar else None,
            )
        finally:
            if bar is not None:
                bar.__exit__(None, None, None)
        counts = ", ".join(f"{n} {status}" for status, n in sorted(result.counts.items()))
        typer.echo(
            f"{len(result.runs)} runs ({counts}; {result.skipped} skipped as already complete) "
            f"in {result.wall_time_s:.1f} s ({result.executor}); summary: {result.summary_csv}"
        )
        for r in result.runs:
            if r.status != "completed":
                typer.echo(f"  {r.status}: {r.run_id}: {r.error}", err=True)
        if result.counts.get("interrupted"):
            raise typer.Exit(130)
        if not result.ok:
            raise typer.Exit(1)


@app.command("plot-sweep")
def plot_sweep_command(
    out_dir: Annotated[Path, typer.Argument(help="folder written by musclerun sweep")],
    x: Annotated[str, typer.Option("--x", help="swept key on the x axis, e.g. neuron.w_s")],
    y: Annotated[str, typer.Option("--y", help="swept key on the y axis, e.g. neuron.w_y")],
    metric: Annotated[str, typer.Option(help="summary.csv column, e.g. r_tri")],
    output: Annotated[
        Path | None, typer.Option("-o", "--output", help="figure path without suffix")
    ] = None,
    formats: Annotated[str, typer.Option("--format", help="png,svg,pdf")] = "png",
) -> None:
    """Regime map: a metric over two swept keys (mean over seeds), Hopf line where it applies."""
    with user_errors():
        from musclerun.sweep import plot_sweep

        fmts = tuple(f.strip() for f in formats.split(",") if f.strip())
        for path in plot_sweep(out_dir, x, y, metric, path=output, formats=fmts):
            typer.echo(f"figure: {path}")


def main() -> None:  # pragma: no cover - console entry point
    app()


if __name__ == "__main__":  # pragma: no cover
    main()
