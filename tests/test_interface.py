"""The one model interface: Case in, Result out, the same for every model."""

from __future__ import annotations

import ast
import json
import os
import stat
from pathlib import Path

import numpy as np
import pytest
from cli_helpers import run

import rollnip

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"




# ------------------------------------------------------------------- the case
def test_case_defaults_come_from_the_model_registry():
    lub, fem = rollnip.Case(), rollnip.Case(model="fem")
    assert (lub.cover, lub.extent) == ("sls", 0.25)
    assert (fem.cover, fem.extent) == ("viscoelastic", 0.45)
    assert rollnip.Case(model="fem").replace(model="lubrication").cover == "sls"


@pytest.mark.parametrize("kwargs, parameter", [
    ({"model": "fe"}, "model"),
    ({"cover": "elastic"}, "cover"),              # a 2D cover with the lubrication model
    ({"model": "fem", "cover": "sls"}, "cover"),
    ({"h0": "abc"}, "h0"),
    ({"ratio": True}, "ratio"),
    ({"es": -1.0}, "es"),
    ({"numerics": {"mesh": "fine"}}, "numerics.mesh"),   # mesh is a 2D option
    ({"model": "fem", "numerics": {"mesh": "huge"}}, "numerics.mesh"),
    ({"numerics": {"n_cells": 4.5}}, "numerics.n_cells"),
    ({"cover": "rigid", "h0": -1e-3}, "h0"),
    ({"h0": -0.03, "thickness": 0.05}, "h0"),     # the cover would pass through its core
])
def test_a_bad_case_is_refused_naming_the_field(kwargs, parameter):
    with pytest.raises(rollnip.InputError) as info:
        rollnip.Case(**kwargs)
    assert info.value.parameter == parameter


def test_replace_validates_and_names_unknown_fields():
    case = rollnip.Case()
    assert case.replace(h0=1e-3).h0 == 1e-3 and case.h0 == -2e-3
    with pytest.raises(rollnip.InputError, match="h00"):
        case.replace(h00=1.0)


def test_used_groups_leave_out_what_a_cover_ignores():
    assert "es" not in rollnip.Case(cover="rigid", h0=1e-3).groups()
    assert set(rollnip.Case(cover="spring").groups()) >= {"h0", "es"}
    assert "de" not in rollnip.Case(cover="spring").groups()
    assert "re" in rollnip.Case(model="fem").groups() and "re" not in rollnip.Case().groups()
    # Ca sets the meniscus of the film-split outlet, on every cover that takes one at a
    # finite Ca (the lubrication model's rigid, spring and sls covers; the 2D model's),
    # and nothing in a submerged nip
    split = {"outlet": "film-split"}
    for model, cover in (("lubrication", "rigid"), ("lubrication", "spring"),
                         ("lubrication", "sls"), ("fem", "rigid"), ("fem", "elastic")):
        case = rollnip.Case(model=model, cover=cover, h0=1e-3, ca=1.0, numerics=split)
        assert "ca" in case.used_groups and case.groups()["ca"] == 1.0, (model, cover)
        assert "ca" not in rollnip.Case(model=model, cover=cover, h0=1e-3).used_groups


def test_from_si_gives_the_groups_of_each_cover():
    si = dict(viscosity=0.05, speed_b=1.0, radius_b=0.1, gap=-4e-4, cover_thickness=0.005,
              ratio=0.3, relaxation_time=1e-3)
    spring = rollnip.Case.from_si(cover="spring", spring_stiffness=5e9, **si)
    assert spring.es == pytest.approx(0.05 / (5e9 * 0.01))
    assert spring.h0 == pytest.approx(-2e-3) and spring.de == pytest.approx(1e-2)
    fem = rollnip.Case.from_si(model="fem", shear_modulus=1e6, **si)
    # beta0 + beta1 = G / (1 - ratio/2) for Christensen's law
    assert fem.es == pytest.approx(0.05 / (1e6 / 0.85 * 0.1))
    assert fem.extent == 0.45  # the 2D model's domain unless the SI case gives one
    hard = rollnip.Case.from_si(model="fem", shore_a=60, **si)
    assert hard.es < fem.es  # Shore 60 is stiffer than 1 MPa shear... (about 1.3 MPa)
    many = rollnip.Case.from_si(model="fem", shear_modulus=1e6,
                                **{**si, "relaxation_time": [1e-4, 1e-2]})
    assert many.modes.n_modes == 2 and many.modes.times == pytest.approx((1e-3, 1e-1))
    assert "de" not in many.groups()
    with pytest.raises(rollnip.InputError, match="dimensional.visc"):
        rollnip.Case.from_si(visc=1.0, **{k: v for k, v in si.items() if k != "viscosity"})


