"""The ``rollnip`` command line: the stable scripting interface.

``rollnip solve``, ``rollnip sweep`` and ``rollnip demo``. Any error a user can cause
ends with one line on stderr naming the parameter, and exit code 2.
Heavy packages (matplotlib, the FEM stack) are imported only by the commands that
need them, so a lubrication job starts fast.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import click

from ._errors import RollnipError
from ._version import __version__

COVER_CHOICES = ("rigid", "spring", "sls", "thin-layer", "elastic", "viscoelastic")
MODEL_CHOICES = ("lubrication", "fem")

# CLI flag -> group name
GROUP_FLAGS = {
    "h0": "h0", "es": "es", "ratio": "ratio", "de": "de", "thickness": "thickness",
    "speed_ratio": "speed_ratio", "re": "re", "extent": "extent", "radius_ratio": "radius_ratio",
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
                     "(lubrication models), 0.3 (--model fem)."),
        click.option("--radius-ratio", "radius_ratio", help="R_A/R_B. Default 1."),
    ]
    for opt in reversed(opts):
        func = opt(func)
    return func


def model_options(func: Callable[..., Any]) -> Callable[..., Any]:
    opts = [
        click.argument("case", required=False, type=click.Path(dir_okay=False)),
        click.option("--model", type=click.Choice(MODEL_CHOICES), default=None,
                     help="lubrication (Reynolds equation) or fem (2D). Default lubrication."),
        click.option("--cover", type=click.Choice(COVER_CHOICES), default=None,
                     help="Cover model. Default sls."),
        click.option("--n-cells", "n_cells", type=int, default=None,
                     help="Lubrication grid cells (default 400)."),
    ]
    for opt in reversed(opts):
        func = opt(func)
    return func


def _resolve(case: str | None, model: str | None, cover: str | None,
             flags: dict[str, str | None], n_cells: int | None
             ) -> tuple[str, str, dict[str, str | float], Any, dict[str, Any]]:
    """Merge the case file and the flags (flags win): model, cover, group values, the
    dimensional case if any, numerics."""
    from ._io import groups_from_case, read_case

    data = read_case(case) if case else {"model": {}, "groups": {}, "dimensional": {},
                                         "numerics": {}}
    model = model or data["model"].get("name", "lubrication")
    cover = cover or data["model"].get("cover", "sls")
    if model not in MODEL_CHOICES:
        raise click.BadParameter(f"unknown model {model!r}", param_hint="model")
    if cover not in COVER_CHOICES:
        raise click.BadParameter(f"unknown cover {cover!r}", param_hint="cover")
    groups, dim = groups_from_case(data, cover)
    values: dict[str, str | float] = dict(groups)
    values.update(data.get("grid", {}))
    for flag, name in GROUP_FLAGS.items():
        if flags.get(flag) is not None:
            values[name] = flags[flag]  # type: ignore[assignment]
    numerics = dict(data["numerics"])
    if n_cells is not None:
        numerics["n_cells"] = n_cells
    return model, cover, values, dim, numerics


def _lubrication_options(numerics: dict[str, Any]) -> Any:
    from ._errors import InputError
    from .lubrication import LubricationOptions

    known = {"n_cells", "grading", "gap_shape"}
    bad = set(numerics) - known
    if bad:
        raise InputError(f"numerics.{sorted(bad)[0]}",
                         f"unknown option; known: {', '.join(sorted(known))}")
    return LubricationOptions(**numerics)


def _lubrication_cover(cover: str) -> str:
    from ._errors import InputError

    if cover in ("elastic", "viscoelastic"):
        raise InputError("cover", f"the {cover} cover belongs to the 2D model (--model fem); "
                                  "the lubrication covers are rigid, spring, sls, thin-layer")
    return cover


def _single(name: str, value: str | float) -> float:
    from .studies import parse_values

    v = parse_values(name, value)
    if len(v) != 1:
        from ._errors import InputError

        raise InputError(name, f"takes one value here, got {len(v)} (use rollnip sweep)")
    return v[0]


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
              help="Prescribed load per unit width W/(mu V): solve for H0 instead.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object on stdout.")
@click.option("--out", type=click.Path(file_okay=False), default=None,
              help="Directory for the result files (summary, profiles, inputs, plot).")
@click.option("--mesh", type=click.Choice(["coarse", "default", "fine"]), default="default",
              help="Mesh of the 2D model.")
@click.option("--modes", type=click.Path(dir_okay=False), default=None,
              help="2D viscoelastic cover: a TOML relaxation spectrum (beta0, betas relative, "
                   "times as Deborah numbers) instead of --ratio/--de.")
def solve(case: str | None, model: str | None, cover: str | None, n_cells: int | None,
          load: float | None, as_json: bool, out: str | None, mesh: str, modes: str | None,
          **flags: str | None) -> None:
    """Solve one nip (CASE: optional TOML case file; flags override it)."""
    model, cover, values, dim, numerics = _resolve(case, model, cover, flags, n_cells)
    if model == "fem":
        _solve_fem(cover, values, load, as_json, out, mesh, numerics, modes)
        return
    if modes is not None:
        from ._errors import InputError

        raise InputError("modes", "a relaxation spectrum needs the 2D model (--model fem)")
    from ._params import NipParameters
    from .lubrication import solve_for_load, solve_lubrication

    cover = _lubrication_cover(cover)
    params = NipParameters(**{k: _single(k, v) for k, v in values.items()})
    options = _lubrication_options(numerics)
    if load is not None:
        res = solve_for_load(params, cover, load, options=options)
    else:
        res = solve_lubrication(params, cover, options)
    if not res.converged:
        from ._errors import ConvergenceError

        raise ConvergenceError(f"Newton did not converge: {res.newton.message}")
    summary = res.summary()
    if out is not None:
        _write_solve(Path(out), res, summary, cover, dim, numerics, load)
    if as_json:
        from ._io import to_json

        click.echo(to_json(summary))
    else:
        _print_case(res.params, dim)
        _print_summary(summary)


def _write_solve(out: Path, res: Any, summary: dict[str, Any], cover: str, dim: Any,
                 numerics: dict[str, Any], load: float | None) -> None:
    from ._io import atomic_write_text, csv_text, to_json, write_inputs
    from ._plotting import plot_pressure_and_gap

    write_inputs(out, {"command": "solve", "model": "lubrication", "cover": cover,
                       "groups": res.params.as_dict(), "load": load,
                       "dimensional": dim.as_dict() if dim else None, "numerics": numerics})
    atomic_write_text(out / "result.json", to_json(summary) + "\n")
    atomic_write_text(out / "profile.csv", csv_text({"x": res.x, "p": res.p, "h": res.h,
                                                     "d": res.d}))
    plot_pressure_and_gap([res], out / "pressure_gap.png",
                          title=f"lubrication, {cover} cover, H0/R = {res.params.h0:g}")


FEM_EXTENT = 0.3  # the 2D model's default domain (q* within ~0.5% of extent 0.5 at the base case)


def _solve_fem(cover: str, values: dict[str, str | float], load: float | None, as_json: bool,
               out: str | None, mesh: str, numerics: dict[str, Any],
               modes: str | None = None) -> None:
    """The 2D model: rigid rolls (Navier-Stokes only), or the coupled nip with an
    elastic or viscoelastic Christensen cover."""
    from ._errors import InputError
    from ._params import NipParameters

    if cover in ("spring", "sls", "thin-layer"):
        raise InputError("cover", f"the {cover} cover is a lubrication model (--model "
                                  "lubrication); the 2D covers are rigid, elastic, viscoelastic")
    if numerics:
        raise InputError(f"numerics.{sorted(numerics)[0]}", "the 2D model takes --mesh only")
    values = {"extent": FEM_EXTENT, **values}
    params = NipParameters(**{k: _single(k, v) for k, v in values.items()})
    if cover == "rigid":
        if load is not None:
            raise InputError("load", "rigid rolls: the gap sets the load; give --h0")
        if params.h0 <= 0.0:
            raise InputError("h0", f"rigid rolls cannot interfere: H0/R = {params.h0:g} "
                                   "must be > 0")
        from .fem import solve_rigid_fem

        rigid = solve_rigid_fem(params.h0, params.extent, re=params.re,
                                speed_ratio=params.speed_ratio, radius_a=params.radius_ratio,
                                mesh=mesh)
        summary = rigid.summary()
        profile = {"x": rigid.x_wall, "p": rigid.p_wall}
        write_vtu: Any = lambda prefix: rigid.write_vtu(f"{prefix}_liquid.vtu")  # noqa: E731
        plotted = None
    else:
        if params.radius_ratio != 1.0:
            raise InputError("radius_ratio", "the coupled 2D model has equal radii for now")
        from .lubrication import check_cover_can_absorb

        check_cover_can_absorb(params, cover)  # 2 H0 must stay below the cover thickness
        from . import ehl

        material = None
        if modes is not None:
            material = _read_modes(modes)
        de = None if cover == "elastic" else params.de
        kwargs: dict[str, Any] = dict(cover=cover, extent=params.extent, re=params.re,
                                      speed_ratio=params.speed_ratio, mesh=mesh,
                                      modes=material)
        if load is not None:
            nip = ehl.solve_for_load(load, params.es, params.ratio, de, params.thickness,
                                     h0_guess=params.h0, **kwargs)
        else:
            nip = ehl.solve_nip(params.h0, params.es, params.ratio, de, params.thickness,
                                **kwargs)
        summary = nip.summary()
        profile = {"x": nip.x, "p": nip.pressure, "h": nip.film,
                   "surface_normal_displacement": nip.surface_normal_displacement}
        write_vtu = nip.write_vtu
        plotted = _NipProfile(nip, f"2D, {cover} cover")
    if out is not None:
        from ._io import atomic_write_text, csv_text, to_json, write_inputs

        directory = Path(out)
        write_inputs(directory, {"command": "solve", "model": "fem", "cover": cover,
                                 "groups": params.as_dict(), "mesh": mesh, "load": load,
                                 "modes": modes})
        atomic_write_text(directory / "result.json", to_json(summary) + "\n")
        atomic_write_text(directory / "profile.csv", csv_text(profile))
        write_vtu(str(directory / "nip"))
        if plotted is not None:
            from ._plotting import plot_pressure_and_gap

            plot_pressure_and_gap([plotted], directory / "pressure_gap.png",
                                  title=f"2D model, {cover} cover, H0/R = {summary['h0']:g}")
    if as_json:
        from ._io import to_json

        click.echo(to_json(summary))
    else:
        _print_case(params, None)
        _print_summary(summary)


def _read_modes(path: str) -> Any:
    """A relaxation spectrum from TOML: beta0, betas, times at the top level or in a
    [cover.material] table (dimensionless: moduli relative, times as Deborah numbers)."""
    import tomllib

    from ._errors import InputError
    from .cover import prony_from_toml

    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise InputError("modes", f"cannot read {path}: {exc}") from None
    table = data if "beta0" in data else data.get("cover", {}).get("material", data)
    try:
        return prony_from_toml(table)
    except InputError as exc:
        raise InputError("modes", f"{path}: {exc}") from None


class _NipProfile:
    """A 2D result seen as a pressure/film profile (for the plots)."""

    def __init__(self, nip: Any, label: str) -> None:
        self.label, self.cover = label, nip.cover
        self.x, self.p, self.h, self.q_star = nip.x, nip.pressure, nip.film, nip.q_star


def _print_case(params: Any, dim: Any) -> None:
    if dim is not None:
        click.echo("inputs (SI):")
        for k, v in dim.as_dict().items():
            if v is not None:
                click.echo(f"  {k:18s} {v:.6g}")
    click.echo("groups:")
    for k, v in params.as_dict().items():
        click.echo(f"  {k:18s} {v:.6g}")


def _print_summary(summary: dict[str, Any]) -> None:
    click.echo("results:")
    for k in ("q_star", "load", "p_max", "x_p_max", "h_min", "x_h_min", "newton_iterations"):
        v = summary[k]
        click.echo(f"  {k:18s} {v:.6g}" if isinstance(v, float) else f"  {k:18s} {v}")


@cli.command()
@model_options
@group_options
@click.option("--out", type=click.Path(file_okay=False), required=True,
              help="Study directory (a rerun resumes it): points/, sweep.nc, sweep.csv, PNGs.")
@click.option("--workers", type=int, default=None,
              help="Start a local Dask cluster of N workers (default: local processes).")
@click.option("--scheduler", default=None, help="Run on an existing Dask cluster: tcp://HOST:PORT.")
@click.option("--engine", type=click.Choice(["serial", "processes", "dask"]), default=None,
              help="serial, processes (default) or dask (implied by --workers/--scheduler).")
@click.option("--retry-failed", is_flag=True, help="Solve again the points that failed before.")
@click.option("--mesh", type=click.Choice(["coarse", "default", "fine"]), default="coarse",
              show_default=True, help="Mesh of the 2D model.")
@click.option("--progress/--no-progress", default=True, help="Progress bar on stderr.")
def sweep(case: str | None, model: str | None, cover: str | None, n_cells: int | None,
          out: str, workers: int | None, scheduler: str | None, engine: str | None,
          retry_failed: bool, mesh: str, progress: bool, **flags: str | None) -> None:
    """Sweep a grid of groups: each flag takes a value, a list a,b,c or a range START:STOP:N.

    The grid is the product; branches along H0 (or the first swept group) are solved by
    continuation, in parallel. CASE may be a TOML study file with a [grid] table.
    """
    from ._errors import ConvergenceError, InputError
    from ._params import NipParameters
    from .studies import StudySpec, parse_values, run_study

    model, cover, values, dim, numerics = _resolve(case, model, cover, flags, n_cells)
    if model == "fem":
        if cover not in ("elastic", "viscoelastic"):
            raise InputError("cover", "studies of the 2D model take the elastic or "
                                      "viscoelastic cover")
        values = {"extent": FEM_EXTENT, **values}
        numerics = {"mesh": mesh, **numerics}
    else:
        cover = _lubrication_cover(cover)
        _lubrication_options(numerics)  # check the numerics before any work
    grid = {k: parse_values(k, v) for k, v in values.items()}
    base = NipParameters(**{k: v[0] for k, v in grid.items()})
    spec = StudySpec(cover=cover, grid={k: tuple(v) for k, v in grid.items() if len(v) > 1
                                        or k == "h0"}, base=base, model=model,
                     numerics=numerics)
    if engine is None:
        engine = "dask" if (workers is not None or scheduler) else "processes"
    if engine != "dask" and scheduler:
        raise InputError("scheduler", "needs --engine dask (or leave --engine out)")
    res = run_study(spec, Path(out), engine=engine, workers=workers, scheduler=scheduler,
                    retry_failed=retry_failed, progress=progress)
    click.echo(f"{res.done} of {res.total} points done ({res.computed} computed now, "
               f"{res.skipped} already stored) in {res.wall_time:.2f} s; study in {out}")
    if res.failed:
        first = min(res.failures)
        raise ConvergenceError(f"{res.failed} points failed ({res.done} points kept in {out}); "
                               f"first failure, point {first}: {res.failures[first]}")


@cli.command()
@click.argument("study", type=click.Path(file_okay=False))
def plot(study: str) -> None:
    """Draw q*, load and peak pressure (curves or maps) of a stored study."""
    from .studies import StudyStore, write_tables

    files = write_tables(StudyStore(study), plot=True, quantities=("q_star", "load", "p_max"))
    if not files:
        from ._errors import StoreError

        raise StoreError(f"{study} holds no finished point yet")
    for key, path in files.items():
        if key.startswith("plot_"):
            click.echo(str(path))


@cli.command()
@click.option("--out", type=click.Path(file_okay=False), default="rollnip-demo",
              show_default=True, help="Directory for the plot and the results.")
def demo(out: str) -> None:
    """The reference paper's base case: H0/R = -2e-3, Es = 1e-4, ratio 0.3, De = 1e-2."""
    from ._demo import run_demo

    run_demo(Path(out), echo=click.echo)


