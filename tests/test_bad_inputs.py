"""A table of inputs a user can get wrong, through the CLI in process: flags, TOML case
files, spectrum files and study directories. Each ends with exactly one line on stderr
that names the parameter, exit code 2, no traceback, and leaves a study store as it was.
Also: a sweep never starts more worker processes than ``--workers``."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from cli_helpers import run

from rollnip import StudyStore
from rollnip._cli import main

LINUX = sys.platform.startswith("linux")
ROOT = hasattr(os, "geteuid") and os.geteuid() == 0

Build = Callable[[Path, Path], list[str]]  # (tmp_path, a finished study) -> arguments


def write(path: Path, text: str | bytes) -> Path:
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text)
    return path


def toml(text: str, command: str = "solve", *extra: str) -> Build:
    return lambda tmp, _: [command, str(write(tmp / "case.toml", text)), *extra]


def modes(text: str | bytes, *extra: str) -> Build:
    return lambda tmp, _: ["solve", "--model", "fem", "--cover", "viscoelastic", "--modes",
                           str(write(tmp / "modes.toml", text)), *extra]


def flags(*args: str) -> Build:
    return lambda tmp, _: list(args)


def a_file(tmp: Path) -> Path:
    return write(tmp / "a-file", "not a directory\n")


def store_copy(tmp: Path, study: Path, change: Callable[[Path], object] | None = None
               ) -> Path:
    """A copy of the finished study, changed by ``change``."""
    copy = tmp / "store"
    shutil.copytree(study, copy)
    if change is not None:
        change(copy)
    return copy


SWEEP = ["sweep", "--cover", "rigid", "--h0", "2e-3,1.5e-3,1e-3", "--engine", "serial",
         "--no-progress", "--out"]


def sweep_into(change: Callable[[Path], object]) -> Build:
    return lambda tmp, study: [*SWEEP, str(store_copy(tmp, study, change))]


def plot_of(change: Callable[[Path], object]) -> Build:
    return lambda tmp, study: ["plot", str(store_copy(tmp, study, change))]


def replace_dir(path: Path) -> None:
    path.unlink()
    path.mkdir()


def point_without(field: str) -> Callable[[Path], None]:
    def change(store: Path) -> None:
        import json

        path = store / "points" / "000001.npz"
        with np.load(path) as data:
            arrays = {k: data[k] for k in data.files}
        meta = json.loads(str(arrays["meta"]))
        del meta[field]
        arrays["meta"] = np.array(json.dumps(meta))
        with path.open("wb") as fh:
            np.savez(fh, **arrays)
    return change


def truncate_point(store: Path) -> None:
    path = store / "points" / "000000.npz"
    path.write_bytes(path.read_bytes()[:100])


def chmod_read_only(path: Path) -> Path:
    path.mkdir()
    path.chmod(0o555)
    return path


needs_linux = pytest.mark.skipif(not LINUX, reason="Linux's /proc")
not_root = pytest.mark.skipif(ROOT, reason="root writes into read-only directories")


# (id, the parameter the line must name, the arguments)
ROWS: list[tuple[str, str, Build] | Any] = [
    # -- flags of one nip
    ("h0-not-a-number", "h0", flags("solve", "--h0", "abc")),
    ("h0-nan", "h0", flags("solve", "--h0", "nan")),
    ("h0-inf", "h0", flags("solve", "--h0", "inf")),
    ("h0-half-the-radius", "h0", flags("solve", "--h0", "0.49")),
    ("h0-thick-film-lubrication", "h0", flags("solve", "--cover", "rigid", "--h0", "0.2",
                                              "--extent", "0.9")),
    ("h0-rigid-interference", "h0", flags("solve", "--cover", "rigid", "--h0", "-1e-3")),
    ("h0-rigid-subatomic", "h0", flags("solve", "--cover", "rigid", "--h0", "1e-300")),
    ("h0-thin-layer-subatomic", "h0", flags("solve", "--cover", "thin-layer", "--h0",
                                            "1e-300")),
    ("h0-2d-rigid-unresolved", "h0", flags("solve", "--model", "fem", "--cover", "rigid",
                                           "--h0", "1e-12")),
    ("h0-through-the-core", "h0", flags("solve", "--cover", "sls", "--h0", "-0.03")),
    ("h0-list-in-solve", "h0", flags("solve", "--h0", "1e-3,2e-3")),
    ("es-negative", "es", flags("solve", "--es", "-1e-4")),
    ("es-liquid-soft", "es", flags("solve", "--es", "1e300")),
    ("es-liquid-soft-2d", "es", flags("solve", "--model", "fem", "--es", "10")),
    ("es-inf", "es", flags("solve", "--es", "inf")),
    ("ratio-one", "ratio", flags("solve", "--ratio", "1")),
    ("de-zero", "de", flags("solve", "--de", "0")),
    ("thickness-zero", "thickness", flags("solve", "--thickness", "0")),
    ("thickness-above-radius", "thickness", flags("solve", "--thickness", "1.5")),
    ("speed-ratio-negative", "speed_ratio", flags("solve", "--speed-ratio", "-1")),
    ("speed-ratio-huge", "speed_ratio", flags("solve", "--speed-ratio", "1e300")),
    ("re-negative", "re", flags("solve", "--re", "-1")),
    ("re-huge-2d", "re", flags("solve", "--model", "fem", "--re", "1e12")),
    ("extent-tiny", "extent", flags("solve", "--extent", "1e-300")),
    ("extent-tiny-rigid", "extent", flags("solve", "--cover", "rigid", "--h0", "1e-3",
                                          "--extent", "1e-300")),
    ("extent-beyond-roll", "extent", flags("solve", "--extent", "2")),
    ("radius-ratio-zero", "radius_ratio", flags("solve", "--radius-ratio", "0")),
    # the default extent 0.25 no longer fits on roll A: the ratio is the input to blame
    ("radius-ratio-below-default-extent", "radius_ratio", flags(
        "solve", "--cover", "rigid", "--h0", "1e-3", "--radius-ratio", "1e-3")),
    ("radius-ratio-2d", "radius_ratio", flags("solve", "--model", "fem", "--radius-ratio",
                                              "2")),
    ("load-zero", "load", flags("solve", "--load", "0")),
    ("load-nan", "load", flags("solve", "--load", "nan")),
    ("load-beyond-the-cover", "load", flags("solve", "--cover", "spring", "--load", "1e300")),
    ("load-beyond-the-2d-cover", "load", flags("solve", "--model", "fem", "--cover",
                                               "elastic", "--load", "1e300")),
    ("load-rigid-2d", "load", flags("solve", "--model", "fem", "--cover", "rigid",
                                    "--h0", "1e-3", "--load", "5")),
    ("n-cells-few", "n_cells", flags("solve", "--n-cells", "2")),
    ("n-cells-beyond-memory", "n_cells", flags("solve", "--n-cells", str(10**20))),
    ("n-cells-2d", "n_cells", flags("solve", "--model", "fem", "--n-cells", "100")),
    ("n-cells-not-an-integer", "--n-cells", flags("solve", "--n-cells", "1e6")),
    ("mesh-lubrication", "mesh", flags("solve", "--mesh", "fine")),
    ("mesh-unknown", "--mesh", flags("solve", "--model", "fem", "--mesh", "huge")),
    ("cover-of-other-model", "cover", flags("solve", "--model", "fem", "--cover", "sls")),
    ("cover-unknown", "--cover", flags("solve", "--cover", "steel")),
    ("option-unknown", "--bogus", flags("solve", "--bogus", "1")),
    ("out-empty", "out", flags("solve", "--cover", "rigid", "--h0", "1e-3", "--out", "")),
    ("out-a-file", "out", lambda tmp, _: ["solve", "--out", str(a_file(tmp))]),
    ("out-under-a-file", "out", lambda tmp, _: ["solve", "--out", str(a_file(tmp) / "r")]),
    pytest.param("out-in-proc", "out", flags("solve", "--out", "/proc/rollnip-test"),
                 marks=needs_linux),
    pytest.param("out-read-only", "out",
                 lambda tmp, _: ["solve", "--out", str(chmod_read_only(tmp / "ro") / "r")],
                 marks=not_root),
    ("out-a-study", "out", lambda tmp, study: ["solve", "--out", str(study)]),
    ("demo-out-a-file", "out", lambda tmp, _: ["demo", "--out", str(a_file(tmp))]),
    ("figures-out-a-file", "out", lambda tmp, _: ["figures", "--model", "lubrication",
                                                  "--out", str(a_file(tmp))]),
    ("figures-only-unknown", "only", lambda tmp, _: ["figures", "--only", "fig99",
                                                     "--out", str(tmp / "f")]),
    # -- TOML case files
    ("toml-unknown-table", "case [cover]", toml("[cover]\nname = 'sls'\n")),
    ("toml-unknown-key", "model.covr", toml("[model]\ncovr = 'sls'\n")),
    ("toml-unknown-numerics-key", "numerics.mesh_sise",
     toml("[model]\nname = 'fem'\n[numerics]\nmesh_sise = 'coarse'\n")),
    ("toml-string-group", "groups.h0", toml("[groups]\nh0 = 'abc'\n")),
    ("toml-boolean-group", "groups.es", toml("[groups]\nes = true\n")),
    ("toml-nan-group", "groups.de", toml("[groups]\nde = nan\n")),
    ("toml-bad-group-value", "ratio", toml("[groups]\nratio = 1.5\n")),
    ("toml-model-not-a-string", "model.name", toml("[model]\nname = 3\n")),
    ("toml-unknown-model", "model", toml("[model]\nname = 'cfd'\n")),
    ("toml-negative-viscosity", "viscosity", toml(
        "[model]\ncover = 'spring'\n[dimensional]\nviscosity = -1.0\nspeed_b = 1.0\n"
        "radius_b = 0.1\ngap = 2e-4\ncover_thickness = 0.005\nspring_stiffness = 5e9\n")),
    ("toml-missing-si-input", "dimensional.radius_b", toml(
        "[dimensional]\nviscosity = 1.0\nspeed_b = 1.0\ngap = 2e-4\n"
        "cover_thickness = 0.005\n")),
    ("toml-unknown-si-input", "dimensional.viscocity", toml(
        "[dimensional]\nviscocity = 1.0\n")),
    ("toml-sls-without-stiffness", "spring_stiffness", toml(
        "[model]\ncover = 'sls'\n[dimensional]\nviscosity = 1.0\nspeed_b = 1.0\n"
        "radius_b = 0.1\ngap = 2e-4\ncover_thickness = 0.005\nshear_modulus = 1e6\n")),
    # several SI relaxation times are a spectrum, which only the 2D viscoelastic cover takes
    ("toml-si-times-on-a-spring", "dimensional.relaxation_time", toml(
        "[model]\ncover = 'spring'\n[dimensional]\nviscosity = 0.05\nspeed_b = 1.0\n"
        "radius_b = 0.1\ngap = 2e-4\ncover_thickness = 0.005\nspring_stiffness = 5e9\n"
        "relaxation_time = [1e-3, 1e-2]\n")),
    ("toml-n-cells-float", "numerics.n_cells", toml("[numerics]\nn_cells = 2.5\n")),
    ("toml-n-cells-beyond-memory", "n_cells", toml(f"[numerics]\nn_cells = {10**15}\n")),
    ("toml-unknown-numerics", "numerics.tolerance", toml("[numerics]\ntolerance = 1e-9\n")),
    ("toml-unknown-mesh", "numerics.mesh", toml("[model]\nname = 'fem'\n"
                                                "[numerics]\nmesh = 'huge'\n")),
    ("toml-syntax", "case", toml("[model\nname = 'fem'\n")),
    ("toml-not-utf8", "case", lambda tmp, _: ["solve", str(write(tmp / "c.toml",
                                                                 b"\xff\xfe\x00junk"))]),
    ("toml-missing", "case", flags("solve", "/nonexistent/case.toml")),
    ("toml-a-directory", "case", lambda tmp, _: ["solve", str(tmp)]),
    ("toml-grid-in-solve", "case [grid]", toml("[grid]\nh0 = [1e-3, 2e-3]\n")),
    ("toml-groups-and-si", "case [dimensional]", toml("[groups]\nh0 = 1e-3\n"
                                                      "[dimensional]\nviscosity = 1.0\n")),
    ("toml-table-not-a-table", "groups", toml("groups = 3\n")),
    ("toml-grid-not-numbers", "grid.h0", toml("[grid]\nh0 = [1e-3, 'x']\n", "sweep",
                                              "--out", "unused")),
    ("toml-grid-huge-range", "grid.h0", toml("[grid]\nh0 = '2e-3:1e-3:100000000'\n",
                                             "sweep", "--out", "unused")),
    ("toml-grid-boolean", "grid.ratio", toml("[grid]\nh0 = [4e-3, 2e-3]\nratio = false\n",
                                             "sweep", "--out", "unused")),
    ("toml-grid-boolean-in-a-list", "grid.de", toml("[grid]\nh0 = [4e-3, 2e-3]\n"
                                                    "de = [true, 2]\n", "sweep", "--out",
                                                    "unused")),
    ("toml-grid-boolean-alone", "grid.h0", toml("[grid]\nh0 = true\n", "sweep", "--out",
                                                "unused")),
    # -- spectrum files
    ("modes-do-not-add-up", "modes.betas", modes("beta0 = 0.5\nbetas = [0.3]\n"
                                                 "times = [1e-2]\n")),
    ("modes-lengths-differ", "modes.betas", modes("beta0 = 0.7\nbetas = [0.3]\n"
                                                  "times = [1e-2, 1e-1]\n")),
    ("modes-unknown-key", "modes.tau", modes("beta0 = 0.7\nbetas = [0.3]\ntimes = [1e-2]\n"
                                             "tau = 1\n")),
    ("modes-no-beta0", "modes.beta0", modes("betas = [0.3]\ntimes = [1e-2]\n")),
    ("modes-string-modulus", "modes.betas", modes("beta0 = 0.7\nbetas = ['a']\n"
                                                  "times = [1e-2]\n")),
    ("modes-not-toml", "modes", modes("beta0 = = 1\n")),
    ("modes-not-utf8", "modes", modes(b"\xff\xfe\x00")),
    ("modes-missing", "modes", flags("solve", "--model", "fem", "--modes", "/nonexistent.toml")),
    ("modes-a-directory", "modes", lambda tmp, _: ["solve", "--model", "fem", "--modes",
                                                   str(tmp)]),
    ("modes-lubrication", "modes", lambda tmp, _: ["solve", "--cover", "sls", "--modes",
                                                   str(write(tmp / "m.toml", "beta0 = 0.7\n"
                                                             "betas = [0.3]\n"
                                                             "times = [1e-2]\n"))]),
    # -- studies
    ("sweep-range-of-1e7", "h0", lambda tmp, _: ["sweep", "--h0", "0.002:0.001:10000000",
                                                 "--out", str(tmp / "s")]),
    ("sweep-million-point-grid", "grid", lambda tmp, _: [
        "sweep", "--cover", "rigid", "--h0", "4e-3:1e-3:1000", "--speed-ratio",
        "0.5:1.5:1000", "--out", str(tmp / "s")]),
    ("sweep-2d-grid-too-large", "grid", lambda tmp, _: [
        "sweep", "--model", "fem", "--h0", "4e-3:-4e-3:100", "--de", "1e-3:1:30:log",
        "--out", str(tmp / "s")]),
    ("sweep-max-points-zero", "max_points", lambda tmp, _: [
        "sweep", "--h0", "1e-3,2e-3", "--max-points", "0", "--out", str(tmp / "s")]),
    ("sweep-memory-of-workers", "n_cells", lambda tmp, _: [
        "sweep", "--cover", "rigid", "--h0", "2e-3,1e-3", "--n-cells", str(10**12),
        "--out", str(tmp / "s")]),
    ("sweep-value-twice", "h0", lambda tmp, _: ["sweep", "--h0", "1e-3,1e-3",
                                                "--out", str(tmp / "s")]),
    ("sweep-only-re", "re", lambda tmp, _: ["sweep", "--model", "fem", "--re", "0,1",
                                            "--out", str(tmp / "s")]),
    ("sweep-workers-zero", "workers", lambda tmp, _: [*SWEEP[:-1], "--workers", "0",
                                                      "--engine", "processes",
                                                      "--out", str(tmp / "s")]),
    ("sweep-workers-serial", "workers", lambda tmp, _: [*SWEEP[:-1], "--workers", "2",
                                                        "--out", str(tmp / "s")]),
    ("sweep-scheduler-garbage", "scheduler", lambda tmp, _: [*SWEEP[:-1], "--engine",
                                                             "dask", "--scheduler", "garbage",
                                                             "--out", str(tmp / "s")]),
    ("sweep-out-a-file", "out", lambda tmp, _: [*SWEEP, str(a_file(tmp))]),
    ("sweep-out-under-a-file", "out", lambda tmp, _: [*SWEEP, str(a_file(tmp) / "s")]),
    pytest.param("sweep-out-in-proc", "out", lambda tmp, _: [*SWEEP, "/proc/rollnip-test"],
                 marks=needs_linux),
    pytest.param("sweep-out-proc-self", "out", lambda tmp, _: [*SWEEP, "/proc/self"],
                 marks=needs_linux),
    pytest.param("sweep-out-read-only", "out",
                 lambda tmp, _: [*SWEEP, str(chmod_read_only(tmp / "ro") / "s")],
                 marks=not_root),
    ("store-lock-is-a-directory", "out", sweep_into(lambda d: (d / "study.lock").mkdir())),
    ("store-points-is-a-file", "out", sweep_into(
        lambda d: (shutil.rmtree(d / "points"), write(d / "points", "x")))),
    ("store-different-study", "out", lambda tmp, study: [
        "sweep", "--cover", "rigid", "--h0", "2e-3,1e-3", "--engine", "serial",
        "--no-progress", "--out", str(store_copy(tmp, study))]),
    ("store-study-json-corrupt", "out", sweep_into(lambda d: write(d / "study.json", "{x"))),
    ("store-study-json-a-directory", "out", sweep_into(lambda d: replace_dir(d / "study.json"))),
    ("store-points-without-study", "out", sweep_into(lambda d: (d / "study.json").unlink())),
    ("store-point-truncated", "out", sweep_into(truncate_point)),
    ("plot-missing", "study", lambda tmp, _: ["plot", str(tmp / "nothing")]),
    ("plot-a-file", "study", lambda tmp, _: ["plot", str(a_file(tmp))]),
    ("plot-sweep-nc-unwritable", "study", plot_of(lambda d: replace_dir(d / "sweep.nc"))),
    ("plot-point-lacks-a-field", "study", plot_of(point_without("q_star"))),
    ("plot-point-lacks-its-index", "study", plot_of(point_without("index"))),
    ("plot-point-truncated", "study", plot_of(truncate_point)),
    ("plot-study-json-corrupt", "study", plot_of(lambda d: write(d / "study.json", "[]"))),
]


@pytest.fixture(scope="module")
def study(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished 3-point study (rigid rolls), copied by each row that changes it."""
    out = tmp_path_factory.mktemp("study") / "store"
    main([*SWEEP, str(out)])
    assert len(StudyStore(out).indices()) == 3
    return out


