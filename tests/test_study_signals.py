"""SIGTERM and Ctrl-C on a running ``rollnip sweep``: the workers stop at once, the store
is left resumable (lock released, finished points kept) and the exit code says why;
the workers also die when the main process is killed outright."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"),
                                reason="reads /proc to find the worker processes")

TOTAL = 41 * 4 * 2


def sweep_command(out: Path) -> list[str]:
    return [sys.executable, "-m", "rollnip", "sweep", "--cover", "sls",
            "--h0", "4e-3:-4e-3:41", "--es", "1e-5,2e-5,5e-5,1e-4", "--de", "1e-3,1e-2",
            "--workers", "2", "--engine", "processes", "--no-progress", "--out", str(out)]


def children(pid: int) -> list[int]:
    out = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                status = Path(f"/proc/{entry}/status").read_text()
            except OSError:
                continue
            if int(status.split("PPid:")[1].split()[0]) == pid:
                out.append(int(entry))
    return out


def running(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/status").read_text().split("State:")[1].split()[0]
    except (OSError, IndexError):
        return False
    return state != "Z"


def stored(out: Path) -> int:
    return len(list((out / "points").glob("*.npz")))


def start_and_wait_for_points(out: Path, n: int = 20) -> tuple[subprocess.Popen, list[int]]:
    """Start the sweep in its own process group; return once it stored ``n`` points
    (the workers are busy then), with the pids of its worker processes."""
    proc = subprocess.Popen(sweep_command(out), start_new_session=True, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 60.0
    while stored(out) < n:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "the sweep stored no point in 60 s"
        time.sleep(0.05)
    workers = children(proc.pid)
    assert len(workers) >= 2, workers
    return proc, workers


def gone_within(pids: list[int], seconds: float) -> list[int]:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        left = [p for p in pids if running(p)]
        if not left:
            return []
        time.sleep(0.05)
    return [p for p in pids if running(p)]


@pytest.mark.parametrize(("name", "to_group", "code"), [
    ("SIGTERM", False, 143),  # to the main process alone (kill PID)
    ("SIGINT", True, 130),    # Ctrl-C: the whole process group
])
def test_a_signal_stops_the_workers_releases_the_store_and_a_rerun_resumes(
        name, to_group, code, tmp_path: Path):
    out = tmp_path / "study"
    proc, workers = start_and_wait_for_points(out)
    t0 = time.monotonic()
    (os.killpg if to_group else os.kill)(proc.pid, getattr(signal, name))
    try:
        stdout, stderr = proc.communicate(timeout=10)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    took = time.monotonic() - t0
    assert proc.returncode == code, stderr
    assert took < 3.0, f"{took:.2f} s to stop"
    assert not gone_within(workers, 1.0), "worker processes outlived the sweep"
    assert stderr.count("\n") == 1 and f"interrupted ({name})" in stderr, stderr
    assert not (out / "study.lock").exists()
    kept = stored(out)
    assert 20 <= kept < TOTAL
    if name != "SIGTERM":
        return
    again = subprocess.run(sweep_command(out), capture_output=True, text=True, timeout=120)
    assert again.returncode == 0, again.stderr
    m = re.search(r"(\d+) of (\d+) points done \((\d+) solved now, (\d+) already stored\)",
                  again.stdout)
    assert m, again.stdout
    assert [int(g) for g in m.groups()] == [TOTAL, TOTAL, TOTAL - kept, kept]


def test_the_workers_die_with_a_killed_main_process(tmp_path: Path):
    out = tmp_path / "study"
    proc, workers = start_and_wait_for_points(out)
    os.kill(proc.pid, signal.SIGKILL)  # no handler runs: the workers must notice alone
    proc.communicate(timeout=10)
    left = gone_within(workers, 2.0)
    for pid in left:  # do not leave them behind on a failure
        os.kill(pid, signal.SIGKILL)
    assert not left, "worker processes outlived a killed sweep"