def test_a_case_in_si_solved_at_a_load_reports_the_gap_it_found_in_metres():
    case = rollnip.Case.from_si(cover="spring", viscosity=0.05, speed_b=1.0, radius_b=0.1,
                                gap=-2e-4, spring_stiffness=5e9, cover_thickness=0.005)
    res = rollnip.solve(case, load=1000.0)
    si = res.si()
    assert si["gap"] == pytest.approx(2.0 * res.case.h0 * 0.1, rel=1e-14)
    assert res.case.h0 != case.h0  # the gap was found, not the one given
    assert si["load"] == pytest.approx(1000.0 * 0.05 * 1.0, rel=1e-9)


# ------------------------------------------------------------------ TOML edge
@pytest.mark.parametrize("text, parameter", [
    ('[model]\ncovr = "sls"\n', "model.covr"),
    ('[model]\nmesh = "fine"\n', "model.mesh"),
    ("[groups]\nh0 = \"abc\"\n", "groups.h0"),
    ("[groups]\nratio = false\n", "groups.ratio"),
    ("[groups]\nh0 = [1, 2]\n", "groups.h0"),
    ('[dimensional]\nviscosity = "abc"\n', "dimensional.viscosity"),
    ("[numerics]\nn_cells = 200.5\n", "numerics.n_cells"),
    ("[numerics]\nmesh = 3\n", "numerics.mesh"),
    ('[model]\nname = "fem"\n[numerics]\nmesh = "huge"\n', "numerics.mesh"),
    ("[modes]\nbeta0 = 0.5\nbetas = [0.2]\ntimes = [1e-2]\n", "modes"),  # lubrication
    ('[model]\nname = "fem"\n[modes]\nbeta0 = 0.5\nbetas = [0.2]\ntimes = [1e-2]\n',
     "modes.betas"),  # moduli must add up to 1
    ('[model]\nname = "fem"\n[modes]\nbeta0 = 0.5\nbetas = [0.5]\ntimes = [1e-2, 1]\n',
     "modes.betas"),
    ("[grid]\nh0 = \"1e-3:2e-3:3\"\n", "case [grid]"),  # a study table in rollnip solve
])
def test_every_toml_key_is_checked_and_named(tmp_path: Path, capsys, text, parameter):
    case = tmp_path / "case.toml"
    case.write_text(text)
    code, _, err = run(["solve", str(case)], capsys)
    assert code == 2 and f"error: {parameter}" in err and err.count("\n") == 1, err
    assert "Traceback" not in err


def test_a_file_that_is_not_utf8_is_one_line(tmp_path: Path, capsys):
    case = tmp_path / "case.toml"
    case.write_bytes(b"[groups]\nh0 = 1e-3 # \xff\xfe\n")
    code, _, err = run(["solve", str(case)], capsys)
    assert code == 2 and "UTF-8" in err and err.count("\n") == 1


def test_the_2d_mesh_is_set_from_a_toml_case(tmp_path: Path):
    case = tmp_path / "case.toml"
    case.write_text('[model]\nname = "fem"\ncover = "rigid"\n[groups]\nh0 = 1e-3\n'
                    '[numerics]\nmesh = "coarse"\n')
    assert rollnip.Case.from_toml(case).numerics["mesh"] == "coarse"


# ------------------------------------------------------------- one result type
def test_both_models_return_the_same_result_type_with_the_same_names():
    pytest.importorskip("jax")
    lub = rollnip.solve(rollnip.Case(cover="rigid", h0=1e-3))
    fem = rollnip.solve(rollnip.Case(model="fem", cover="rigid", h0=1e-3,
                                     numerics={"mesh": "coarse"}))
    assert type(lub) is type(fem) is rollnip.Result
    for res in (lub, fem):
        for name in ("q_star", "load", "p_max", "x_p_max", "h_min", "h0", "converged",
                     "newton_iterations"):
            assert name in res.summary()
        assert res.x.shape == res.p.shape == res.h.shape == res.deflection.shape
    # rigid rolls: the 2D model agrees with lubrication theory at a small gap
    assert fem.q_star == pytest.approx(lub.q_star, rel=5e-3)


