"""When the host takes a CPU away from every thread of this machine: a probe on each CPU.

A control loop's timing contract (:mod:`sims.servers.plant_server`) gives each command one period; a
command is late when its round trip does not fit. On a virtual machine the hypervisor can stop a
virtual CPU for milliseconds, and a thread that was on it (the loop's, or one of Zenoh's that carries a
sample) stops with it: no policy inside the guest moves it, ``SCHED_FIFO`` included. Such a stall is
the host's, not the loop's, and no design with a shorter slack than the stall can hide it.

The probe tells the two apart. On each CPU a process pinned there, at ``SCHED_FIFO``
:data:`PROBE_PRIORITY` (above any loop; ordinary scheduling where refused, and then it says so), sleeps
to a grid of :data:`PROBE_PERIOD` and notes every wake-up later than :data:`STALL_THRESHOLD`: the
interval [due, woke] in which nothing of lower priority could have run on that CPU either. It does no
work between wake-ups (≈ 4,000 wake-ups a second per CPU, a few µs each). Times are
``time.perf_counter()`` (CLOCK_MONOTONIC on Linux: one clock for every process of a host).
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np

PROBE_PERIOD = 250e-6
"""The probe's grid [s]: a stall shorter than this can go unseen, and a seen one is measured to within it."""
STALL_THRESHOLD = 200e-6
"""A wake-up later than this is a stall [s] (a pinned ``SCHED_FIFO`` sleeper on an idle CPU wakes within ≈ 60 µs)."""
PROBE_PRIORITY = 90
"""The probes' ``SCHED_FIFO`` priority: above the loops' (50 by default), below the kernel's own watchdogs (99)."""
LENGTHS = (0.5e-3, 1e-3, 2e-3, 4e-3)
"""The stall lengths :meth:`HostStalls.summary` counts over [s]."""


@dataclass(frozen=True)
class HostStalls:
    """What the probes saw.

    Attributes:
        intervals: per CPU, rows (due, woke) [s, ``time.perf_counter()``]: when its probe could not run.
        seconds: how long the probes ran [s].
        fifo: whether every probe ran under ``SCHED_FIFO`` :data:`PROBE_PRIORITY` (False: ordinary
            scheduling, so a busy loop's own threads also show as stalls).
    """

    intervals: dict[int, np.ndarray] = field(default_factory=dict)
    seconds: float = 0.0
    fifo: bool = True

    def longest_in(self, start: float, end: float) -> float:
        """The longest time one CPU was stalled inside [start, end] [s] (0 when none)."""
        longest = 0.0
        for rows in self.intervals.values():
            if len(rows):
                overlap = np.minimum(rows[:, 1], end) - np.maximum(rows[:, 0], start)
                longest = max(longest, float(overlap.max()))
        return longest

    def summary(self) -> dict:
        """Per CPU: stalls a second longer than each of :data:`LENGTHS`, and the longest [ms]; the share of
        stalls over 1 ms that another CPU's probe also saw stalled at the same time (the whole machine stopped)."""
        seconds = max(self.seconds, 1e-9)
        cpus = {}
        for cpu, rows in sorted(self.intervals.items()):
            lengths = rows[:, 1] - rows[:, 0] if len(rows) else np.zeros(0)
            cpus[cpu] = {
                **{f"over_{1e3 * length:g}ms_per_s": float(np.sum(lengths > length)) / seconds for length in LENGTHS},
                "longest_ms": 1e3 * float(lengths.max()) if len(lengths) else 0.0,
            }
        long_stalls = [(cpu, row) for cpu, rows in self.intervals.items() for row in rows if row[1] - row[0] > 1e-3]
        shared = sum(any(other != cpu and HostStalls({other: rows}).longest_in(*row) > 0 for other, rows in self.intervals.items()) for cpu, row in long_stalls)
        return {"seconds": self.seconds, "fifo": self.fifo, "cpus": cpus, "shared_share": shared / len(long_stalls) if long_stalls else math.nan}


def probe(cpu: int, seconds: float) -> tuple[list[tuple[float, float]], bool]:
    """Run one probe on ``cpu`` for ``seconds`` (or until SIGTERM) in this process: its stall intervals and
    whether it ran under ``SCHED_FIFO``. Changes this process's affinity and policy."""
    os.sched_setaffinity(0, {cpu})
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(PROBE_PRIORITY))
        fifo = True
    except OSError:
        fifo = False
    stopped = []
    signal.signal(signal.SIGTERM, lambda *_: stopped.append(True))
    stalls: list[tuple[float, float]] = []
    start = time.perf_counter()
    due = start
    while not stopped and due - start < seconds:
        due += PROBE_PERIOD
        remaining = due - time.perf_counter()
        if remaining > 0:
            time.sleep(remaining)
        woke = time.perf_counter()
        if woke - due > STALL_THRESHOLD:
            stalls.append((due, woke))
            due += (woke - due) // PROBE_PERIOD * PROBE_PERIOD  # the grid resumes after the stall, not in a burst
    return stalls, fifo


@contextmanager
def probing_host(cpus: frozenset[int] | None = None, *, limit: float = 3600.0) -> Iterator[list[HostStalls]]:
    """Probe ``cpus`` (all this process may use: None) while the block runs; the list it yields holds the
    :class:`HostStalls` once the block is left. Every probe stops with the block (SIGTERM), or after
    ``limit`` seconds.

    Raises:
        ValueError: CPUs this host does not have, or a limit outside (0, 86400] s.
    """
    available = frozenset(os.sched_getaffinity(0))
    cpus = available if cpus is None else cpus
    if not cpus or not cpus <= available:
        raise ValueError(f"CPUs {sorted(cpus)} are not a non-empty subset of {sorted(available)}")
    if not 0.0 < limit <= 86400.0:
        raise ValueError(f"limit must be in (0, 86400] s, got {limit!r}")
    children = {cpu: subprocess.Popen([sys.executable, "-m", "links.host_stalls", str(cpu), repr(limit)], stdout=subprocess.PIPE, text=True) for cpu in sorted(cpus)}
    result: list[HostStalls] = []
    started = time.perf_counter()
    try:
        for child in children.values():  # each says when it is probing
            child.stdout.readline()
        yield result
    finally:
        seconds = time.perf_counter() - started
        intervals, fifo = {}, True
        for cpu, child in children.items():
            child.send_signal(signal.SIGTERM)
            try:
                output, _ = child.communicate(timeout=10.0)
                report = json.loads(output or "{}")
            except (subprocess.TimeoutExpired, json.JSONDecodeError):
                child.kill()
                child.wait()
                report = {}
            intervals[cpu] = np.array(report.get("stalls", []), dtype=float).reshape(-1, 2)
            fifo = fifo and bool(report.get("fifo", False))
        result.append(HostStalls(intervals, seconds, fifo))


def measure_host_stalls(seconds: float, cpus: frozenset[int] | None = None) -> HostStalls:
    """Probe ``cpus`` for ``seconds`` of an otherwise untouched host.

    Raises:
        ValueError: a time outside (0, 86400] s, or CPUs this host does not have.
    """
    if not 0.0 < seconds <= 86400.0:
        raise ValueError(f"seconds must be in (0, 86400], got {seconds!r}")
    with probing_host(cpus, limit=seconds + 60.0) as result:
        time.sleep(seconds)
    return result[0]


if __name__ == "__main__":  # one probe: python -m links.host_stalls CPU LIMIT_SECONDS
    print("probing", flush=True)
    found, granted = probe(int(sys.argv[1]), float(sys.argv[2]))
    print(json.dumps({"stalls": found, "fifo": granted}))
