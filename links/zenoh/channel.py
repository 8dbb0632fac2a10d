"""A key's messages received in the control thread itself, with a watchdog that wakes it.

The :class:`~links.zenoh.endpoint.Inbox` decodes on Zenoh's callback thread and wakes the control
thread through a condition variable: that hand-off cost ≈ 60 µs at the median here, and the callback
needs the interpreter's lock, so it waits while the control thread computes. A Zenoh handler channel
keeps Python off Zenoh's thread: the sample waits in Zenoh's own queue, and the control thread,
blocked in ``recv()`` (which releases the lock), takes and decodes it (``benchmarks/zenoh_link.py
--receive-paths``: the fastest path measured). A ring channel drops the oldest sample when full
rather than block Zenoh's thread; a dropped state shows as lost in the sequence counts.

``recv()`` takes no timeout in zenoh 1.x, so a loop blocked in it would never notice a silent peer.
A watchdog thread puts a wake-up sample on the same key, session-local (never on the wire), when
:meth:`WakeableChannel.receive` has not returned for ``wake_after`` seconds: ``receive`` then returns
no message, and the loop can check its peer, its limits, and stop. The wake-up is a random token
drawn per channel; a remote sample can never pass for one (a malformed one is dropped and counted).
"""

from __future__ import annotations

import os
import threading
import time

import zenoh

from links.zenoh.sequence import SequenceTracker
from links.zenoh.wire import Kind, Message, valid_message


class WakeableChannel:
    """The valid messages on one key, received by the control thread (see the module docstring).

    Args:
        session: the Zenoh session to subscribe (and wake itself) with.
        key: the key expression.
        kinds: the message kinds this key carries (others are malformed here).
        joints: the joint count a joint-space message must have here (None: any).
        capacity: samples Zenoh keeps unread (the oldest dropped beyond).
        wake_after: how long :meth:`receive` may stay blocked before the watchdog wakes it [s].

    Raises:
        ValueError: a capacity below 1, or a ``wake_after`` that is not a positive finite time.
    """

    def __init__(self, session: zenoh.Session, key: str, kinds: frozenset[Kind], *, joints: int | None = None, capacity: int = 256, wake_after: float = 0.1) -> None:
        if type(capacity) is not int or capacity < 1:
            raise ValueError(f"capacity must be a positive integer, got {capacity!r}")
        if not 0.0 < wake_after < 3600.0:
            raise ValueError(f"wake_after must be in (0, 3600) s, got {wake_after!r}")
        self.kinds, self.joints, self.wake_after = kinds, joints, wake_after
        self.tracker = SequenceTracker()
        self.malformed = 0
        self.wakes = 0
        """Times :meth:`receive` was woken by the watchdog."""
        self.arrival_time = -float("inf")
        """``time.perf_counter()`` when the newest valid message was taken."""
        self._session, self._key = session, key
        self._token = os.urandom(16)
        self._returned = time.perf_counter()
        self._subscriber = session.declare_subscriber(key, zenoh.handlers.RingChannel(capacity))
        self._closed = threading.Event()
        self._watchdog = threading.Thread(target=self._watch, name=f"wake {key}", daemon=True)
        self._watchdog.start()

    def _watch(self) -> None:
        while not self._closed.wait(self.wake_after / 2):
            if time.perf_counter() - self._returned >= self.wake_after:
                self.wake()

    def wake(self) -> None:
        """Make a blocked (or the next) :meth:`receive` return."""
        try:
            self._session.put(self._key, self._token, allowed_destination=zenoh.Locality.SESSION_LOCAL)
        except zenoh.ZError:  # the session is closing: nothing left to wake
            pass

    def receive(self) -> list[tuple[float, Message]]:
        """Block until samples are in; the valid messages among them, oldest first, each with the
        ``time.perf_counter()`` it was taken at (empty when only the watchdog's wake-up came, and at
        once when the channel is :attr:`closed`)."""
        messages: list[tuple[float, Message]] = []
        if self.closed:
            return messages
        try:
            sample = self._subscriber.recv()
        except zenoh.ZError:  # the session closed under the blocked receive
            self._closed.set()
            return messages
        while sample is not None:
            payload = sample.payload.to_bytes()
            if payload == self._token:
                self.wakes += 1
            else:
                message = valid_message(payload, self.kinds, self.joints)
                if message is None:
                    self.malformed += 1
                elif self.tracker.accept(message.header.stream, message.header.seq):
                    self.arrival_time = time.perf_counter()
                    messages.append((self.arrival_time, message))
            sample = self._subscriber.try_recv()
        self._returned = time.perf_counter()
        return messages

    def counts(self) -> dict[str, int]:
        return {**self.tracker.counts(), "malformed": self.malformed, "wakes": self.wakes}

    @property
    def closed(self) -> bool:
        """Undeclared, or its session closed: :meth:`receive` returns no message, at once."""
        return self._closed.is_set()

    def undeclare(self) -> None:
        """Stop the watchdog, release a receive blocked in another thread, and undeclare the subscriber
        (zenoh 1.x refuses that under a blocked ``recv()``, "Already borrowed": closing the session
        then ends the receive)."""
        self._closed.set()
        self.wake()
        self._watchdog.join()
        try:
            self._subscriber.undeclare()
        except (zenoh.ZError, RuntimeError):
            pass
