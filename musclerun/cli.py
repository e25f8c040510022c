"""The ``musclerun`` command line: parse, call the library, print.

Heavy imports (mujoco, matplotlib) happen inside the commands. Every user error is a
:class:`~musclerun.errors.MusclerunError` and is printed as one line with exit code 2.
"""

import json
import shlex
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Any

import typer

from musclerun.cli_errors import OneLineErrors, PlainCommand
from musclerun.errors import MusclerunError
from musclerun.threads import limit_blas_threads

app = typer.Typer(
    cls=OneLineErrors,
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # plain help: rich's formatting would double the start-up time
    help="Self-organized control of muscle-driven robots: simulate, sweep, search, analyse.",
)


# Options shared by several commands, declared once.
SetOption = Annotated[
    list[str] | None,
    typer.Option(
        "--set", metavar="KEY=VALUE", help="override a key: dotted.key=value (repeatable)"
    ),
]
SeedOption = Annotated[int | None, typer.Option(help="override the seed")]
DurationOption = Annotated[float | None, typer.Option(help="override duration_s (s)")]
QuietOption = Annotated[bool, typer.Option("-q", "--quiet", help="no progress bar")]
# the options of the commands that run many runs (sweep, optimize)
OutDirOption = Annotated[
    Path | None, typer.Option("-o", "--output", help="output folder (default: out/<name>)")
]
WorkersOption = Annotated[
    int | None,
    typer.Option(min=1, metavar="N", help="parallel runs (default: the number of cores)"),
]
DaskOption = Annotated[
    str | None,
    typer.Option(
        metavar="WHERE",
        help="run on Dask: 'local' (a LocalCluster) or a scheduler tcp://host:port",
    ),
]
FormatOption = Annotated[
    str,
    typer.Option(
        "--format", metavar="FORMATS", help="figure formats, comma separated: png,svg,pdf"
    ),
]


def _version(value: bool) -> None:
    if value:
        import musclerun

        typer.echo(f"musclerun {musclerun.__version__}")
        raise typer.Exit()


@app.callback()
def _main(
    version: Annotated[
        bool,
        typer.Option("--version", callback=_version, is_eager=True, help="print the version"),
    ] = False,
) -> None:
    """Self-organized control of muscle-driven robots: simulate, sweep, search, analyse."""


@contextmanager
def user_errors() -> Iterator[None]:
    """Turn user errors into one line on stderr and exit code 2 (no traceback)."""
    try:
        yield
    except MusclerunError as err:
        typer.echo(f"error: {err}", err=True)
        raise typer.Exit(2) from None
    except BrokenPipeError:  # stdout closed early (| head): not a user error
        raise
    except OSError as err:  # a file or folder problem no check caught before
        from musclerun.paths import os_error_line

        typer.echo(f"error: {os_error_line(err)}", err=True)
        raise typer.Exit(2) from None
    except KeyboardInterrupt:
        typer.echo("interrupted", err=True)
        raise typer.Exit(130) from None


def _count(n: int, noun: str, plural: str | None = None) -> str:
    """``1 run``, ``2 runs`` (``plural``: the plural where it is not noun + s)."""
    return f"{n} {noun if n == 1 else plural or noun + 's'}"


def _search_size(search: Any) -> str:
    """``4 generations x 6 candidates x 2 seeds (x 3 scenarios)``."""
    parts = [
        _count(search.generations, "generation"),
        _count(search.population, "candidate"),
        _count(len(search.seeds), "seed"),
    ]
    if len(search.scenarios) > 1:
        parts.append(_count(len(search.scenarios), "scenario"))
    return " x ".join(parts)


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