def test_the_toml_case_through_the_cli_and_the_api_gives_the_same_numbers(capsys):
    path = EXAMPLES / "case_lubrication_si.toml"
    code, out, _ = run(["solve", str(path), "--json"], capsys)
    assert code == 0
    cli = json.loads(out)
    api = rollnip.solve(rollnip.Case.from_toml(path))
    assert cli["q_star"] == api.q_star and cli["load"] == api.load
    si = cli["si"]
    # Q = 2 q* V R; film thickness Q/(V_A + V_B); load W mu V
    assert si["flow_rate"] == pytest.approx(2 * api.q_star * 2.0 * 0.1)
    assert si["film_thickness"] == pytest.approx(si["flow_rate"] / 4.0)
    assert si["load"] == pytest.approx(api.load * 1.0 * 2.0)
    assert si["p_max"] == pytest.approx(api.p_max * 1.0 * 2.0 / 0.1)
    assert si["h_min"] == pytest.approx(api.h_min * 0.1)


def test_text_output_and_csv_headers_carry_si_units(tmp_path: Path, capsys):
    out = tmp_path / "r"
    code, text, _ = run(["solve", str(EXAMPLES / "case_lubrication_si.toml"), "--out",
                         str(out)], capsys)
    assert code == 0 and "results (SI):" in text and "m^2/s" in text
    header = (out / "profile.csv").read_text().splitlines()[0].split(",")
    assert header[:4] == ["x", "p", "h", "deflection"]
    assert "x [m]" in header and "p [Pa]" in header


def test_prescribed_load_reports_the_gap_it_found(capsys):
    code, out, _ = run(["solve", "--cover", "spring", "--load", "80", "--json"], capsys)
    data = json.loads(out)
    assert code == 0 and data["load"] == pytest.approx(80, rel=1e-8)
    assert data["h0"] != -2e-3 and data["groups"]["h0"] == data["h0"]


def test_fem_prescribed_load_reports_the_solved_gap(capsys):
    pytest.importorskip("jax")
    code, out, err = run(["solve", "--model", "fem", "--cover", "elastic", "--mesh", "coarse",
                          "--load", "1500", "--json"], capsys)
    assert code == 0, err
    data = json.loads(out)
    assert data["load"] == pytest.approx(1500, rel=1e-8) and data["h0"] != -2e-3


@pytest.mark.parametrize("args, parameter", [
    (["--load", "-5"], "load"),
    (["--load", "0"], "load"),
    (["--h0", "1e-3", "--mesh", "coarse"], "mesh"),          # a 2D option for lubrication
    (["--model", "fem", "--n-cells", "100"], "n_cells"),
    (["--h0", "1e-3,2e-3"], "h0"),
    (["--out", ""], "out"),
])
def test_bad_solve_flags_are_one_line_naming_the_parameter(capsys, args, parameter):
    code, _, err = run(["solve", *args], capsys)
    assert code == 2 and f"error: {parameter}" in err and err.count("\n") == 1, err


def test_flags_a_cover_does_not_use_get_a_notice(capsys):
    code, _, err = run(["solve", "--cover", "spring", "--de", "0.5", "--json"], capsys)
    assert code == 0 and "de has no effect" in err


def test_si_inputs_a_cover_does_not_use_get_a_notice(capsys, tmp_path):
    case = tmp_path / "si.toml"
    case.write_text("[model]\ncover = 'spring'\n[dimensional]\nviscosity = 0.05\n"
                    "speed_b = 1.0\nradius_b = 0.1\ngap = 2e-4\ncover_thickness = 0.005\n"
                    "spring_stiffness = 5e9\nrelaxation_time = 1e-3\n")
    code, _, err = run(["solve", str(case), "--json"], capsys)
    assert code == 0 and "dimensional.relaxation_time has no effect" in err
    assert err.count("has no effect") == 1  # the inputs the spring cover uses: none
    code, _, err = run(["solve", str(case), "--cover", "rigid", "--json"], capsys)
    assert code == 0 and "dimensional.spring_stiffness has no effect" in err
    assert "dimensional.cover_thickness has no effect" in err


def test_a_gap_given_with_a_load_gets_a_notice(capsys):
    code, out, err = run(["solve", "--cover", "spring", "--load", "80", "--h0", "1e-3",
                          "--json"], capsys)
    assert code == 0 and "with --load the gap is solved for" in err


def test_out_into_a_study_or_a_file_is_refused_before_any_work(tmp_path: Path, capsys):
    (tmp_path / "study").mkdir()
    (tmp_path / "study" / "study.json").write_text("{}")
    code, _, err = run(["solve", "--out", str(tmp_path / "study")], capsys)
    assert code == 2 and "error: out" in err
    (tmp_path / "file").write_text("")
    code, _, err = run(["solve", "--out", str(tmp_path / "file")], capsys)
    assert code == 2 and "not a directory" in err


