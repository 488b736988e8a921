"""Progress of long solves: the continuation core reports each accepted step here.

The core calls :func:`step` with its parameter value; a driver names what the
parameter is with :func:`stage` (``"H0/R"``, and how to turn the continuation's
variable into a value, e.g. ``exp`` for a trace in log Es). A front end that wants
progress lines installs a sink with :func:`report_to`; without one every call is a
no-op. The sink is held in a :class:`contextvars.ContextVar`, so nothing leaks
between threads or runs.

>>> lines = []
>>> with report_to(lines.append, after=0.0):
...     with stage("H0/R"):
...         step(1e-3)
>>> lines
['continuation: step 1, H0/R = 0.001']
"""

from __future__ import annotations

import contextlib
import contextvars
import math
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field


@dataclass
class _Sink:
    write: Callable[[str], None]
    after: float
    start: float = field(default_factory=time.perf_counter)
    steps: int = 0
    shown: bool = False


_SINK: contextvars.ContextVar[_Sink | None] = contextvars.ContextVar("rollnip_progress",
                                                                    default=None)
_STAGE: contextvars.ContextVar[tuple[str, Callable[[float], float]]] = contextvars.ContextVar(
    "rollnip_progress_stage", default=("parameter", float))


@contextlib.contextmanager
def report_to(write: Callable[[str], None], after: float = 2.0,
              done: Callable[[], None] | None = None) -> Iterator[None]:
    """Send progress lines to ``write`` once the work has taken ``after`` seconds;
    ``done`` is called at the end if any line was shown."""
    sink = _Sink(write, after)
    token = _SINK.set(sink)
    try:
        yield
    finally:
        _SINK.reset(token)
        if sink.shown and done is not None:
            done()


@contextlib.contextmanager
def stage(label: str, to_value: Callable[[float], float] = float) -> Iterator[None]:
    """Name the continuation parameter of the enclosed work (``to_value``: from the
    continuation's variable to the value shown, e.g. ``math.exp`` for log Es)."""
    token = _STAGE.set((label, to_value))
    try:
        yield
    finally:
        _STAGE.reset(token)


#: an interrupt to raise at the next step (a signal handler's exception can be swallowed
#: when the signal lands in a native callback; the work then stops here instead)
_STOP: list[BaseException] = []


def stop_at_next_step(exc: BaseException) -> None:
    """Raise ``exc`` at the next continuation step (called from a signal handler)."""
    _STOP[:] = [exc]


def clear_stop() -> None:
    _STOP.clear()


def step(lam: float) -> None:
    """One accepted continuation step at parameter ``lam`` (cheap without a sink); raises
    a pending interrupt (:func:`stop_at_next_step`)."""
    if _STOP:
        raise _STOP.pop()
    sink = _SINK.get()
    if sink is None:
        return
    sink.steps += 1
    if time.perf_counter() - sink.start < sink.after:
        return
    label, to_value = _STAGE.get()
    try:
        value = to_value(lam)
    except (OverflowError, ValueError):
        value = math.nan
    sink.shown = True
    sink.write(f"continuation: step {sink.steps}, {label} = {value:.4g}")