@app.command(cls=PlainCommand)
def simulate(
    experiment: Annotated[Path, typer.Argument(help="experiment YAML file")],
    output: Annotated[Path | None, typer.Option("-o", "--output", help="MCAP log path")] = None,
    set_: SetOption = None,
    seed: SeedOption = None,
    duration: DurationOption = None,
    no_log: Annotated[bool, typer.Option("--no-log", help="do not write a log")] = False,
    quiet: QuietOption = False,
) -> None:
    """Run one experiment headless and write its MCAP log."""
    with user_errors():
        from musclerun.provenance import load_run

        run = load_run(experiment, set_, seed=seed, duration_s=duration)
        if not no_log and run.experiment.log.enabled:
            _check_log_output(run, output, experiment)
        _run_and_report(run, output, no_log=no_log, quiet=quiet)


def _check_log_output(run: Any, output: Path | None, experiment: Path) -> None:
    """The log path (-o, else log.path, else out/<name>.mcap) can be written as a file."""
    from musclerun.paths import check_output_file
    from musclerun.simulate import default_log_path

    if output is not None:
        check_output_file(output, "-o", suffixes=(".mcap",), what="log")
    else:
        where = f"{experiment}: log.path" if run.experiment.log.path is not None else "log"
        check_output_file(default_log_path(run), where, what="log")


def _run_and_report(run: Any, output: Path | None, *, no_log: bool, quiet: bool) -> None:
    """Simulate a resolved run with a progress bar and print its one-line summary."""
    from musclerun.simulate import simulate as run_simulation

    _print_gamma(run)
    _print_strength(run)
    total = run.experiment.duration_s
    update, close = (None, None) if quiet else _progress(total, "simulating")
    try:
        result = run_simulation(run, output, progress=update, log_enabled=False if no_log else None)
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


@app.command(cls=PlainCommand)
def rerun(
    log: Annotated[Path, typer.Argument(help="MCAP log written by simulate or sweep")],
    output: Annotated[
        Path | None,
        typer.Option("-o", "--output", help="new MCAP log (default: LOG.rerun.mcap beside LOG)"),
    ] = None,
    set_: SetOption = None,
    seed: SeedOption = None,
    duration: DurationOption = None,
    quiet: QuietOption = False,
) -> None:
    """Rebuild a run from what its log carries (experiment and model) and simulate it again."""
    with user_errors():
        from musclerun.paths import check_input_file, check_output_file
        from musclerun.provenance import (
            check_rerun_output,
            default_rerun_path,
            read_recipe,
            rebuild,
        )

        recipe = read_recipe(check_input_file(log))
        run = rebuild(recipe, set_, seed=seed, duration_s=duration)
        out = output or default_rerun_path(log)
        check_rerun_output(log, out)
        check_output_file(out, "-o", suffixes=(".mcap",), what="log")
        typer.echo(f"rerun of {log} (run {recipe.run_id}) -> {out}", err=True)
        _run_and_report(run, out, no_log=False, quiet=quiet)


def _print_gamma(run: Any) -> None:
    if run.experiment.muscle.gamma_N_s_per_m == "critical":
        g = run.muscle.gamma_N_s_per_m
        typer.echo(
            f"gamma: critical damping resolved to {g.min():.1f}..{g.max():.1f} N s/m", err=True
        )


def _print_strength(run: Any) -> None:
    """The warning line of :func:`musclerun.strength.strength_warning`, if any (stderr)."""
    from musclerun.strength import strength_warning

    line = strength_warning(run)
    if line is not None:
        typer.echo(f"warning: {line}", err=True)


