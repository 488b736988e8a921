"""Several runs into one study directory: the lock is taken before anything in the
directory is created or checked, so one run owns the store, the others refuse in one
line (exit code 2) without writing, and the store stays consistent."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from rollnip import StudyStore, parse_values
from rollnip._cli import main

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"),
                                reason="flock and the process table of Linux")

ES = "1e-5,1e-4"


def sweep_command(out: Path, h0: str) -> list[str]:
    # the serial engine: each run is one process, four of them share 2 cores
    return [sys.executable, "-m", "rollnip", "sweep", "--cover", "sls", "--h0", h0,
            "--es", ES, "--engine", "serial", "--no-progress", "--out", str(out)]


def assert_consistent(out: Path) -> StudyStore:
    """Every point of study.json's grid is stored exactly once, done, with the groups of
    its grid point, all by one run; no lock or temporary file is left behind."""
    store = StudyStore(out)
    spec = store.spec()
    names = sorted(p.name for p in (out / "points").iterdir())
    assert names == [f"{i:06d}.npz" for i in range(spec.size)], names[:5]
    run_ids = set()
    for i in range(spec.size):
        rec = store.read_point(i, arrays=False)
        assert rec["status"] == "done", rec.get("reason")
        assert rec["params"] == spec.params(i).as_dict(), f"point {i}"
        run_ids.add(rec["run_id"])
    assert len(run_ids) == 1, run_ids
    assert not (out / "study.lock").exists()
    return store


@pytest.mark.parametrize("same_grid", [True, False], ids=["same-grid", "different-grids"])
@pytest.mark.parametrize("runs", [2, 4])
def test_sweeps_started_together_into_one_directory_leave_one_consistent_study(
        runs: int, same_grid: bool, tmp_path: Path):
    out = tmp_path / "study"
    grids = ["4e-3:-4e-3:61" if same_grid else f"4e-3:-4e-3:{61 + 2 * k}"
             for k in range(runs)]
    procs = [subprocess.Popen(sweep_command(out, g), stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for g in grids]
    try:
        results = [p.communicate(timeout=300) for p in procs]
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
    codes = [p.returncode for p in procs]
    store = assert_consistent(out)
    spec = store.spec()
    computed = 0
    for (stdout, stderr), code, grid in zip(results, codes, grids, strict=True):
        assert "Traceback" not in stderr, stderr
        if code == 0:  # the winner, or a same-grid run that started after it finished
            assert spec.grid["h0"] == tuple(parse_values("h0", grid))
            computed += int(re.search(r"\((\d+) solved now", stdout).group(1))
            continue
        assert code == 2, stderr
        assert stderr.count("\n") == 1 and stderr.startswith("rollnip: error: out: "), stderr
        assert ("is in use by another run (pid " in stderr
                or "holds a different study" in stderr), stderr
    assert computed == spec.size  # each point solved once, by one run
    if not same_grid:
        assert codes.count(0) == 1, codes
    # the store's record of the inputs is the winner's
    inputs = json.loads((out / "inputs.json").read_text())
    assert inputs["grid"] == spec.to_dict()["grid"]


def test_a_run_holding_the_lock_refuses_another_naming_its_pid_and_nothing_is_written(
        tmp_path: Path, capsys):
    out = tmp_path / "study"
    holder = StudyStore(out, "out")
    holder.prepare()
    holder.lock()
    try:
        with pytest.raises(SystemExit) as info:
            main(["sweep", "--cover", "rigid", "--h0", "2e-3,1e-3", "--out", str(out),
                  "--no-progress", "--engine", "serial"])
        err = capsys.readouterr().err
    finally:
        holder.unlock()
    assert info.value.code == 2
    assert err.count("\n") == 1, err
    assert err.startswith("rollnip: error: out: ") and f"(pid {os.getpid()})" in err, err
    assert sorted(p.name for p in out.iterdir()) == ["study.lock"] or not any(out.iterdir())
    assert not (out / "study.json").exists() and not (out / "points").exists()


def test_a_refused_run_leaves_the_stores_inputs_and_points_as_they_were(tmp_path: Path,
                                                                        capsys):
    out = tmp_path / "study"
    args = ["sweep", "--cover", "rigid", "--h0", "2e-3,1e-3", "--out", str(out),
            "--no-progress", "--engine", "serial"]
    main(args)
    before = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    capsys.readouterr()
    with pytest.raises(SystemExit) as info:  # a different study
        main([*args[:4], "2e-3,1.5e-3,1e-3", *args[5:]])
    assert info.value.code == 2
    assert capsys.readouterr().err.startswith("rollnip: error: out: ")
    holder = StudyStore(out, "out")
    holder.lock()
    try:  # the same study while another run holds it
        with pytest.raises(SystemExit) as info:
            main(args)
    finally:
        holder.unlock()
    assert info.value.code == 2
    assert "is in use by another run" in capsys.readouterr().err
    after = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    assert after == before


def test_a_lock_left_by_a_killed_run_is_taken_over(tmp_path: Path, capsys):
    out = tmp_path / "study"
    out.mkdir()
    (out / "study.lock").write_text("999999999\n")  # no process holds it
    main(["sweep", "--cover", "rigid", "--h0", "2e-3,1e-3", "--out", str(out),
          "--no-progress", "--engine", "serial"])
    assert_consistent(out)
