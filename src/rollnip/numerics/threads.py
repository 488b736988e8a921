"""How many cores one solve may use: two where a case runs alone, one where solves share.

A single case (``rollnip solve``, ``trace``, one Fig. 5 curve) has the machine's cores to
itself; the 2D models then run their element kernels on two halves of the element
batch at once (JAX releases the GIL while a compiled kernel runs) and PARDISO factorises
on two MKL threads. Where several solves run side by side (a study's worker processes,
``rollnip figures``' second thread) each takes one core: two threads each slowed them
(measured: docs/fem.md).

* :data:`SOLVE_THREADS`: the threads of one solve in this process (at most 2, at most
  the cores this process may run on).
* :func:`limited` ``(n)``: a block in which every solve takes ``n`` threads.
* :func:`count`: the current number.
* :func:`available`: the threads a call may spread over here: :func:`count`, or 1 inside
  :func:`on_two_threads` (both cores are busy).
* :func:`on_two_threads` ``(first, second)``: ``first()`` here and ``second()`` on the
  helper thread at once; their results (one after the other where a solve has one
  thread, or inside another ``on_two_threads``: both cores are already busy, and the
  one helper thread must not wait for itself).

>>> with limited(1):
...     count()
1
>>> on_two_threads(lambda: 1, lambda: 2)
(1, 2)
"""

from __future__ import annotations

import contextlib
import os
import threading
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from typing import TypeVar

__all__ = ["SOLVE_THREADS", "available", "count", "limited", "on_two_threads"]

T = TypeVar("T")
U = TypeVar("U")


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


#: threads of one solve: two where a case runs alone (see the module docstring)
SOLVE_THREADS = max(1, min(2, _cores()))

_HELPER: list[ThreadPoolExecutor] = []  # one helper thread, started on first use
_INSIDE = threading.local()  # .busy: this thread is inside on_two_threads


def count() -> int:
    """Threads one solve may use now (1 or 2)."""
    return SOLVE_THREADS


def available() -> int:
    """Threads a call may spread over from this thread: :func:`count`, but 1 inside
    :func:`on_two_threads` (on either of its threads)."""
    return 1 if getattr(_INSIDE, "busy", False) else count()


@contextlib.contextmanager
def limited(n: int | None) -> Iterator[None]:
    """Every solve takes at most ``n`` threads inside the block (``None``: unchanged).

    For callers that run several solves at once on the machine's cores (a study's
    worker processes, a second thread of figures); the old number after the block.
    """
    global SOLVE_THREADS
    old = SOLVE_THREADS
    if n is not None:
        SOLVE_THREADS = max(1, min(old, int(n)))
    try:
        yield
    finally:
        SOLVE_THREADS = old


def on_two_threads(first: Callable[[], T], second: Callable[[], U]) -> tuple[T, U]:
    """``(first(), second())``, ``second`` on the helper thread while ``first`` runs here.

    Only worth it for calls that release the GIL (compiled JAX kernels, LAPACK). Runs
    both here in turn where :func:`count` is 1 or inside another call (either thread).
    """
    if available() < 2:
        return first(), second()
    if not _HELPER:
        _HELPER.append(ThreadPoolExecutor(max_workers=1, thread_name_prefix="rollnip-solve"))
    future = _HELPER[0].submit(_inside, second)
    _INSIDE.busy = True
    try:
        a = first()
    finally:
        _INSIDE.busy = False
        b = future.result()
    return a, b


def _inside(fn: Callable[[], T]) -> T:
    """``fn()`` on the helper thread, marked as inside :func:`on_two_threads`."""
    _INSIDE.busy = True
    try:
        return fn()
    finally:
        _INSIDE.busy = False