@app.command(cls=PlainCommand)
def validate(
    experiment: Annotated[Path, typer.Argument(help="experiment YAML file")],
    set_: SetOption = None,
    show_matrix: Annotated[
        bool, typer.Option("--matrix/--no-matrix", help="print the mixing matrix")
    ] = True,
) -> None:
    """Check an experiment, print it resolved, and where each neuron sits w.r.t. the Hopf line."""
    with user_errors():
        import numpy as np

        from musclerun.assemble import replaced_actuators
        from musclerun.config import load_experiment
        from musclerun.expand import resolve
        from musclerun.neuron import hopf_margin

        exp = load_experiment(experiment, set_)
        if exp.sweep is not None and exp.optimize is None:  # a search: its scenarios
            from musclerun.sweep import expand_study

            study = expand_study(experiment, set_)
            ids = [r.run_id for r in study.runs]
            typer.echo(f"sweep: {_count(len(ids), 'run')}, all valid; run ids:")
            for run_id in ids[:5]:
                typer.echo(f"  {run_id}")
            if len(ids) > 5:
                typer.echo(f"  ... and {len(ids) - 5} more")
            typer.echo("the base experiment (without the sweep's overrides):")
        if exp.optimize is not None:
            from musclerun.optimize import expand_search

            search = expand_search(experiment, set_)
            evaluations = search.generations * search.evaluations_per_generation
            typer.echo(
                f"search: {_count(len(search.keys), 'parameter')}, {_search_size(search)} = "
                f"{_count(evaluations, 'evaluation')} of {search.duration_s:g} s; valid"
            )
            typer.echo("the start of the search (the file's own values):")
        run = resolve(exp, experiment)
        typer.echo(f"experiment {exp.name}: {experiment}")
        typer.echo(f"model: {exp.model}")
        replaced = replaced_actuators(exp)
        if replaced is not None:
            sensors = replaced.sensors
            also = f" (and {_count(len(sensors), 'sensor')} reading them)" if sensors else ""
            typer.echo(
                f"body.actuators: replace: {_count(replaced.removed, 'actuator')} of the model "
                f"removed{also}, {_count(len(replaced.tendons), 'muscle')} given musclerun's "
                "pull-only actuator"
            )
        env = exp.environment
        if not env.is_default and run.world is not None:
            w = run.world
            parts = [f"terrain {w.terrain.get('kind')}"]
            if w.slope_deg:
                parts.append(f"slope {w.slope_deg:g} deg")
            if env.friction is not None:
                parts.append(f"friction {env.friction:g}")
            if env.payload_kg:
                parts.append(f"payload {env.payload_kg:g} kg")
            parts += [f"{len(env.pushes)} push(es)", f"{len(env.damage)} leg(s) lost"]
            parts.append(f"{len(w.obstacles)} obstacle(s)")
            size = len(run.model.xml.encode()) / 1000
            typer.echo(f"environment: {', '.join(parts)}; built model.xml {size:.0f} kB")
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
        _print_strength(run)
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


@app.command(cls=PlainCommand)
def info(
    log: Annotated[Path, typer.Argument(help="MCAP log written by simulate")],
    as_json: Annotated[bool, typer.Option("--json", help="print as JSON")] = False,
) -> None:
    """Topics, message counts, duration and the embedded experiment of a log."""
    with user_errors():
        import warnings

        from musclerun.paths import check_input_file
        from musclerun.record import check_musclerun_log, log_summary, read_log

        summary = log_summary(check_input_file(log))
        check_musclerun_log(summary)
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
        span = (
            f"{summary['start_s']:.3f} .. {summary['end_s']:.3f} s simulated"
            if summary["start_s"] is not None
            else "no messages"
        )
        typer.echo(f"time: {span}, {summary['message_count']} messages")
        typer.echo("topics:")
        for topic, t in summary["topics"].items():
            fields = " ".join(f"{k}[{n}]" for k, n in t["fields"].items())
            typer.echo(f"  {topic:10s} {t['messages']:7d} messages  {t['schema']}  {fields}")
        run = meta.get("musclerun.run", {})
        if run:
            typer.echo(f"run: {run.get('status')} {run.get('message', '')}".rstrip())
        if experiment:
            record = meta.get("musclerun.experiment", {})
            typer.echo(
                f"experiment: {experiment.get('name')} (model {Path(experiment['model']).name}, "
                f"duration {experiment.get('duration_s')} s, seed {experiment.get('seed')})"
            )
            overrides = json.loads(record.get("overrides") or "{}")
            shown = ", ".join(f"{k}={json.dumps(v)}" for k, v in overrides.items())
            typer.echo(f"run id: {record.get('run_id', '-')}; overrides: {shown or 'none'}")
            typer.echo(f"source: {record.get('source', '-')}")
        versions = meta.get("musclerun.versions", {})
        if versions:
            typer.echo("versions: " + ", ".join(f"{k} {v}" for k, v in versions.items()))
        typer.echo("attachments: " + ", ".join(summary["attachments"]))