def snapshot(directory: Path) -> dict[str, bytes | None]:
    if not directory.is_dir():
        return {}
    return {str(p.relative_to(directory)): (p.read_bytes() if p.is_file() else None)
            for p in sorted(directory.rglob("*"))}


@pytest.mark.parametrize(("name", "parameter", "build"),
                         [pytest.param(*r.values, marks=r.marks, id=r.values[0])
                          if hasattr(r, "marks") else pytest.param(*r, id=r[0])
                          for r in ROWS])
def test_a_bad_input_is_one_line_naming_it_and_exit_code_2(name: str, parameter: str,
                                                            build: Build, tmp_path: Path,
                                                            study: Path, capsys,
                                                            monkeypatch):
    monkeypatch.chdir(tmp_path)
    args = build(tmp_path, study)
    store = tmp_path / "store"
    before = snapshot(store)
    capsys.readouterr()
    code, out, err = run(args, capsys)
    assert code == 2, (args, out, err)
    assert "Traceback" not in err
    assert err.count("\n") == 1 and err.endswith("\n"), err
    assert err.startswith("rollnip: error: "), err
    assert parameter in err, err
    assert snapshot(store) == before, "a failed run changed the study store"


def test_the_table_covers_flags_toml_spectra_and_studies():
    ids = [r.values[0] if hasattr(r, "marks") else r[0] for r in ROWS]
    assert len(ids) == len(set(ids)) >= 40
    for kind in ("toml-", "modes-", "store-", "plot-", "sweep-"):
        assert sum(i.startswith(kind) for i in ids) >= 5, kind


