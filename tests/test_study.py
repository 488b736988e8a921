"""Studies: the store, resume after SIGKILL, engines that agree, clear errors for bad stores."""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from rollnip import NipParameters, StoreError, StudySpec, StudyStore, open_study, run_study
from rollnip._cli import main

SPEC = StudySpec(cover="sls", grid={"h0": (2e-3, 0.0, -2e-3), "de": (1e-3, 1e-2)},
                 base=NipParameters(es=1e-4, ratio=0.3))


def q_star_grid(directory: Path) -> np.ndarray:
    return open_study(directory)["q_star"].values


def test_serial_and_local_process_engines_give_the_same_numbers(tmp_path: Path):
    a = run_study(SPEC, tmp_path / "serial", engine="serial", progress=False, plot=False)
    b = run_study(SPEC, tmp_path / "procs", engine="processes", workers=2, progress=False,
                  plot=False)
    assert a.done == b.done == SPEC.size
    np.testing.assert_array_equal(q_star_grid(tmp_path / "serial"),
                                  q_star_grid(tmp_path / "procs"))


def test_two_worker_local_dask_cluster_gives_the_same_numbers_as_serial(tmp_path: Path):
    pytest.importorskip("dask.distributed")
    a = run_study(SPEC, tmp_path / "serial", engine="serial", progress=False, plot=False)
    b = run_study(SPEC, tmp_path / "dask", engine="dask", workers=2, progress=False,
                  plot=False)
    assert a.done == b.done == SPEC.size
    np.testing.assert_array_equal(q_star_grid(tmp_path / "serial"),
                                  q_star_grid(tmp_path / "dask"))


def test_the_study_matches_independent_solves_and_opens_with_xarray(tmp_path: Path):
    xr = pytest.importorskip("xarray")
    from rollnip import solve_lubrication

    run_study(SPEC, tmp_path, engine="serial", progress=False, plot=False)
    ds = xr.open_dataset(tmp_path / "sweep.nc")
    assert ds["q_star"].dims == ("h0", "de")
    for h0 in SPEC.grid["h0"]:
        for de in SPEC.grid["de"]:
            direct = solve_lubrication(SPEC.base.replace(h0=h0, de=de), "sls").q_star
            assert float(ds["q_star"].sel(h0=h0, de=de)) == pytest.approx(direct, rel=1e-9)
    assert int(ds["status"].min()) == 1
    # every variable and coordinate says what it is and in which unit
    for name in [*ds.data_vars, *ds.coords]:
        assert ds[name].attrs["long_name"] and ds[name].attrs["units"], name
    assert ds["wall_time"].attrs["units"] == "s" and ds["q_star"].attrs["units"] == "1"
    ds.close()


def test_a_rerun_skips_finished_points(tmp_path: Path):
    first = run_study(SPEC, tmp_path, engine="serial", progress=False, plot=False)
    again = run_study(SPEC, tmp_path, engine="serial", progress=False, plot=False)
    assert first.computed == SPEC.size
    assert again.computed == 0 and again.skipped == SPEC.size and again.done == SPEC.size


def test_sigkill_at_a_random_moment_then_rerun_finds_every_point_exactly_once(tmp_path: Path):
    out = tmp_path / "study"
    cmd = [sys.executable, "-m", "rollnip", "sweep", "--cover", "sls",
           "--h0", "4e-3:-4e-3:40", "--es", "2e-5,5e-5,1e-4", "--de", "1e-3,1e-2,1e-1,1",
           "--out", str(out), "--no-progress", "--engine", "processes"]
    seed = random.randrange(10**6)
    delay = random.Random(seed).uniform(1.0, 3.0)
    proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    time.sleep(delay)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    time.sleep(0.2)  # let killed workers vanish
    store = StudyStore(out)
    before = {p.name: p.read_bytes() for p in (out / "points").glob("*.npz")}
    code = subprocess.run(cmd, capture_output=True, text=True).returncode
    assert code == 0, f"seed {seed}, delay {delay:.2f} s"
    spec = store.spec()
    files = sorted(p.name for p in (out / "points").glob("*.npz"))
    assert files == [f"{i:06d}.npz" for i in range(spec.size)], f"seed {seed}"
    assert all(s == "done" for s in store.statuses().values())
    # the points finished before the kill were not recomputed
    for name, data in before.items():
        assert (out / "points" / name).read_bytes() == data, f"{name} rewritten (seed {seed})"
    assert not list((out / "points").glob(".*.tmp"))