@app.command(cls=PlainCommand)
def scene(
    log: Annotated[Path, typer.Argument(help="MCAP log without a 3D scene")],
    output: Annotated[
        Path | None,
        typer.Option("-o", "--output", help="new MCAP log (default: LOG itself, replaced)"),
    ] = None,
    rate: Annotated[
        float | None,
        typer.Option(
            "--rate", metavar="HZ", help="/tf rate (Hz), dividing the log rate (default: a run's)"
        ),
    ] = None,
) -> None:
    """Add the Foxglove 3D scene (/scene, /tf) to a log from its model and logged poses."""
    with user_errors():
        from musclerun.paths import check_input_file, check_output_file
        from musclerun.scene_after import add_scene

        check_input_file(log)
        if output is not None:
            check_output_file(output, "-o", suffixes=(".mcap",), what="log")
        added = add_scene(log, output, rate)
        typer.echo(
            f"scene: /scene and {added.tf_messages} /tf messages at {added.rate_hz:g} Hz "
            f"-> {added.path} ({_fmt_bytes(added.log_bytes)})"
        )


def _check_log_input(log: Path, from_s: float | None, to_s: float | None) -> None:
    """The log is a readable musclerun log and --from/--to lie within its time span."""
    import warnings

    from musclerun.paths import check_input_file, check_window
    from musclerun.record import check_musclerun_log, log_summary

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        summary = log_summary(check_input_file(log))
    check_musclerun_log(summary)
    check_window(log, from_s, to_s, (summary["start_s"], summary["end_s"]))


@app.command(cls=PlainCommand)
def analyze(
    log: Annotated[Path, typer.Argument(help="MCAP log written by simulate")],
    output: Annotated[
        Path | None,
        typer.Option("-o", "--output", help="output folder (default: <log>_analysis/)"),
    ] = None,
    from_s: Annotated[
        float | None, typer.Option("--from", help="window start (s) (default: 1/3 of the run)")
    ] = None,
    to_s: Annotated[float | None, typer.Option("--to", help="window end (s)")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="print metrics as JSON")] = False,
    formats: FormatOption = "png",
    no_figures: Annotated[bool, typer.Option("--no-figures", help="metrics only")] = False,
) -> None:
    """Gait metrics (metrics.json) and figures of a log."""
    with user_errors():
        import warnings

        from musclerun.analysis import analyze_log, default_out_dir, format_table
        from musclerun.paths import check_output_dir, parse_formats

        fmts = parse_formats(formats)
        _check_log_input(log, from_s, to_s)
        check_output_dir(output if output is not None else default_out_dir(log), "-o")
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