# ----------------------------------------------------------------------- resources
def descendants(pid: int) -> list[int]:
    """Live processes below ``pid`` (read from /proc)."""
    kids = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            status = Path(f"/proc/{entry}/status").read_text()
        except OSError:
            continue
        parent = int(status.split("PPid:")[1].split()[0])
        state = status.split("State:")[1].split()[0]
        if parent == pid and state != "Z":
            kids.append(int(entry))
    return kids + [g for k in kids for g in descendants(k)]


@needs_linux
def test_a_sweep_never_runs_more_worker_processes_than_workers(tmp_path: Path):
    cmd = [sys.executable, "-m", "rollnip", "sweep", "--cover", "sls",
           "--h0", "4e-3:-4e-3:41", "--es", "1e-5,2e-5,5e-5,1e-4", "--de", "1e-3,1e-2",
           "--engine", "processes", "--workers", "2", "--no-progress",
           "--out", str(tmp_path / "study")]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True)
    most, seen = 0, set()
    try:
        while proc.poll() is None:
            now = descendants(proc.pid)
            most = max(most, len(now))
            seen.update(now)
            time.sleep(0.02)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.wait() == 0, proc.stderr.read() if proc.stderr else ""
    assert 1 <= most <= 2, f"{most} worker processes at once ({len(seen)} in all)"
    assert len(seen) <= 2, f"{len(seen)} worker processes started for --workers 2"