def test_a_corrupt_point_file_is_a_clear_error_and_is_not_overwritten(tmp_path: Path, capsys):
    run_study(SPEC, tmp_path, engine="serial", progress=False, plot=False)
    victim = tmp_path / "points" / "000002.npz"
    data = victim.read_bytes()
    victim.write_bytes(data[: len(data) // 2])
    with pytest.raises(StoreError, match="000002.npz is corrupt or truncated"):
        run_study(SPEC, tmp_path, engine="serial", progress=False, plot=False)
    assert victim.read_bytes() == data[: len(data) // 2]
    with pytest.raises(SystemExit) as info:
        main(["plot", str(tmp_path)])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "000002.npz" in err


def test_a_corrupt_study_description_is_a_clear_error(tmp_path: Path):
    run_study(SPEC, tmp_path, engine="serial", progress=False, plot=False)
    (tmp_path / "study.json").write_text("{not json")
    with pytest.raises(StoreError, match="study.json is corrupt"):
        run_study(SPEC, tmp_path, engine="serial", progress=False, plot=False)
    assert (tmp_path / "study.json").read_text() == "{not json"


def test_a_different_study_in_the_same_directory_is_refused(tmp_path: Path):
    run_study(SPEC, tmp_path, engine="serial", progress=False, plot=False)
    other = StudySpec(cover="spring", grid=SPEC.grid, base=SPEC.base)
    with pytest.raises(StoreError, match="holds a different study"):
        run_study(other, tmp_path, engine="serial", progress=False, plot=False)


def test_failed_points_are_recorded_with_reason_and_retried_only_when_asked(tmp_path: Path):
    spec = StudySpec(cover="thin-layer", grid={"h0": (3e-3, 2e-3, 9e-4, 8e-4)},
                     base=NipParameters(es=1e-6))
    first = run_study(spec, tmp_path, engine="serial", progress=False, plot=False)
    assert first.done == 2 and first.failed == 2
    assert first.computed == 4 and first.solved == 2
    assert "oscillates" in first.failures[2]
    # the point beyond was not attempted: it says so, not point 2's reason
    assert first.failures[3] == "not reached: the branch stopped at point 2"
    again = run_study(spec, tmp_path, engine="serial", progress=False, plot=False)
    assert again.computed == 0 and again.failed == 2
    retried = run_study(spec, tmp_path, engine="serial", progress=False, plot=False,
                        retry_failed=True)
    assert retried.computed == 2 and retried.done == 2 and retried.solved == 0


def test_a_toml_study_file_defines_the_grid(tmp_path: Path, capsys):
    case = tmp_path / "study.toml"
    case.write_text('[model]\ncover = "spring"\n[groups]\nes = 1e-4\n'
                    '[grid]\nh0 = "1e-3:-1e-3:5"\nspeed_ratio = [0.5, 1.0]\n')
    main(["sweep", str(case), "--out", str(tmp_path / "s"), "--no-progress",
          "--engine", "serial"])
    ds = open_study(tmp_path / "s")
    assert ds["q_star"].shape == (5, 2)
    # q* grows with the speed of roll A
    assert np.all(ds["q_star"].values[:, 1] > ds["q_star"].values[:, 0])


def test_rollnip_plot_draws_curves_and_maps(tmp_path: Path, capsys):
    spec = StudySpec(cover="sls", grid={"h0": (2e-3, 1e-3, 0.0, -1e-3),
                                        "de": (1e-3, 1e-2, 1e-1, 1.0)}, base=SPEC.base)
    run_study(spec, tmp_path, engine="serial", progress=False, plot=False)
    main(["plot", str(tmp_path)])
    out = capsys.readouterr().out.split()
    assert {Path(p).name for p in out} == {"q_star.png", "load.png", "p_max.png"}
    assert all(Path(p).stat().st_size > 1000 for p in out)


def test_a_study_of_the_2d_model_matches_direct_solves_and_resumes(tmp_path: Path):
    pytest.importorskip("jax")
    from rollnip import solve_nip

    spec = StudySpec(model="fem", cover="elastic", grid={"h0": (3e-3, 1e-3, -1e-3)},
                     base=NipParameters(es=1e-4, ratio=0.3, extent=0.3),
                     numerics={"mesh": "coarse"})
    first = run_study(spec, tmp_path, engine="serial", progress=False, plot=False)
    assert first.done == 3
    q = open_study(tmp_path)["q_star"].values
    direct = solve_nip(-1e-3, 1e-4, 0.3, None, 0.05, cover="elastic", mesh="coarse",
                       extent=0.3)
    assert q[2] == pytest.approx(direct.q_star, rel=1e-6)
    (tmp_path / "points" / "000002.npz").unlink()
    again = run_study(spec, tmp_path, engine="serial", progress=False, plot=False)
    assert again.computed == 1 and again.done == 3
    assert open_study(tmp_path)["q_star"].values[2] == pytest.approx(q[2], rel=1e-9)