@app.command(cls=PlainCommand)
def render(
    log: Annotated[Path, typer.Argument(help="MCAP log written by simulate")],
    output: Annotated[
        Path | None, typer.Option("-o", "--output", help="MP4 path (default: LOG.mp4)")
    ] = None,
    fps: Annotated[int, typer.Option(min=1, max=240, metavar="FPS", help="frames per second")] = 30,
    size: Annotated[str, typer.Option(metavar="WxH", help="frame size WIDTHxHEIGHT")] = "640x480",
    from_s: Annotated[float | None, typer.Option("--from", help="start (s)")] = None,
    to_s: Annotated[float | None, typer.Option("--to", help="end (s)")] = None,
    camera: Annotated[
        str | None,
        typer.Option(
            metavar="NAME", help="model camera (default: one framed on the robot, following it)"
        ),
    ] = None,
    gif: Annotated[bool, typer.Option("--gif", help="also write a short GIF")] = False,
    if_available: Annotated[
        bool,
        typer.Option(
            "--if-available",
            help="without offscreen OpenGL, print how to get the video and exit 0",
        ),
    ] = False,
    quiet: QuietOption = False,
) -> None:
    """Replay a log as a video (no re-simulation); muscles coloured by their force."""
    with user_errors():
        # no mujoco import before the GL backend is chosen (MUJOCO_GL is read at import)
        from musclerun.paths import check_output_file
        from musclerun.render import (
            RenderError,
            available_gl_backend,
            ensure_gl_backend,
            no_gl_line,
            render_log,
        )

        _check_log_input(log, from_s, to_s)
        check_output_file(
            output or log.with_suffix(".mp4"),
            "-o" if output else "video",
            suffixes=(".mp4",),
            what="video",
            require_suffix=True,
        )
        if if_available and available_gl_backend() is None:
            args = [a for a in sys.argv[1:] if a != "--if-available"]
            typer.echo(no_gl_line(shlex.join(["musclerun", *args])))
            return
        ensure_gl_backend()
        try:
            w, h = (int(v) for v in size.lower().split("x"))
        except ValueError:
            raise RenderError(f"--size {size!r}: expected WIDTHxHEIGHT, e.g. 640x480") from None
        import warnings

        update, close = (None, None) if quiet else _progress(1.0, "rendering")
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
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
        for w_ in caught:
            typer.echo(f"warning: {w_.message}", err=True)
        typer.echo(
            f"{res.path}: {res.frames} frames, {res.seconds:.1f} s at {res.fps:g} fps, "
            f"{w}x{h}, {res.wall_time_s:.1f} s wall ({res.backend})"
            + (f"; GIF {res.gif_path}" if res.gif_path else "")
        )


@app.command(cls=PlainCommand)
def sweep(
    experiment: Annotated[Path, typer.Argument(help="experiment YAML file with a sweep section")],
    output: OutDirOption = None,
    set_: Annotated[
        list[str] | None,
        typer.Option(
            "--set",
            metavar="KEY=VALUE",
            help="override a key of the base experiment (repeatable)",
        ),
    ] = None,
    workers: WorkersOption = None,
    dask: DaskOption = None,
    no_resume: Annotated[
        bool, typer.Option("--no-resume", help="re-run runs that completed before")
    ] = False,
    force: Annotated[
        bool,
        typer.Option("--force", help="run into a folder that holds a sweep with other settings"),
    ] = False,
    quiet: QuietOption = False,
) -> None:
    """Expand an experiment's sweep into runs, run them all, write OUT/summary.csv."""
    with user_errors():
        limit_blas_threads()  # before numpy: runs in this process (--workers 1) and workers
        from musclerun.paths import check_output_dir
        from musclerun.sweep import (
            ExecutorChoice,
            check_sweep_folder,
            expand_study,
            interruption_line,
            run_sweep,
        )

        executor = ExecutorChoice(workers, dask)
        study = expand_study(experiment, set_)
        out = output or Path("out") / study.name
        check_output_dir(out, "-o")
        check_sweep_folder(out, study, force=force)
        typer.echo(f"sweep {study.name}: {_count(len(study), 'run')} -> {out}", err=True)
        bar = None if quiet else typer.progressbar(length=len(study), label="runs", file=sys.stderr)
        if bar is not None:
            bar.__enter__()
        try:
            result = run_sweep(
                study,
                out,
                executor=executor,
                resume=not no_resume,
                progress=(lambda outcome, done, total: bar.update(1)) if bar else None,
                force=force,
            )
        finally:
            if bar is not None:
                bar.__exit__(None, None, None)
        counts = ", ".join(f"{n} {status}" for status, n in sorted(result.counts.items()))
        typer.echo(
            f"{_count(len(result.runs), 'run')} ({counts}; {result.skipped} skipped as already "
            f"complete) in {result.wall_time_s:.1f} s ({result.executor}); "
            f"summary: {result.summary_csv}"
        )
        if result.interrupted:
            line = interruption_line(result, study, executor=executor, quiet=quiet)
            typer.echo(line, err=True)
            raise typer.Exit(130)
        for r in result.runs:
            if r.status != "completed":
                typer.echo(f"  {r.status}: {r.run_id}: {r.error}", err=True)
        if not result.ok:
            raise typer.Exit(1)