# ------------------------------------------------------------- limits, measured
def test_a_huge_range_is_refused_before_its_values_are_made(monkeypatch):
    from rollnip import InputError, parse_values
    from rollnip.studies import _store

    def never(*args: object, **kwargs: object) -> None:
        raise AssertionError("the values of a refused range were made")

    monkeypatch.setattr(_store.np, "linspace", never)
    with pytest.raises(InputError, match="h0: 10000000 values are more than the 100000"):
        parse_values("h0", "0.002:0.001:10000000", 100_000)
    with pytest.raises(InputError, match="h0: 1000000000000 values are more than"):
        parse_values("h0", "0.002:0.001:1e12")  # no limit given: still not made


def test_max_points_moves_the_limit_and_the_run_says_what_it_costs(tmp_path: Path, capsys):
    args = ["sweep", "--cover", "rigid", "--h0", "2e-3:1e-3:3", "--engine", "serial",
            "--out", str(tmp_path / "s")]
    with pytest.raises(SystemExit) as info:
        main([*args, "--max-points", "2"])
    err = capsys.readouterr().err
    assert info.value.code == 2 and err.startswith("rollnip: error: h0: 3 values"), err
    main([*args, "--max-points", "3"])
    err = capsys.readouterr().err
    assert err.splitlines()[0].startswith("rollnip: 3 points in 1 branch, about "), err
    assert not (tmp_path / "s" / "study.lock").exists()


