"""Python's garbage collector in a real-time loop: what it costs, and how a loop keeps it short.

A full (generation 2) collection walks every object the interpreter tracks: with the package's
imports (numpy, Pinocchio, MuJoCo, numba, Zenoh: ≈ 10⁵ objects) that took 25–60 ms here, longer than
the plant's 20 ms torque deadline, so one collection that lands in a controller's tick silences it
and the plant holds. Nothing a warmed-up loop allocates per tick lives long, so the objects a full
collection would walk are the ones loaded at start-up. :func:`freeze_after_warmup` collects once
and moves them into the permanent generation (:func:`gc.freeze`), which collections skip: the
collector stays on for what the loop itself creates, and a full collection then walks only that.
:class:`CollectorPauses` notes every collection's generation and duration (``gc.callbacks``), so a
run can say whether a late answer coincided with one.
"""

from __future__ import annotations

import gc
import time
from typing import Self


def freeze_after_warmup() -> int:
    """Collect everything once, then exempt every object alive now from later collections
    (:func:`gc.freeze`); call it when the loop has built what it keeps. Returns how many objects
    the collector now skips."""
    gc.collect()
    gc.freeze()
    return gc.get_freeze_count()


class CollectorPauses:
    """Every garbage collection while installed: its generation, when it started and how long it
    took (``time.perf_counter()``, [s]). A context manager: installed on entry, removed on exit."""

    def __init__(self) -> None:
        self.generation: list[int] = []
        self.started: list[float] = []
        self.seconds: list[float] = []
        self._start = 0.0

    def _note(self, phase: str, info: dict) -> None:
        now = time.perf_counter()
        if phase == "start":
            self._start = now
            return
        self.generation.append(info["generation"])
        self.started.append(self._start)
        self.seconds.append(now - self._start)

    def __enter__(self) -> Self:
        gc.callbacks.append(self._note)
        return self

    def __exit__(self, *exc: object) -> None:
        gc.callbacks.remove(self._note)

    def longest(self) -> float:
        """The longest pause so far [s] (0 without any)."""
        return max(self.seconds, default=0.0)
