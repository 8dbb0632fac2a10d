"""Child processes for scenarios and tests: ``interact …`` started, watched and always stopped."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass


def interact_command(*arguments: str) -> list[str]:
    """The command line of ``interact ARGUMENTS`` with this interpreter."""
    return [sys.executable, "-m", "sims.cli", *arguments]


@contextlib.contextmanager
def child_process(command: list[str]) -> Iterator[subprocess.Popen]:
    """Run ``command``; on exit terminate it (kill after 5 s). Its stdout and stderr go to files
    (``process.out``, ``process.log``), never to pipes nobody reads, so a chatty child cannot block."""
    out, log = tempfile.TemporaryFile(), tempfile.TemporaryFile()  # noqa: SIM115 (open for the child's lifetime, closed below)
    process = subprocess.Popen(command, stdout=out, stderr=log)
    process.out, process.log = out, log
    try:
        yield process
    finally:
        stop(process)
        out.close()
        log.close()


_BUSY_LOOP = """
import os, sys
if hasattr(os, "sched_setscheduler"):
    os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    os.sched_setaffinity(0, range(os.cpu_count() or 1))
while os.getppid() == int(sys.argv[1]):
    for _ in range(100_000):
        pass
"""


@contextlib.contextmanager
def cpu_stress(processes: int) -> Iterator[None]:
    """``processes`` busy-looping children for the duration of the block, then killed (a busy
    host for the benchmarks' stressed runs). Each runs under ordinary scheduling on every CPU,
    whatever this process's own (a child inheriting SCHED_FIFO would starve the loop it loads),
    and ends by itself when this process is gone (no orphan left spinning)."""
    children = [subprocess.Popen([sys.executable, "-c", _BUSY_LOOP, str(os.getpid())]) for _ in range(processes)]
    try:
        yield
    finally:
        for child in children:
            child.kill()
            child.wait()


@dataclass(frozen=True)
class Stalls:
    """A process stopped for ``length`` seconds every ``every`` seconds, from ``start_after`` seconds on
    (what a host that deschedules it does: a hypervisor taking its virtual CPU away)."""

    every: float
    length: float
    start_after: float = 0.0

    def __post_init__(self) -> None:
        if not (0.0 < self.length < self.every <= 60.0 and 0.0 <= self.start_after <= 600.0):
            raise ValueError(f"stalls need 0 < length < every <= 60 s and 0 <= start_after <= 600 s, got {self}")


@contextlib.contextmanager
def stalled(process: subprocess.Popen, stalls: Stalls | None) -> Iterator[list[float]]:
    """Stop ``process`` (SIGSTOP) and continue it (SIGCONT) as ``stalls`` says while the block runs; the
    list it yields holds each stall's length as it was [s]. The process is always continued on exit."""
    lengths: list[float] = []
    if stalls is None:
        yield lengths
        return
    done = threading.Event()

    def stall() -> None:
        if done.wait(stalls.start_after):
            return
        while process.poll() is None:  # send_signal does nothing to a process already reaped (its pid may be another's)
            stopped = time.perf_counter()
            process.send_signal(signal.SIGSTOP)
            try:
                done.wait(stalls.length)
            finally:
                process.send_signal(signal.SIGCONT)
            lengths.append(time.perf_counter() - stopped)
            if done.wait(stalls.every - stalls.length):
                return

    thread = threading.Thread(target=stall, daemon=True)
    thread.start()
    try:
        yield lengths
    finally:
        done.set()
        thread.join(5.0)
        process.send_signal(signal.SIGCONT)


def stop(process: subprocess.Popen) -> None:
    """Terminate, then kill if it has not ended within 5 s."""
    if process.poll() is None:
        process.terminate()
        try:
            process.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait(timeout=5.0)


def read(stream) -> str:
    """All a child wrote so far to one of its files."""
    stream.seek(0)
    return stream.read().decode(errors="replace")


def last_json_line(text: str) -> dict:
    """The last line of a child's output that is a JSON object (its summary)."""
    lines = [line for line in text.splitlines() if line.startswith("{")]
    if not lines:
        raise RuntimeError(f"no JSON summary in the child's output: {text[-1500:]!r}")
    return json.loads(lines[-1])