def test_n_cells_beyond_the_memory_available_names_the_largest_that_fits(monkeypatch):
    import rollnip
    from rollnip import _models

    monkeypatch.setattr(_models, "available_memory", lambda: 1e9)  # 1 GB
    with pytest.raises(rollnip.InputError) as err:
        rollnip.Case(cover="sls", numerics={"n_cells": 100_000})
    largest = int((1e9 - _models.MEMORY_BASE) // _models.MEMORY_PER_CELL["sls"])
    assert err.value.parameter == "n_cells"
    assert f"the largest n_cells here is {largest}" in str(err.value)
    rollnip.Case(cover="sls", numerics={"n_cells": largest})  # fits
    with pytest.raises(rollnip.InputError, match="in each of 2 processes"):
        _models.check_memory(largest, "sls", processes=2)


def test_the_2d_rigid_model_holds_at_its_smallest_gap():
    """At H0/R = 1e-6, the smallest gap the 2D rigid model takes, its q* is the exact
    lubrication q* (its limit at small gaps) to 1e-5 on the coarse mesh."""
    pytest.importorskip("jax")
    import rollnip
    from rollnip._models import FEM_RIGID_H0_MIN

    h0 = FEM_RIGID_H0_MIN
    fem = rollnip.solve(rollnip.Case(model="fem", cover="rigid", h0=h0,
                                     numerics={"mesh": "coarse"}))
    lub = rollnip.solve(rollnip.Case(cover="rigid", h0=h0, extent=0.3))
    assert fem.converged and abs(fem.q_star / lub.q_star - 1.0) < 1e-5
    assert fem.extras["q_star_spread"] < 1e-6
    with pytest.raises(rollnip.InputError, match="h0: "):
        rollnip.Case(model="fem", cover="rigid", h0=h0 / 2)


def test_an_unknown_numerics_key_lists_each_models_own_options(tmp_path: Path, capsys):
    """A case file is read before its model is known, so a typo in [numerics] lists the
    options model by model (not one list mixing the lubrication grid's with the 2D
    mesh's)."""
    path = write(tmp_path / "c.toml", "[numerics]\noutlet = 'film-split'\noutet = 'x'\n")
    code, _, err = run(["solve", "--model", "fem", "--cover", "rigid", str(path)], capsys)
    assert code == 2 and err.startswith("rollnip: error: numerics.outet: unknown key")
    assert "lubrication: n_cells" in err and "fem: mesh, cover_ends, outlet" in err