@app.command(cls=PlainCommand)
def optimize(
    experiment: Annotated[
        Path, typer.Argument(help="experiment YAML file with an optimize section")
    ],
    output: OutDirOption = None,
    set_: Annotated[
        list[str] | None,
        typer.Option(
            "--set",
            metavar="KEY=VALUE",
            help="override a key of the file, such as the budget (repeatable)",
        ),
    ] = None,
    workers: WorkersOption = None,
    dask: DaskOption = None,
    resume: Annotated[
        bool, typer.Option("--resume", help="continue the search in OUT from its last generation")
    ] = False,
    keep_logs: Annotated[
        bool, typer.Option("--keep-logs", help="keep every evaluation's MCAP log")
    ] = False,
    quiet: QuietOption = False,
) -> None:
    """Search parameters with CMA-ES: OUT/history.csv, OUT/best.yaml, convergence figures."""
    with user_errors():
        limit_blas_threads()  # before numpy: runs in this process (--workers 1) and workers
        from musclerun.optimize import expand_search, run_search
        from musclerun.optimize.run import check_search_folder, resume_command
        from musclerun.paths import check_output_dir
        from musclerun.sweep import ExecutorChoice

        executor = ExecutorChoice(workers, dask)
        search = expand_search(experiment, set_)
        out = output or Path("out") / search.name
        check_output_dir(out, "-o")
        check_search_folder(out, search, resume)
        typer.echo(
            f"search {search.name}: {_search_size(search)} of {search.duration_s:g} s "
            f"({_count(len(search.keys), 'parameter')}) -> {out}",
            err=True,
        )

        def report(p: Any) -> None:
            best = p.best
            if best is None or best.score.score is None:
                what = "none yet"
            else:
                tag = "" if best.score.status == "ok" else f" ({best.score.status})"
                what = (
                    f"{best.score.score:.4g}{tag} (generation {best.generation}, "
                    f"candidate {best.index})"
                )
            # generations are named by their index, as in history.csv (from 0)
            typer.echo(
                f"generation {p.generation - 1} done ({p.generation} of {p.generations}): "
                f"best {what}; {_count(p.evaluations, 'evaluation')}, {p.per_minute:.0f}/min",
                err=True,
            )

        result = run_search(
            search,
            out,
            executor=executor,
            resume=resume,
            keep_logs=keep_logs,
            progress=None if quiet else report,
        )
        if result.resumed:
            typer.echo(f"resumed after {_count(result.resumed, 'recorded generation')}", err=True)
        best = result.best
        if best is None:
            summary = "no candidate"
        else:
            value = "-" if best.score.score is None else f"{best.score.score:.6g}"
            summary = (
                f"best ({best.score.status}) {value} at generation {best.generation}, "
                f"candidate {best.index}"
            )
        typer.echo(
            f"{_count(len(result.generations), 'generation')}, "
            f"{_count(result.evaluations, 'evaluation')} in "
            f"{result.wall_time_s:.1f} s ({result.executor or 'nothing to run'}); {summary}; "
            f"files: {', '.join(str(f) for f in result.files)}"
        )
        if result.interrupted:
            command = resume_command(
                search, out, executor=executor, keep_logs=keep_logs, quiet=quiet
            )
            typer.echo(
                f"interrupted: {len(result.generations)} of {search.generations} generations "
                f"finished; continue with: {command}",
                err=True,
            )
            raise typer.Exit(130)


