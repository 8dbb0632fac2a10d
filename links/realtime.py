"""Real-time scheduling for a link's control loop on Linux: ``SCHED_FIFO``, CPU affinity, and the
CPUs' wake-up latency.

A plant server or a controller that shares its host with busy processes waits, when it wakes, for
the scheduler to give it a core; under ``SCHED_OTHER`` that wait grows with the load (measured in
``benchmarks/zenoh_link.py --stress``). Under ``SCHED_FIFO`` a waking loop preempts every ordinary
process at once, so the load stops mattering. Apply it at process start, before the Zenoh session
opens: Linux sets the policy per thread, and the session's threads (which receive the samples)
inherit it from the thread that creates them. The kernel's real-time throttling
(``/proc/sys/kernel/sched_rt_runtime_us``, 95 % by default) keeps a runaway loop from freezing the host.

On an idle host the wait is another one: a CPU with nothing to run halts, and a sample that arrives for
a halted CPU waits for it to come back (on a virtual machine, an exit to the hypervisor and back:
hundreds of µs). Linux's PM QoS (``/dev/cpu_dma_latency``) takes a bound on that exit latency from any
process that holds the file open; with 0 the idle CPUs poll instead of halting, at the price of cores
that look busy to the host (:func:`request_wakeup_latency`).
"""

from __future__ import annotations

import os
import struct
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


CPU_DMA_LATENCY = "/dev/cpu_dma_latency"
"""Linux's PM QoS file for the CPUs' wake-up latency (Documentation/power/pm_qos_interface.rst)."""
WAKEUP_LATENCY_MAX_US = 2_000_000_000
"""The largest bound the request takes [µs] (PM QoS's default: no bound)."""

_held_requests: list[int] = []  # open descriptors: a request lasts while its file stays open, to the process's end


def request_wakeup_latency(limit_us: int, path: str = CPU_DMA_LATENCY) -> str | None:
    """Ask that no CPU of this host enter an idle state whose exit takes longer than ``limit_us`` µs, for as
    long as this process lives (0: idle CPUs poll, never halt). The request is a 32-bit integer written to
    ``path`` kept open; it ends when the process exits. Returns None when held, else why not in one line
    (no such file, not permitted: the loop runs on without it).

    Raises:
        ValueError: a bound outside 0 … :data:`WAKEUP_LATENCY_MAX_US`.
    """
    if isinstance(limit_us, bool) or not isinstance(limit_us, int) or not 0 <= limit_us <= WAKEUP_LATENCY_MAX_US:
        raise ValueError(f"wake-up latency must be an integer in 0 … {WAKEUP_LATENCY_MAX_US} µs, got {limit_us!r}")
    try:
        descriptor = os.open(path, os.O_WRONLY)
    except OSError as error:
        return f"wake-up latency {limit_us} µs refused ({path}: {error.strerror or error}); running with the host's idle states"
    try:
        os.write(descriptor, struct.pack("=i", limit_us))
    except OSError as error:
        os.close(descriptor)
        return f"wake-up latency {limit_us} µs refused ({path}: {error.strerror or error}); running with the host's idle states"
    _held_requests.append(descriptor)
    return None
