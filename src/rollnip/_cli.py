"""The ``rollnip`` command line: the stable scripting interface.

``rollnip solve``, ``rollnip sweep`` and ``rollnip demo``. Any error a user can cause
ends with one line on stderr naming the parameter, and exit code 2.
Heavy packages (matplotlib, the FEM stack) are imported only by the commands that
need them, so a lubrication job starts fast.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import click

from ._errors import RollnipError
from ._models import FEM_MESHES, MODELS
from ._params import SI_SOURCE
from ._version import __version__

COVER_CHOICES = tuple(dict.fromkeys(c for m in MODELS.values() for c in m.covers))
MODEL_CHOICES = tuple(MODELS)
OUTLET_CHOICES = ("submerged", "film-split")  # rollnip.lubrication.OUTLETS (loaded lazily)
#: the inlet pressure share (Result.inlet_pressure_share) above which `solve` notes it
INLET_NOTE = 0.01
#: the last mesh rebuild's change of the films and the tip (the 2D film split's
#: ``remesh_change``; rebuilt to 1e-5 when it settles) above which `solve` notes it
REMESH_NOTE = 1e-4

# CLI flag -> group name
GROUP_FLAGS = {
    "h0": "h0", "es": "es", "ratio": "ratio", "de": "de", "thickness": "thickness",
    "speed_ratio": "speed_ratio", "re": "re", "extent": "extent", "radius_ratio": "radius_ratio",
    "ca": "ca",
}


def group_options(func: Callable[..., Any]) -> Callable[..., Any]:
    """The dimensionless-group flags shared by ``solve`` and ``sweep``."""
    opts = [
        click.option("--h0", help="H0/R: half the clearance (< 0: interference). "
                                  "Default -2e-3."),
        click.option("--es", help="Elasticity number Es (thin-layer: Es_G). Default 1e-4."),
        click.option("--ratio", help="beta1/(beta0+beta1) (sls: K1/(K0+K1)). Default 0.3."),
        click.option("--de", help="Deborah number lambda V/R ('inf': elastic). Default 1e-2."),
        click.option("--thickness", help="Cover thickness L/R. Default 0.05."),
        click.option("--speed-ratio", "speed_ratio", help="S = V_A/V_B. Default 1."),
        click.option("--re", help="Reynolds number (2D model). Default 0."),
        click.option("--extent", help="Inlet and outlet at x = -X R and +X R. Default 0.25 "
                     "(lubrication models), 0.45 (--model fem)."),
        click.option("--radius-ratio", "radius_ratio", help="R_A/R_B. Default 1."),
        click.option("--ca", help="Capillary number mu V_B/sigma of the film-splitting "
                                  "meniscus with --outlet film-split: the 2D free surface "
                                  "(--model fem: needed, >= 0.01) or the lubrication "
                                  "meniscus (rigid, spring, sls; best at Ca <= 0.3). "
                                  "Default inf: no surface tension."),
    ]
    for opt in reversed(opts):
        func = opt(func)
    return func


def model_options(func: Callable[..., Any]) -> Callable[..., Any]:
    opts = [
        click.argument("case", required=False),
        click.option("--model", type=click.Choice(MODEL_CHOICES), default=None,
                     help="lubrication (Reynolds equation) or fem (2D). Default lubrication."),
        click.option("--cover", type=click.Choice(COVER_CHOICES), default=None,
                     help="Cover model. Lubrication: rigid, spring, sls (default), thin-layer, "
                          "layer; 2D: rigid, elastic, viscoelastic (default)."),
        click.option("--n-cells", "n_cells", type=int, default=None,
                     help="Lubrication grid cells (default 400)."),
        click.option("--outlet", type=click.Choice(OUTLET_CHOICES), default=None,
                     help="submerged (default: p = 0 at x = +X) or film-split: the liquid "
                          "leaves at a meniscus as a film on each roll (lubrication: Reynolds' "
                          "separation, Ca -> inf, or with --ca Ruschak's meniscus; --model "
                          "fem: the free surface at --ca, rigid rolls or a cover)."),
    ]
    for opt in reversed(opts):
        func = opt(func)
    return func


def _resolve(case: str | None, model: str | None, cover: str | None,
             flags: dict[str, str | None], n_cells: int | None, mesh: str | None,
             modes: str | None, *, grid: bool = False, max_points: int | None = None,
             outlet: str | None = None) -> tuple[Any, dict[str, list[float]]]:
    """The case of a command: the TOML file (if any) with the flags over it.

    Returns the :class:`rollnip.Case` at the first value of every group and the values
    of each group given (``grid``: lists and ranges allowed, and a TOML ``[grid]``). A
    range longer than the study limit (``max_points``, else the model's) is refused
    before its values are made.
    """
    from ._case import case_from_tables, read_case_file, read_modes
    from ._errors import InputError
    from .studies import parse_values
    from .studies._store import MAX_POINTS

    tables: dict[str, dict[str, Any]] = (read_case_file(case) if case else {})
    if tables.get("grid") and not grid:
        raise InputError("case [grid]", "a [grid] table belongs to a study: rollnip sweep")
    chosen = model or tables.get("model", {}).get("name", "lubrication")
    limit = max_points if max_points is not None else MAX_POINTS.get(
        chosen, min(MAX_POINTS.values()))
    values: dict[str, list[float]] = {k: parse_values(f"grid.{k}", v, limit)
                                      for k, v in tables.get("grid", {}).items()}
    for flag, name in GROUP_FLAGS.items():
        if flags.get(flag) is not None:
            values[name] = parse_values(name, flags[flag], limit,  # type: ignore[arg-type]
                                        one=not grid)
    if not grid:
        for name, vals in values.items():
            if len(vals) != 1:
                raise InputError(name, f"takes one value here, got {len(vals)} "
                                       "(a list or range is a study: rollnip sweep)")
    numerics: dict[str, Any] = {}
    if n_cells is not None:
        if chosen == "fem":
            raise InputError("n_cells", "sets the lubrication grid; the 2D model's mesh is "
                                        "--mesh coarse|default|fine")
        numerics["n_cells"] = n_cells
    if mesh is not None:
        if chosen != "fem":
            raise InputError("mesh", "sets the 2D model's mesh (--model fem); the "
                                     "lubrication grid is --n-cells")
        numerics["mesh"] = mesh
    if outlet is not None:
        numerics["outlet"] = outlet
    overrides: dict[str, Any] = {k: v[0] for k, v in values.items()}
    series = read_modes(modes, "modes") if modes is not None else None
    base = case_from_tables(tables, Path(case).parent if case else None, model=model,
                            cover=cover, numerics=numerics, modes=series, **overrides)
    return base, values


#: the group each SI input of a ``[dimensional]`` table sets: SI_SOURCE the other way
#: round, but Es, set by the cover's stiffness (viscosity, speed_b and radius_b scale
#: every group)
SI_GROUP = {**{key: group for group, key in SI_SOURCE.items() if group != "es"},
            "shear_modulus": "es", "shore_a": "es", "spring_stiffness": "es"}


def _inlet_note(share: float, extent: float, where: str = "") -> str:
    """The note for a synthetic inlet that cuts the nip off (``share`` above INLET_NOTE)."""
    return (f"rollnip: note: {where}the pressure at x = -0.9 X is {share:.1%} of p_max: the "
            f"synthetic inlet at x = -{extent:g} R cuts the nip off and q* depends on it "
            "about as much; give a larger --extent until this note goes (the share fell "
            "about 5x per doubling of X, measured)")


def _notices(case: Any, given: set[str]) -> list[str]:
    """One line for each input given (a flag, or an SI input of the case file) that this
    model and cover do not use."""
    from ._params import DimensionalCase

    named = {name: name for name in given}
    dim = case.dimensional
    if dim is not None:  # the SI inputs the file gave (those that differ from the defaults)
        blank = {f.name: f.default for f in dataclasses.fields(DimensionalCase)}
        for key, group in SI_GROUP.items():
            value = getattr(dim, key)
            if value is not None and value != blank.get(key) and group not in named:
                named[group] = f"dimensional.{key}"
    out = []
    for group, name in sorted(named.items(), key=lambda item: item[1]):
        if group in case.used_groups:
            continue
        spectrum = case.modes is not None and group in ("ratio", "de")
        if spectrum and name == "dimensional.relaxation_time":
            continue  # its times are the spectrum
        source = "" if name.startswith("dimensional.") else " (--modes)"
        why = (f"the relaxation spectrum{source} replaces it" if spectrum else
               f"the {case.model} model's {case.cover} cover does not use it")
        out.append(f"rollnip: note: {name} has no effect here ({why})")
    return out


def _prepare_out(out: str | None) -> Path | None:
    """The output directory of one result, checked before any work: writable (created if
    needed, :func:`rollnip._io.prepare_directory`), and not a study store."""
    if out is None:
        return None
    from ._errors import InputError
    from ._io import prepare_directory

    if out.strip() and (Path(out) / "study.json").exists():
        raise InputError("out", f"{out} is a study directory (rollnip sweep); choose another "
                                "directory for one result")
    return prepare_directory(out, "out")


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="rollnip")
def cli() -> None:
    """rollnip: flow rate, pressure and cover deformation of deformable roll-coating nips.

    Quantities are the dimensionless groups of the nip (lengths in R, pressure in
    mu V/R, q* = Q/(2 V R)); a TOML case file may give them in SI units instead.
    """


@cli.command()
@model_options
@group_options
@click.option("--load", type=float, default=None,
              help="Prescribed load per unit width W/(mu V) > 0: solve for H0 instead.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object on stdout.")
@click.option("--out", default=None,
              help="Directory for the result files (result.json, profile.csv, inputs.json, "
                   "pressure_gap.png; VTU for the 2D model).")
@click.option("--mesh", type=click.Choice(FEM_MESHES), default=None,
              help="Mesh of the 2D model (default: default).")
@click.option("--modes", default=None,
              help="2D viscoelastic cover: a TOML relaxation spectrum (beta0, betas relative "
                   "to the total, times as Deborah numbers) instead of --ratio/--de.")
@click.option("--law", type=click.Choice(["neo-hookean", "mooney-rivlin"]), default=None,
              help="2D elastic cover: a hyperelastic law instead of Christensen's (Es = "
                   "mu V/(G R), G = 2 (c10 + c01) its shear modulus).")
@click.option("--c10", type=float, default=None, help="Mooney-Rivlin c10 (relative).")
@click.option("--c01", type=float, default=None, help="Mooney-Rivlin c01 (relative).")
def solve(case: str | None, model: str | None, cover: str | None, n_cells: int | None,
          outlet: str | None, load: float | None, as_json: bool, out: str | None, mesh: str | None,
          modes: str | None, law: str | None, c10: float | None, c01: float | None,
          **flags: str | None) -> None:
    """Solve one nip (CASE: optional TOML case file; flags override it)."""
    from ._errors import InputError
    from ._models import solve as solve_case

    if load is not None and cover == "rigid":
        raise InputError("load", "rigid rolls: the gap sets the load; give --h0 instead")
    if load is not None and model == "fem" and outlet == "film-split":
        raise InputError("load", "the 2D film split solves at a given gap: give --h0, not "
                                 "--load")
    the_case, _ = _resolve(case, model, cover, flags, n_cells, mesh, modes, outlet=outlet)
    if law is not None or c10 is not None or c01 is not None:
        from ._case import make_law

        constants = {k: v for k, v in (("c10", c10), ("c01", c01)) if v is not None}
        the_case = the_case.replace(law=make_law(law or "mooney-rivlin", constants))
    for line in _notices(the_case, {k for k, v in flags.items() if v is not None}):
        click.echo(line, err=True)
    if load is not None and flags.get("h0") is not None:
        click.echo("rollnip: note: with --load the gap is solved for; --h0 only sets where "
                   "the search starts", err=True)
    existed = out is not None and Path(out).exists()
    directory = _prepare_out(out)
    try:
        with _progress_on_terminal():
            res = solve_case(the_case, load=load)
    except BaseException:
        if directory is not None and not existed and not any(directory.iterdir()):
            directory.rmdir()  # made for this run, still empty: no trace of a failed solve
        raise
    share = res.inlet_pressure_share
    if share > INLET_NOTE:
        click.echo(_inlet_note(share, res.case.params.extent), err=True)
    change = res.extras.get("remesh_change")
    if isinstance(change, float) and change > REMESH_NOTE:
        click.echo(f"rollnip: note: the mesh rebuilt around the meniscus still moved the films "
                   f"or the tip by {change:.1e} (relative) at its last rebuild: they are that "
                   "uncertain (a finer --mesh may settle them)", err=True)
    if directory is not None:
        res.write(directory, inputs={"command": "solve", "load": load, "case_file": case,
                                     "modes_file": modes})
    if as_json:
        from ._io import to_json

        click.echo(to_json(res.summary()))
    else:
        _print_case(res.case)
        _print_summary(res)
        if directory is not None:
            click.echo(f"files: {directory}")


def _progress_on_terminal() -> Any:
    """Progress lines on stderr while a solve runs, when stderr is a terminal."""
    from .numerics.progress import report_to

    if not sys.stderr.isatty():
        return contextlib.nullcontext()
    return report_to(lambda line: click.echo(f"\r{line}\033[K", err=True, nl=False),
                     after=2.0, done=lambda: click.echo("", err=True))


def _print_case(case: Any) -> None:
    if case.dimensional is not None:
        click.echo("inputs (SI):")
        for k, v in case.dimensional.as_dict().items():
            if v is not None:
                click.echo(f"  {k:18s} {_fmt(v)}")
        overridden = case.overridden_by_groups()
        if overridden:
            click.echo(f"  (given as groups instead: {', '.join(overridden)})")
    click.echo(f"model: {case.model}, {case.cover} cover")
    click.echo("groups:")
    for k, v in case.groups().items():
        click.echo(f"  {k:18s} {v:.6g}")
    spectrum = case.describe_modes()
    if spectrum is not None:
        click.echo(f"  {'relaxation modes':18s} {spectrum}")


def _fmt(v: Any) -> str:
    if isinstance(v, (tuple, list)):
        return ", ".join(f"{x:.6g}" for x in v)
    return f"{v:.6g}"


def _print_summary(res: Any) -> None:
    summary = res.summary()
    click.echo("results:")
    keys = ["q_star", "load", "p_max", "x_p_max", "h_min", "x_h_min", "h0",
            "newton_iterations"]
    if summary.get("outlet") == "film-split":  # the films a coater designs for
        keys[1:1] = ["film_a", "film_b", "x_meniscus"]
        if summary.get("p_min"):  # the 2D meniscus' sub-ambient loop
            keys[4:4] = ["p_min", "x_p_min"]
    for k in keys:
        v = summary[k]
        click.echo(f"  {k:18s} {v:.6g}" if isinstance(v, float) else f"  {k:18s} {v}")
    si = summary.get("si")
    if si:
        from ._result import SI_UNITS

        click.echo("results (SI):")
        for k, v in si.items():
            click.echo(f"  {k:18s} {v:.6g} {SI_UNITS[k]}")


@cli.command()
@model_options
@group_options
@click.option("--out", required=True,
              help="Study directory (a rerun resumes it): points/, sweep.nc, sweep.csv, PNGs.")
@click.option("--workers", type=int, default=None,
              help="Start a local Dask cluster of N workers (default: local processes).")
@click.option("--scheduler", default=None, help="Run on an existing Dask cluster: tcp://HOST:PORT.")
@click.option("--engine", type=click.Choice(["serial", "processes", "dask"]), default=None,
              help="serial, processes (default) or dask (implied by --workers/--scheduler).")
@click.option("--retry-failed", is_flag=True, help="Solve again the points that failed before.")
@click.option("--mesh", type=click.Choice(FEM_MESHES), default=None,
              help="Mesh of the 2D model (default: coarse in a study).")
@click.option("--progress/--no-progress", default=True,
              help="The study's size and cost, then a progress bar, on stderr.")
@click.option("--max-points", "max_points", type=int, default=None,
              help="Allow a grid of up to N points (default: 100000 for the lubrication "
                   "model, 2000 for the 2D model).")
def sweep(case: str | None, model: str | None, cover: str | None, n_cells: int | None,
          outlet: str | None, out: str, workers: int | None, scheduler: str | None,
          engine: str | None, retry_failed: bool, mesh: str | None, progress: bool,
          max_points: int | None, **flags: str | None) -> None:
    """Sweep a grid of groups: each flag takes a value, a list a,b,c or a range START:STOP:N.

    The grid is the product; branches along H0 (or the first swept group) are solved by
    continuation, in parallel. CASE may be a TOML study file with a [grid] table.
    START:STOP:N:log gives N log-spaced values. A grid larger than 100000 points
    (lubrication) or 2000 (2D model) is refused unless --max-points allows it; with
    --progress (the default) one line first says how many points and about how long.

    Ctrl-C or SIGTERM stops the workers and keeps the finished points (the same command
    again resumes); the exit code is then 130 (SIGINT) or 143 (SIGTERM).
    """
    from ._errors import ConvergenceError, InputError
    from ._kernel_cache import holds_executables
    from ._models import check_memory
    from .studies import StudySpec, run_study
    from .studies._store import (
        DASK_LOCAL_START,
        FEM_COMPILE,
        StudyInterrupted,
        check_grid,
        check_scheduler,
        cost_line,
        grid_shape,
    )

    if max_points is not None and max_points < 1:
        raise InputError("max_points", f"must be >= 1, got {max_points}")
    if scheduler is not None:  # before anything is written
        scheduler = check_scheduler(scheduler)
    base, values = _resolve(case, model, cover, flags, n_cells, mesh, None, grid=True,
                            max_points=max_points, outlet=outlet)
    if base.model == "fem" and "mesh" not in base.numerics:  # studies default to coarse
        base = base.replace(numerics={**base.numerics, "mesh": "coarse"})
    if base.modes is not None:
        raise InputError("modes", "a study sweeps ratio and De; a relaxation spectrum is for "
                                  "rollnip solve")
    grid = {k: tuple(v) for k, v in values.items() if len(v) > 1 or k == "h0"}
    if engine is None:
        engine = "dask" if (workers is not None or scheduler is not None) else "processes"
    if engine != "dask" and scheduler is not None:
        raise InputError("scheduler", "needs --engine dask (or leave --engine out)")
    if workers is not None:
        if engine == "serial":
            raise InputError("workers", "the serial engine runs in this process; leave out "
                                        "--workers or choose --engine processes or dask")
        if scheduler is not None:
            raise InputError("workers", "a remote scheduler has its own workers; leave out "
                                        "--workers")
        cores = os.cpu_count() or 1
        if workers > cores:
            click.echo(f"rollnip: note: --workers {workers} is more than the {cores} cores "
                       f"here; using {cores}", err=True)
            workers = cores
    processes = (1 if engine == "serial" or scheduler is not None else
                 workers or (os.cpu_count() or 1) if engine == "processes" else workers or 2)
    # the size before any work: the number of points, memory
    check_grid(base.model, str(base.cover), base.numerics, grid, processes, max_points)
    if base.model == "lubrication":
        check_memory(int(base.numerics.get("n_cells", 400)), str(base.cover), processes)
    spec = StudySpec(cover=str(base.cover), grid=grid, base=base.params, model=base.model,
                     numerics=dict(base.numerics))
    points, branches, _ = grid_shape(grid, MODELS[base.model].continuable)

    def on_start(todo: int, todo_branches: int) -> None:
        # once the store is checked (a refusal is one line): the notices, the cost
        for line in _notices(base, set(values)):
            click.echo(line, err=True)
        if progress:
            shown = min(processes, todo_branches)
            local_dask = engine == "dask" and scheduler is None
            compiling = FEM_COMPILE if base.model == "fem" and not holds_executables() \
                else 0.0
            cost = cost_line(base.model, str(base.cover), base.numerics, points, branches,
                             todo, todo_branches, processes,
                             DASK_LOCAL_START if local_dask else 0.0, compiling)
            where = "Dask workers" if engine == "dask" else "processes"
            click.echo(f"rollnip: {cost}" + (f" on {shown} {where}" if shown > 1 else ""),
                       err=True)

    try:
        res = run_study(spec, Path(out), engine=engine, workers=workers, scheduler=scheduler,
                        retry_failed=retry_failed, progress=progress, on_start=on_start)
    except StudyInterrupted as exc:
        click.echo(f"rollnip: {exc}", err=True)
        sys.exit(exc.exit_code)
    failed_now = res.computed - res.solved
    stored = res.skipped - res.skipped_failed
    click.echo(f"{res.done} of {res.total} points done ({res.solved} solved now, "
               + (f"{failed_now} failed now, " if failed_now else "")
               + f"{stored} already stored"
               + (f", {res.skipped_failed} failed before (--retry-failed tries them again)"
                  if res.skipped_failed else "")
               + f") in {res.wall_time:.2f} s; study in {out}")
    if res.inlet_share is not None and res.inlet_share[0] > INLET_NOTE:
        share, k = res.inlet_share
        point = spec.case(k)
        at = ", ".join(f"{name} = {getattr(point, name):g}" for name in spec.grid)
        click.echo(_inlet_note(share, point.params.extent, f"at point {k} ({at}), the "
                               "largest share of the study: "), err=True)
    if res.failed:
        first = min(res.failures)
        raise ConvergenceError(f"{res.failed} of {res.total} point"
                               f"{'s' if res.total != 1 else ''} failed (each point stored in "
                               f"{out}, a failed one with why); "
                               f"first failure, point {first}: {res.failures[first]}")


@cli.command()
@click.argument("study")
def plot(study: str) -> None:
    """Draw q*, load and peak pressure (curves or maps) of a stored study."""
    from .studies import StudyStore, write_tables

    files = write_tables(StudyStore(study), plot=True, quantities=("q_star", "load", "p_max"))
    if not files:
        from ._errors import StoreError

        raise StoreError(f"study: {study} holds no finished point yet")
    for key, path in files.items():
        if key.startswith("plot_"):
            click.echo(str(path))


@cli.command()
@click.option("--out", default="rollnip-demo",
              show_default=True, help="Directory for the plot and the results.")
def demo(out: str) -> None:
    """The reference paper's base case: H0/R = -2e-3, Es = 1e-4, ratio 0.3, De = 1e-2."""
    from ._demo import run_demo

    directory = _prepare_out(out)  # writable before the solve (several seconds)
    assert directory is not None
    run_demo(directory, echo=click.echo)


@cli.command(short_help="Recompute the paper's Figs. 5-9 and the other figures (PNG + CSV).")
@click.option("--out", default="rollnip-figures",
              show_default=True, help="Directory for the PNGs and their CSV data.")
@click.option("--model", type=click.Choice(MODEL_CHOICES), default="fem", show_default=True,
              help="fem: the paper's 2D model; lubrication: the fast sls stand-in.")
@click.option("--mesh", type=click.Choice(["coarse", "default", "fine"]), default="coarse",
              show_default=True, help="Mesh of the 2D model.")
@click.option("--only", default=None,
              help="Comma-separated subset of fig5,fig6,fig7,fig8,fig9,models,films,meniscus "
                   "(fig6, meniscus: 2D model only).")
def figures(out: str, model: str, mesh: str, only: str | None) -> None:
    """Recompute the reference paper's Figs. 5-9, the cross-model view, the films of a
    forward roll coater and (2D model) the free film-splitting meniscus (PNG + CSV)."""
    from ._figures import figure_case, make_figures, select_figures

    which = select_figures(model, only)
    directory = _prepare_out(out)  # writable before any figure is computed
    assert directory is not None
    make_figures(directory, figure_case(model, mesh), which=which, echo=click.echo)


#: click's "no arguments: show the help" (click >= 8.2), which is not an error line
_NO_ARGS: Any = getattr(click.exceptions, "NoArgsIsHelpError", ())


def _exit_on_interrupt(signum: int, frame: Any) -> None:
    """Ctrl-C in a command process: stop at once with one line. (A KeyboardInterrupt
    raised inside a native callback, such as JAX's garbage-collection hook, would be
    swallowed and the solve would run on.) Files already written are complete (atomic
    writes); a sweep installs its own handler, which stops its workers and keeps the
    store resumable."""
    click.echo("rollnip: interrupted", err=True)
    os._exit(130)


def main(argv: list[str] | None = None) -> None:
    """Entry point: run the CLI; a user error is one line on stderr and exit code 2.

    Run as the ``rollnip`` command (``argv`` None), Ctrl-C ends the process at once
    with exit code 130 (:func:`_exit_on_interrupt`).
    """
    import signal
    import threading

    previous = None
    if argv is None and threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGINT, _exit_on_interrupt)
    try:
        _run(argv)
    finally:
        if previous is not None:
            signal.signal(signal.SIGINT, previous)


def _run(argv: list[str] | None) -> None:
    try:
        cli.main(args=argv, prog_name="rollnip", standalone_mode=False)
    except click.exceptions.Abort:  # click's form of Ctrl-C
        click.echo("rollnip: interrupted", err=True)
        sys.exit(130)
    except _NO_ARGS as exc:  # plain ``rollnip``: the help text
        exc.show()
        sys.exit(2)
    except click.ClickException as exc:  # a usage error: one line too, naming the option
        message = " ".join(exc.format_message().split())
        ctx = getattr(exc, "ctx", None)
        hint = f" (see '{ctx.command_path} -h')" if ctx is not None else ""
        click.echo(f"rollnip: error: {message}{hint}", err=True)
        sys.exit(2)
    except RollnipError as exc:
        click.echo(f"rollnip: error: {exc}", err=True)
        sys.exit(2)
    except KeyboardInterrupt:
        click.echo("rollnip: interrupted", err=True)
        sys.exit(130)


if __name__ == "__main__":  # pragma: no cover
    main()