@app.command("plot-sweep", cls=PlainCommand)
def plot_sweep_command(
    out_dir: Annotated[Path, typer.Argument(help="folder written by musclerun sweep")],
    x: Annotated[
        str,
        typer.Option(
            "--x",
            metavar="KEY",
            help="swept key on the x axis: KEY, KEY[i] (a vector's component) or KEY|norm",
        ),
    ],
    metric: Annotated[
        list[str],
        typer.Option(
            metavar="COLUMN",
            help="summary.csv column, r_tri or survived (repeatable: stacked line plots)",
        ),
    ],
    y: Annotated[
        str | None,
        typer.Option(
            "--y",
            metavar="KEY",
            help="swept key on the y axis, e.g. neuron.w_y (none: a line plot)",
        ),
    ] = None,
    at: Annotated[
        list[str] | None,
        typer.Option(
            "--at",
            metavar="KEY=VALUE",
            help="draw only the runs with this swept value: a slice of a bigger sweep (repeatable)",
        ),
    ] = None,
    output: Annotated[
        Path | None, typer.Option("-o", "--output", help="figure path without suffix")
    ] = None,
    formats: FormatOption = "png",
) -> None:
    """Regime map of a metric over two swept keys, or a line over one (without --y).

    Means over seeds, with the min-max spread on a line; a true/false metric as the fraction
    of runs; the Hopf line where it applies."""
    with user_errors():
        from musclerun.paths import parse_formats
        from musclerun.sweep import plot_sweep

        fmts = parse_formats(formats)
        files = plot_sweep(out_dir, x, y, metric, path=output, formats=fmts, at=at or ())
        for path in files:
            typer.echo(f"figure: {path}")


@app.command(cls=PlainCommand)
def compare(
    logs: Annotated[list[Path], typer.Argument(help="MCAP logs written by simulate or sweep")],
    from_s: Annotated[
        float | None, typer.Option("--from", help="window start (s) (default: 1/3 of each run)")
    ] = None,
    to_s: Annotated[float | None, typer.Option("--to", help="window end (s)")] = None,
    keys: Annotated[
        list[str] | None,
        typer.Option(
            "--keys",
            metavar="PATTERN",
            help="only the metrics matching a glob, r_* or pushes.0.* (repeatable, or a "
            "comma list)",
        ),
    ] = None,
    group_by: Annotated[
        str | None,
        typer.Option(
            "--group-by",
            metavar="KEY",
            help="one column per value of a swept or experiment key: mean +- std over its runs",
        ),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="print the table as JSON")] = False,
    as_csv: Annotated[bool, typer.Option("--csv", help="print the table as CSV")] = False,
) -> None:
    """Metrics of several logs side by side (a run and its control, or a sweep's runs
    grouped); a difference column for two; writes no file."""
    with user_errors():
        from musclerun.compare import compare_logs
        from musclerun.errors import ConfigError

        if as_json and as_csv:
            raise ConfigError("--json and --csv: choose one output format")
        result = compare_logs(logs, start_s=from_s, end_s=to_s, keys=keys, group_by=group_by)
        for name, notes in zip(result.logs, result.warnings, strict=True):
            for note in notes:
                typer.echo(f"warning: {name}: {note}", err=True)
        if as_json:
            typer.echo(result.to_json())
        elif as_csv:
            typer.echo(result.to_csv(), nl=False)
        else:
            typer.echo(result.to_table())


@app.command(cls=PlainCommand)
def examples(
    output: Annotated[
        Path, typer.Option("-o", "--output", help="folder to copy them into (made if missing)")
    ],
    force: Annotated[
        bool, typer.Option("--force", help="overwrite example files that are already there")
    ] = False,
) -> None:
    """Copy the bundled example models and experiments into DIR/models and DIR/experiments."""
    with user_errors():
        from musclerun.examples import copy_examples

        written = copy_examples(output, force=force)
    for path in written:
        typer.echo(f"wrote {path}")
    first = output / "experiments" / "hexapod_tripod.yaml"
    typer.echo(f"{_count(len(written), 'file')}; run one: musclerun simulate {first}")


def main() -> None:  # pragma: no cover - console entry point
    app()


if __name__ == "__main__":  # pragma: no cover
    main()