def test_result_files_honour_the_umask(tmp_path: Path, capsys):
    old = os.umask(0o022)
    try:
        code, _, _ = run(["solve", "--cover", "rigid", "--h0", "1e-3", "--out",
                          str(tmp_path / "r")], capsys)
    finally:
        os.umask(old)
    assert code == 0
    for name in ("result.json", "profile.csv", "inputs.json"):
        assert stat.S_IMODE((tmp_path / "r" / name).stat().st_mode) == 0o644, name


def test_trace_returns_every_point_in_order_with_its_own_case():
    case = rollnip.Case(cover="sls")
    tr = rollnip.trace(case, "de", [1e-3, 1e-2, 1e-1])
    assert isinstance(tr, rollnip.Trace) and tr.completed
    assert [r.case.de for r in tr.results] == pytest.approx([1e-3, 1e-2, 1e-1])
    assert np.all(np.diff(tr.q_star) < 0)  # q* falls as De grows
    with pytest.raises(rollnip.InputError, match="parameter"):
        rollnip.trace(case, "extent", [0.2, 0.3])


def test_a_trace_that_stops_keeps_the_points_it_reached():
    case = rollnip.Case(cover="spring", es=1e-4, thickness=0.05, h0=2e-3)
    tr = rollnip.trace(case, "h0", np.linspace(2e-3, -2.4e-2, 14), raise_on_failure=False)
    assert not tr.completed and 0 < len(tr) < 14 and tr.message
    assert tr.reached == tr.values[len(tr) - 1]


def test_progress_lines_name_the_continuation_parameter():
    from rollnip.numerics import progress

    lines: list[str] = []
    with progress.report_to(lines.append, after=0.0):
        rollnip.trace(rollnip.Case(cover="sls", h0=2e-3), "h0", [2e-3, 1e-3, 0.0, -1e-3])
    assert lines and all(line.startswith("continuation: step") for line in lines)


# ------------------------------------------------------------------ the layout
def _imports(path: Path, package: str) -> set[str]:
    """Modules of the package that ``path`` imports at module level."""
    tree = ast.parse(path.read_text())
    parts = package.split(".")
    out = set()
    for node in tree.body:
        if isinstance(node, ast.ImportFrom) and node.level:
            base = parts[: len(parts) - node.level + 1]
            mod = ".".join(base + ([node.module] if node.module else []))
            names = [f"{mod}.{a.name}" for a in node.names] if not node.module else [mod]
            out.update(names)
        elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("rollnip"):
            out.add(str(node.module))
    return out


def test_the_package_has_no_import_cycles():
    src = ROOT / "src"
    modules = {}
    for path in (src / "rollnip").rglob("*.py"):
        rel = path.relative_to(src).with_suffix("")
        name = ".".join(rel.parts[:-1] if rel.name == "__init__" else rel.parts)
        package = name if rel.name == "__init__" else ".".join(rel.parts[:-1])
        modules[name] = (path, package)
    graph = {}
    for name, (path, package) in modules.items():
        deps = set()
        for imp in _imports(path, package):
            while imp and imp not in modules:
                imp = imp.rpartition(".")[0]
            if imp and imp != name and not name.startswith(imp + "."):
                deps.add(imp)
        graph[name] = deps
    # a package's __init__ may import its own submodules; a cycle is a module that
    # reaches itself through other modules' module-level imports
    state: dict[str, int] = {}
    cycle: list[str] = []

    def visit(node: str, stack: list[str]) -> bool:
        state[node] = 1
        for dep in graph[node]:
            if state.get(dep) == 1:
                cycle.extend(stack[stack.index(dep):] + [dep] if dep in stack else [dep])
                return True
            if dep not in state and visit(dep, [*stack, dep]):
                return True
        state[node] = 2
        return False

    for node in graph:
        if node not in state and visit(node, [node]):
            break
    assert not cycle, " -> ".join(cycle)


def test_an_si_case_missing_an_input_names_it(tmp_path: Path, capsys):
    case = tmp_path / "case.toml"
    case.write_text("[dimensional]\nviscosity = 1.0\n")
    code, _, err = run(["solve", str(case)], capsys)
    assert code == 2 and "dimensional.speed_b" in err and err.count("\n") == 1


