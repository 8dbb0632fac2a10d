"""Child processes for scenarios and tests: ``interact …`` started, watched and always stopped."""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import sys
import tempfile
from collections.abc import Iterator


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
