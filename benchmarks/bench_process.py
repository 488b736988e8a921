"""Whole ``rollnip`` processes, start-up included, against a machine-speed yardstick.

The yardstick is the bare SuperLU factorisation (NATURAL order) of the 40k-unknown strip
Laplacian of ``bench_strip_solver.py`` (5-point, 10 nodes across, numbered station by
station), best of 7 in this process: a whole process's time divided by it is about
independent of how fast (or how loaded) the machine is.

Each command runs ``--repeat`` times (default 3), the commands alternating, and the
best and the median wall time are printed, in seconds and in yardsticks:

* ``import ml_dtypes`` and ``import jax``: the start-up the 2D model cannot avoid
  (ml_dtypes 0.7.0 took 0.9-1.1 s here, 0.5.x-0.6.0 0.01 s; the ``fem`` extra pins
  ``<0.7``);
* ``rollnip solve --model fem --cover rigid --h0 1e-3``: rigid rolls, one solve;
* ``rollnip solve --model fem``: the base case (H0/R = -2e-3, Es = 1e-4, ratio 0.3,
  De = 1e-2; a continuation from H0/R = 4e-3);
* ``rollnip sweep --model fem --cover elastic --h0 5e-3:-5e-3:31 --es 1e-4``: the
  Fig. 5 curve as a study (31 point files, netCDF, CSV, PNG), on the coarse mesh (the
  sweep's default) and with ``--mesh default``.

The JAX compilation cache (``ROLLNIP_JAX_CACHE``) is this user's as it is: the first
run of a command may compile (it is then the slowest of its runs). With ``--baseline``
each 2D command also runs, alternating with it, without the kept executables
(``rollnip.fem._compiled``), on JAX's persistent cache alone: every kernel traced and
lowered again to find its compiled code.

Usage::

    python benchmarks/bench_process.py [--repeat 3] [--quick] [--baseline]
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import scipy.sparse.linalg as spla

sys.path.insert(0, str(Path(__file__).parent))
from bench_strip_solver import strip_laplacian  # noqa: E402


def yardstick() -> float:
    """Best of 7 bare SuperLU NATURAL factorisations of the 40k strip Laplacian [s]."""
    a = strip_laplacian(4000, 10).tocsc()
    best = np.inf
    for _ in range(7):
        t0 = time.perf_counter()
        spla.splu(a, permc_spec="NATURAL", options={"SymmetricMode": False})
        best = min(best, time.perf_counter() - t0)
    return float(best)


#: ``rollnip`` with its kernels' executables not kept (JAX's persistent cache still on)
WITHOUT_EXECUTABLES = ("import sys; import rollnip.fem._compiled as c; "
                       "c.executables_dir = lambda: None; from rollnip._cli import main; "
                       "sys.argv[0] = 'rollnip'; main()")


def commands(out: Path, quick: bool, baseline: bool = False) -> dict[str, list[str]]:
    py = sys.executable
    rollnip = [py, "-m", "rollnip"]
    sweep = [*rollnip, "sweep", "--model", "fem", "--cover", "elastic", "--h0",
             "5e-3:-5e-3:31", "--es", "1e-4", "--no-progress"]
    cmds = {
        "import ml_dtypes": [py, "-c", "import ml_dtypes"],
        "import jax": [py, "-c", "import jax"],
        "solve, rigid rolls": [*rollnip, "solve", "--model", "fem", "--cover", "rigid",
                               "--h0", "1e-3"],
        "solve, base case": [*rollnip, "solve", "--model", "fem"],
        "sweep, Fig. 5 curve (coarse)": [*sweep, "--out", str(out / "coarse")],
    }
    if not quick:
        cmds["sweep, Fig. 5 curve (default mesh)"] = [*sweep, "--mesh", "default", "--out",
                                                      str(out / "default")]
    if not baseline:
        return cmds
    both: dict[str, list[str]] = {}
    for name, cmd in cmds.items():
        both[name] = cmd
        if cmd[:3] == rollnip:
            both[f"{name}, JAX's cache only"] = \
                [py, "-c", WITHOUT_EXECUTABLES, *cmd[3:]]
    return both


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="without the default-mesh sweep")
    ap.add_argument("--baseline", action="store_true",
                    help="also each 2D command without the kept executables")
    args = ap.parse_args()
    unit = yardstick()
    print(f"yardstick (SuperLU NATURAL, 40k strip Laplacian, best of 7): {unit * 1e3:.1f} ms")
    times: dict[str, list[float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        cmds = commands(out, args.quick, args.baseline)
        for _ in range(args.repeat):
            for name, cmd in cmds.items():
                for d in out.iterdir():  # a sweep resumes a stored study: start afresh
                    shutil.rmtree(d)
                t0 = time.perf_counter()
                run = subprocess.run(cmd, capture_output=True, text=True,
                                     env={**os.environ, "PYTHONWARNINGS": "ignore"})
                dt = time.perf_counter() - t0
                if run.returncode != 0:
                    raise SystemExit(f"{name} failed ({run.returncode}): {run.stderr[-500:]}")
                times.setdefault(name, []).append(dt)
    print(f"\n{'process':54s} {'best s':>8s} {'median s':>9s} {'best / yardstick':>17s}")
    for name, ts in times.items():
        print(f"{name:54s} {min(ts):8.2f} {float(np.median(ts)):9.2f} {min(ts) / unit:17.0f}")


if __name__ == "__main__":
    main()
