"""Real-time scheduling for a link's control loop on Linux: ``SCHED_FIFO`` and CPU affinity.

A plant server or a controller that shares its host with busy processes waits, when it wakes, for
the scheduler to give it a core; under ``SCHED_OTHER`` that wait grows with the load (measured in
``benchmarks/zenoh_link.py --stress``). Under ``SCHED_FIFO`` a waking loop preempts every ordinary
process at once, so the load stops mattering. Apply it at process start, before the Zenoh session
opens: Linux sets the policy per thread, and the session's threads (which receive the samples)
inherit it from the thread that creates them. The kernel's real-time throttling
(``/proc/sys/kernel/sched_rt_runtime_us``, 95 % by default) keeps a runaway loop from freezing the host.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

FIFO_PRIORITIES = range(1, 100)
"""The priorities ``SCHED_FIFO`` takes (Linux: 1 … 99)."""


@dataclass(frozen=True)
class Scheduling:
    """What the loop asked for and got.

    Attributes:
        fifo_priority: the ``SCHED_FIFO`` priority in effect (None: ordinary scheduling).
        cpus: the CPUs the process may run on.
        refused: why a request was not granted, one line each (empty: all granted).
    """

    fifo_priority: int | None
    cpus: frozenset[int]
    refused: tuple[str, ...]

    def as_json(self) -> dict:
        """``{"sched_fifo": priority or null, "cpus": [...]}`` for a status or a summary."""
        return {"sched_fifo": self.fifo_priority, "cpus": sorted(self.cpus)}


def apply_scheduling(fifo_priority: int | None = None, cpus: frozenset[int] | None = None) -> Scheduling:
    """Put the calling thread (and the threads it starts afterwards) under ``SCHED_FIFO`` at
    ``fifo_priority`` and on ``cpus``; a request the host refuses (no ``CAP_SYS_NICE``, not Linux)
    is reported in ``refused`` and the loop runs on as it was.

    Raises:
        ValueError: a priority outside 1 … 99, or CPUs this host does not have (empty included).
    """
    if fifo_priority is not None and fifo_priority not in FIFO_PRIORITIES:
        raise ValueError(f"SCHED_FIFO priority must be in 1 … 99, got {fifo_priority!r}")
    refused: list[str] = []
    if cpus is not None:
        available = frozenset(range(os.cpu_count() or 1))
        if not cpus or not cpus <= available:
            raise ValueError(f"CPUs {sorted(cpus)} are not a non-empty subset of this host's {sorted(available)}")
        try:
            os.sched_setaffinity(0, cpus)
        except (OSError, AttributeError) as error:
            refused.append(f"CPU affinity {sorted(cpus)} refused: {error}")
    if fifo_priority is not None:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(fifo_priority))
        except (OSError, AttributeError) as error:
            refused.append(f"SCHED_FIFO {fifo_priority} refused ({error}); running under ordinary scheduling")
    return current_scheduling(tuple(refused))


def current_scheduling(refused: tuple[str, ...] = ()) -> Scheduling:
    """The calling thread's scheduling now."""
    granted = hasattr(os, "sched_getscheduler") and os.sched_getscheduler(0) == os.SCHED_FIFO
    priority = os.sched_getparam(0).sched_priority if granted else None
    affinity = frozenset(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else frozenset()
    return Scheduling(priority, affinity, refused)
