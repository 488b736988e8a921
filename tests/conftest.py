"""Test-session set-up: BLAS on one thread.

The suite runs on shared 2-core machines. rollnip's BLAS calls are small (the exact-layer
cover's 400 x 400 operators, band LUs); with OpenBLAS's default two threads competing
with other processes the threads wait on each other: the memory-map tests took 131-165 s
instead of 13 s under a load of 5. Set before numpy is imported (pytest imports this file
first; the CLI tests' subprocesses inherit it); an OPENBLAS_NUM_THREADS given in the
environment wins.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
