"""Loss and reordering from the header's (stream, seq): one tracker per received kind.

Rules, with d = (seq − last) mod 2³²:
* a new stream id starts a new count (the sender restarted: not a loss, counted in ``streams``);
* 0 < d < 2³¹: the message is new; d − 1 messages in between were lost (``lost``);
* otherwise (d = 0 or a seq behind the newest): a duplicate or a late arrival (``out_of_order``),
  which the receiver drops (a newer value already superseded it). A late arrival was also counted
  in ``lost`` when the newer one overtook it: over one Zenoh session (TCP, one path) messages do not
  overtake each other, so a non-zero ``out_of_order`` is itself the sign to look at.
"""

from __future__ import annotations

_WRAP = 1 << 32
_HALF = 1 << 31


def ticks_after(seq: int, earlier: int) -> int:
    """How many ticks ``seq`` is after ``earlier`` (negative: before), modulo 2³²."""
    difference = (seq - earlier) % _WRAP
    return difference - _WRAP if difference >= _HALF else difference


class SequenceTracker:
    """Counts what arrived, what was lost and what came out of order (see the module docstring)."""

    def __init__(self) -> None:
        self.stream: int | None = None
        self.last: int | None = None
        self.received = 0
        self.lost = 0
        self.out_of_order = 0
        self.streams = 0

    def accept(self, stream: int, seq: int) -> bool:
        """Record one arrival; True if it is newer than everything before it on its stream."""
        if stream != self.stream:
            self.stream, self.last = stream, seq
            self.streams += 1
            self.received += 1
            return True
        gap = (seq - self.last) % _WRAP
        if 0 < gap < _HALF:
            self.lost += gap - 1
            self.last = seq
            self.received += 1
            return True
        self.out_of_order += 1
        return False

    def counts(self) -> dict[str, int]:
        return {"received": self.received, "lost": self.lost, "out_of_order": self.out_of_order, "streams": self.streams}