@cli.command()
@click.option("--out", type=click.Path(file_okay=False), default="rollnip-figures",
              show_default=True, help="Directory for the PNGs and their CSV data.")
@click.option("--model", type=click.Choice(MODEL_CHOICES), default="fem", show_default=True,
              help="fem: the paper's 2D model; lubrication: the fast sls stand-in.")
@click.option("--mesh", type=click.Choice(["coarse", "default", "fine"]), default="coarse",
              show_default=True, help="Mesh of the 2D model.")
@click.option("--only", default=None,
              help="Lubrication model: comma-separated subset of fig5,fig7,fig8,fig9,models.")
def figures(out: str, model: str, mesh: str, only: str | None) -> None:
    """Recompute the reference paper's Figs. 5-9 and the cross-model view (PNG + CSV)."""
    from ._errors import InputError
    from ._figures import FIGURES, make_fem_figures, make_figures

    if model == "fem":
        if only is not None:
            raise InputError("only", "selects lubrication figures (--model lubrication)")
        make_fem_figures(Path(out), mesh=mesh, echo=click.echo)
        return
    which = FIGURES if only is None else tuple(w.strip() for w in only.split(",") if w)
    bad = [w for w in which if w not in FIGURES]
    if bad:
        raise InputError("only", f"unknown figure {bad[0]!r}; choose from {', '.join(FIGURES)}")
    make_figures(Path(out), which=which, echo=click.echo)


def main(argv: list[str] | None = None) -> None:
    """Entry point: run the CLI; a user error is one line on stderr and exit code 2."""
    try:
        cli.main(args=argv, prog_name="rollnip", standalone_mode=False)
    except click.exceptions.Abort:
        click.echo("rollnip: aborted", err=True)
        sys.exit(130)
    except click.ClickException as exc:
        exc.show()
        sys.exit(2)
    except RollnipError as exc:
        click.echo(f"rollnip: error: {exc}", err=True)
        sys.exit(2)
    except KeyboardInterrupt:
        click.echo("rollnip: interrupted", err=True)
        sys.exit(130)


if __name__ == "__main__":  # pragma: no cover
    main()
