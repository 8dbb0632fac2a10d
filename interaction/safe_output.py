"""The step every law ends with: finiteness check, output limits, hold-on-fault, counters.

Safe action (the same for every law that ends here): when a measurement is not plausible (not
finite, or finite but absurd: see :func:`~interaction.validation.all_plausible`, a rotation that
is not one), or the law's own result is not finite, the last valid command is returned again
(zero before the first one), with ``fault`` set on the command and the event counted in
:attr:`SafeOutput.diagnostics`. The held command is limited again along the rate of this tick
when that rate is known: a command that was within the power limit along yesterday's twist may
not be along today's. The caller (platform or link) decides when a run of faults becomes a
failsafe.

Which check catches what: a law checks the *measured* state (and references) on entry and
answers ``INVALID_MEASUREMENT``; the platform's model terms (Λ, μ, γ, M, …) are checked through
the result they enter, so a broken model shows as ``NONFINITE_RESULT``.
"""

from __future__ import annotations

import math
from typing import Generic, Protocol, TypeVar

import numpy as np

from interaction.types import Diagnostics, Fault, Limited, TorqueCommand, WrenchCommand
from interaction.validation import all_plausible

_NO_FAULT, _NOT_LIMITED = Fault.NONE, Limited.NONE  # module constants: an enum member's attribute lookup costs more on the per-tick path

Command = TypeVar("Command", WrenchCommand, TorqueCommand)


class OutputLimits(Protocol):
    def apply(self, value: np.ndarray, rate: np.ndarray) -> tuple[np.ndarray, Limited]:
        """Return the limited output and the limits that acted."""
        ...


class SafeOutput(Generic[Command]):
    """Finishes a law's tick for an output of fixed dimension (see the module docstring)."""

    def __init__(self, dimension: int, limits: OutputLimits, command_type: type[Command]) -> None:
        self.limits = limits
        self.diagnostics = Diagnostics()
        self._command_type = command_type
        self._last = np.zeros(dimension)
        self._last.setflags(write=False)

    @property
    def last(self) -> np.ndarray:
        """The last valid output (zero before the first; read-only): what :meth:`hold` repeats."""
        return self._last

    def hold(self, fault: Fault, rate: np.ndarray | None = None) -> Command:
        """The safe action: repeat the last valid output, limited along ``rate`` if it is plausible
        (the twist or joint velocity measured this tick; None or not plausible: as it was)."""
        value, limited = self._last, Limited.NONE
        if rate is not None and all_plausible(rate):
            value, limited = self.limits.apply(self._last, rate)
        self.diagnostics.record(limited, fault)
        return self._command_type(value, limited, fault)

    def finish(self, value: np.ndarray, rate: np.ndarray) -> Command:
        """Limit a freshly computed output (``rate``: the twist or joint velocity it acts on)."""
        if not math.isfinite(value.dot(value)):  # NaN, Inf, or so large that it overflows
            return self.hold(Fault.NONFINITE_RESULT, rate)
        value, limited = self.limits.apply(value, rate)
        value.setflags(write=False)
        self._last = value
        self.diagnostics.record(limited, _NO_FAULT)
        return self._command_type(value, limited, _NO_FAULT)

    def accept(self, value: np.ndarray) -> None:
        """Take an output its caller computed, found finite and limited in compiled code (a fused
        tick: see :attr:`~interaction.impedance.SpatialImpedance.compiled_gains`), as :meth:`finish`
        takes one that no limit changed: it becomes the held output (made read-only) and is counted."""
        value.setflags(write=False)
        self._last = value
        self.diagnostics.record(_NOT_LIMITED, _NO_FAULT)

    def reset(self) -> None:
        """Forget the held output (e.g. when a controller restarts on a new plant)."""
        self._last = np.zeros_like(self._last)
        self._last.setflags(write=False)