def test_rigid_rolls_in_si_need_no_cover_thickness_and_a_cover_names_it(tmp_path: Path,
                                                                         capsys):
    si = dict(viscosity=1.0, speed_b=2.0, radius_b=0.1, gap=2e-4)
    rigid = rollnip.Case.from_si(cover="rigid", **si)
    assert rigid.h0 == pytest.approx(1e-3)
    groups = rollnip.solve(rollnip.Case(cover="rigid", h0=1e-3))
    assert rollnip.solve(rigid).q_star == pytest.approx(groups.q_star, rel=1e-12)
    case = tmp_path / "case.toml"
    case.write_text('[model]\ncover = "sls"\n[dimensional]\nviscosity = 1.0\nspeed_b = 2.0\n'
                    "radius_b = 0.1\ngap = -2e-4\nspring_stiffness = 2e8\n")
    code, _, err = run(["solve", str(case)], capsys)
    assert code == 2 and "error: cover_thickness" in err and err.count("\n") == 1
    with pytest.raises(rollnip.InputError, match="the 2D model's rubber cover needs its "
                                                 "thickness"):
        rollnip.Case.from_si(model="fem", cover="elastic", shear_modulus=1e6, **si)


def test_groups_given_over_si_inputs_are_said_to_replace_them(capsys):
    code, out, _ = run(["solve", str(EXAMPLES / "case_lubrication_si.toml"), "--h0", "-5e-4"],
                       capsys)
    assert code == 0 and "given as groups instead: h0" in out
    shipped = rollnip.Case.from_toml(EXAMPLES / "case_lubrication_si.toml")
    assert shipped.overridden_by_groups() == ()


def test_sweep_workers_that_cannot_be_used_are_refused_before_any_work(tmp_path, capsys):
    out = tmp_path / "s"
    code, _, err = run(["sweep", "--engine", "serial", "--workers", "2", "--h0", "1e-3",
                        "--out", str(out)], capsys)
    assert code == 2 and "error: workers" in err and not out.exists()


def test_a_study_spec_takes_the_domain_of_its_model_by_default():
    fem = rollnip.StudySpec(cover="viscoelastic", model="fem", grid={"h0": (1e-3,)})
    lub = rollnip.StudySpec(cover="sls", grid={"h0": (1e-3,)})
    assert (fem.base.extent, lub.base.extent) == (0.45, 0.25)


def test_a_mooney_rivlin_cover_runs_from_the_cli_and_toml_beside_neo_hookean(tmp_path, capsys):
    pytest.importorskip("jax")
    base = ["solve", "--model", "fem", "--cover", "elastic", "--mesh", "coarse", "--json"]
    code, out, err = run([*base, "--law", "mooney-rivlin", "--c10", "0.3", "--c01", "0.2"],
                         capsys)
    assert code == 0, err
    mr = json.loads(out)
    assert mr["law"] == {"name": "mooney-rivlin", "c10": 0.3, "c01": 0.2}
    assert "ratio" not in mr["groups"]
    code, out, _ = run([*base, "--law", "neo-hookean"], capsys)
    nh = json.loads(out)["q_star"]
    # Christensen's law at ratio 0 is neo-Hookean: the same discrete equations
    christensen = rollnip.solve(rollnip.Case(model="fem", cover="elastic", ratio=0.0,
                                             numerics={"mesh": "coarse"})).q_star
    assert nh == pytest.approx(christensen, rel=1e-9)
    # Mooney-Rivlin adds c01 (J^2 - 1), zero only on average per element: close, not equal
    assert mr["q_star"] == pytest.approx(nh, rel=2e-4) and mr["q_star"] != nh
    case = tmp_path / "mr.toml"
    case.write_text('[model]\nname = "fem"\ncover = "elastic"\nlaw = "mooney-rivlin"\n'
                    '[law]\nc10 = 0.3\nc01 = 0.2\n[numerics]\nmesh = "coarse"\n')
    assert rollnip.solve(rollnip.Case.from_toml(case)).q_star == pytest.approx(mr["q_star"])
    code, _, err = run(["solve", "--model", "fem", "--law", "mooney-rivlin", "--c10", "1",
                        "--c01", "1"], capsys)  # the default 2D cover is viscoelastic
    assert code == 2 and "error: law" in err


def test_a_range_gives_the_decimal_values_a_user_selects_by(tmp_path, capsys):
    from rollnip.studies import parse_values

    assert parse_values("h0", "4e-3:-2e-3:13")[9] == -5e-4
    out = tmp_path / "s"
    code, _, _ = run(["sweep", "--cover", "sls", "--h0", "4e-3:-2e-3:13", "--out", str(out),
                      "--no-progress"], capsys)
    assert code == 0
    ds = rollnip.open_study(out)
    assert float(ds["q_star"].sel(h0=-5e-4)) > 0
    assert ds.attrs["rollnip_version"] and ds.attrs["status_codes"]
