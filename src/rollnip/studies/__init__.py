"""rollnip.studies: parameter studies stored point by point.

* :mod:`._store`: :class:`StudySpec` (the grid), :class:`StudyStore` (the directory),
  :func:`run_study` (branches on an engine: serial, processes, Dask), the tables.
* :mod:`._plots`: curves and maps of a stored study.
"""

from __future__ import annotations

from ._store import (
    StudyResult,
    StudySpec,
    StudyStore,
    collect,
    open_study,
    parse_values,
    run_study,
    solve_branch,
    write_tables,
)

__all__ = ["StudyResult", "StudySpec", "StudyStore", "collect", "open_study", "parse_values",
           "run_study", "solve_branch", "write_tables"]
