"""Study progress advances per point (not per branch) on every engine, and prints plain
lines (about one per 10% of the points) when stderr is not a terminal."""

from __future__ import annotations

import io
import re
from pathlib import Path

from rollnip import NipParameters, StudySpec, run_study
from rollnip.studies._store import _Progress

LINE = re.compile(r"^points: (\d+)/(\d+) \((\d+)%\), (\d+) failed, \d+ s$")


def progress_counts(err: str, total: int) -> list[int]:
    counts = []
    for line in err.splitlines():
        m = LINE.match(line)
        assert m, f"not a progress line: {line!r}"
        assert int(m[2]) == total
        counts.append(int(m[1]))
    return counts


def test_serial_progress_counts_each_point_not_each_branch(tmp_path: Path, capsys):
    spec = StudySpec(cover="sls", grid={"h0": (2e-3, 0.0, -2e-3), "de": (1e-3, 1e-2)},
                     base=NipParameters(es=1e-4))
    run_study(spec, tmp_path, engine="serial", progress=True, plot=False)
    counts = progress_counts(capsys.readouterr().err, 6)
    assert counts == sorted(counts) and counts[-1] == 6
    assert any(c % 3 for c in counts), counts  # a count inside a branch of 3 points


def test_process_pool_progress_shows_points_before_any_branch_returns(tmp_path: Path, capsys):
    # two branches of 61 points, solved at once by two workers: any count other than
    # 0, 61, 122 was read from the point files the workers wrote (the layer cover, 10-25 ms
    # a point, so a branch outlasts the 0.25 s between the counts; an sls branch now
    # takes about 0.1 s)
    spec = StudySpec(cover="layer", grid={"h0": tuple(4e-3 - 8e-3 * i / 60 for i in range(61)),
                                          "de": (1e-3, 1e-2)}, base=NipParameters(es=1e-4))
    res = run_study(spec, tmp_path, engine="processes", workers=2, progress=True, plot=False)
    assert res.done == 122
    counts = progress_counts(capsys.readouterr().err, 122)
    assert counts[-1] == 122
    assert [c for c in counts if 0 < c < 122 and c != 61], counts


def test_plain_progress_prints_about_one_line_per_tenth_and_the_last():
    stream = io.StringIO()
    bar = _Progress(400, True, stream=stream)
    for _ in range(400):
        bar.update(1, 0)
    bar.update(0, 0)
    bar.close()
    lines = stream.getvalue().splitlines()
    assert len(lines) == 10
    assert lines[0].startswith("points: 40/400 (10%), 0 failed, ")
    assert lines[-1].startswith("points: 400/400 (100%), 0 failed, ")


def test_plain_progress_of_an_interrupted_run_ends_with_its_count():
    stream = io.StringIO()
    bar = _Progress(400, True, stream=stream)
    bar.update(30, 2)  # under 10%: no line yet
    assert stream.getvalue() == ""
    bar.close()
    assert stream.getvalue() == "points: 30/400 (8%), 2 failed, 0 s\n"


def test_no_progress_prints_nothing(tmp_path: Path, capsys):
    spec = StudySpec(cover="sls", grid={"h0": (2e-3, 0.0)}, base=NipParameters())
    run_study(spec, tmp_path, engine="serial", progress=False, plot=False)
    assert capsys.readouterr().err == ""


def test_the_cost_estimate_tells_the_2d_outlets_and_covers_apart():
    """The 2D film split costs more a point than the submerged nip, and on a cover more
    than on rigid rolls (the measured costs of studies._store.COSTS)."""
    from rollnip.studies._store import estimate_seconds

    def cost(cover: str, outlet: str) -> float:
        return estimate_seconds("fem", cover, {"outlet": outlet, "mesh": "coarse"}, 31, 1)

    assert cost("rigid", "submerged") < cost("elastic", "submerged")
    assert cost("elastic", "submerged") < cost("rigid", "film-split")
    assert cost("rigid", "film-split") < cost("elastic", "film-split")
    assert cost("viscoelastic", "film-split") == cost("elastic", "film-split")
    # the default mesh costs more than the coarse one
    assert estimate_seconds("fem", "elastic", {"mesh": "default"}, 31, 1) > cost(
        "elastic", "submerged")


def test_the_kernel_cache_is_found_without_jax_and_tells_whether_it_holds_kernels(
        tmp_path: Path, monkeypatch):
    """``holds_executables``: False for a missing or empty cache and with the cache off
    (``ROLLNIP_JAX_CACHE=""``), True once an executable is kept."""
    from rollnip._kernel_cache import holds_executables, kernel_cache_dir

    monkeypatch.setenv("ROLLNIP_JAX_CACHE", str(tmp_path / "cache"))
    assert kernel_cache_dir() == str(tmp_path / "cache") and not holds_executables()
    (tmp_path / "cache" / "executables").mkdir(parents=True)
    assert not holds_executables()
    (tmp_path / "cache" / "executables" / "a.exe").write_bytes(b"")
    assert holds_executables()
    monkeypatch.setenv("ROLLNIP_JAX_CACHE", "")
    assert kernel_cache_dir() == "" and not holds_executables()


def test_a_first_2d_sweep_says_that_it_compiles_the_kernels(tmp_path: Path, monkeypatch,
                                                           capsys):
    """With no kernels kept, the estimate adds FEM_COMPILE and says what it is for;
    with them, it does not (the kernels are warm here either way)."""
    from cli_helpers import run

    import rollnip._kernel_cache as kc
    from rollnip.studies._store import FEM_COMPILE, cost_line

    line = cost_line("fem", "rigid", {}, 3, 1, 3, 1, compiling=FEM_COMPILE)
    assert line.endswith(f"({FEM_COMPILE:.0f} s of it compiling the 2D kernels, once)")
    assert "compiling" not in cost_line("fem", "rigid", {}, 3, 1, 3, 1)
    args = ["sweep", "--model", "fem", "--cover", "rigid", "--h0", "2e-3:1e-3:2"]
    monkeypatch.setattr(kc, "holds_executables", lambda: False)
    code, _, err = run([*args, "--out", str(tmp_path / "a")], capsys)
    assert code == 0 and "s of it compiling the 2D kernels, once)" in err, err
    monkeypatch.setattr(kc, "holds_executables", lambda: True)
    code, _, err = run([*args, "--out", str(tmp_path / "b")], capsys)
    assert code == 0 and "rollnip: 2 points in 1 branch, about" in err
    assert "compiling" not in err, err
