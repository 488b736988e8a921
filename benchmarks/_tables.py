"""CSV tables of the studies in benchmarks/: one writer and one reader for all of them."""

from __future__ import annotations

import csv
import math
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any


def write_rows(path: Path, keys: Sequence[str], rows: Iterable[dict[str, Any]],
               fmt: Callable[[str, Any], str]) -> None:
    """One header of ``keys``, then each row's values formatted by ``fmt(key, value)``."""
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(keys)
        for r in rows:
            w.writerow([fmt(k, r[k]) for k in keys])


def read_rows(path: Path, text: Sequence[str] = (), ints: Sequence[str] = (),
              missing_int: int | None = None) -> list[dict[str, Any]]:
    """Stored rows: the ``text`` columns as strings, the ``ints`` as int (empty:
    ``missing_int``), every other column as float (empty: nan)."""
    out = []
    with path.open() as f:
        for r in csv.DictReader(f):
            row: dict[str, Any] = {}
            for k, v in r.items():
                if k in text:
                    row[k] = v
                elif k in ints:
                    row[k] = int(v) if v else missing_int
                else:
                    row[k] = float(v) if v else math.nan
            out.append(row)
    return out
