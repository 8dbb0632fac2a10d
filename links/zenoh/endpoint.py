"""One side of the Zenoh link: a session with the robot's publishers, inboxes, presence and queries.

Subscriber callbacks run on a Zenoh thread: they only decode, check and store (an :class:`Inbox`),
and wake the waiting control loop; nothing is published from inside a callback (a BLOCK put from
a callback was seen to stall the session here). Every sample is validated on arrival: one that
does not decode, is of a kind the key does not carry, or has the wrong joint count, is dropped and
counted (``malformed``);
one older than what was already received is dropped and counted by the :class:`SequenceTracker`.
"""

from __future__ import annotations

import collections
import json
import math
import os
import threading
import time
from collections.abc import Callable
from typing import Self

import zenoh

from interaction.errors import InteractionError
from links.zenoh.channel import WakeableChannel
from links.zenoh.keys import RobotKeys
from links.zenoh.sequence import SequenceTracker
from links.zenoh.session import SessionOptions
from links.zenoh.wire import Kind, Message, valid_message


class PeerNotFound(InteractionError, ConnectionError, TimeoutError):
    """The other side of the link did not show on a key in time: no liveliness token, or no reply.

    A :class:`ConnectionError` and a :class:`TimeoutError` both, so callers that catch either
    keep working.

    Attributes:
        peer: who was expected (``"plant"``, ``"controller"``).
        key: the key expression waited on.
        timeout: how long was waited [s].
        reply: True when a reply to a query was awaited, False when a liveliness token was.
    """

    def __init__(self, peer: str, key: str, timeout: float, *, reply: bool = False) -> None:
        self.peer, self.key, self.timeout, self.reply = peer, key, timeout, reply
        awaited = f"no reply from the {peer}" if reply else f"no {peer}"
        super().__init__(f"{awaited} on {key} within {timeout} s")


class Inbox:
    """The valid messages on one key, newest last, with counters; a control loop waits on it.

    Args:
        kinds: the message kinds this key carries (others are malformed here).
        backlog: how many unread messages are kept for :meth:`take` (older ones are dropped and
            counted in ``overflowed``); 0 keeps only the newest (:meth:`latest`, :meth:`wait`).
        single_sender: follow one sender only: the first stream whose message is accepted owns
            the inbox (``owner``); messages of any other stream are dropped and counted
            (``foreign``, and per stream in ``refused_streams``) until :meth:`release` — a plant obeys
            one controller, and a second one (or a stale instance) cannot fight it.
        joints: the joint count n a joint-space message must have here (others are malformed).
        check: the receiver's value check: a reason to refuse a well-formed message (dropped,
            counted in ``refused`` and by reason in ``refusals``; the owner's still counts as received,
            not lost), or None to accept it. A refused message neither claims nor keeps ownership.
    """

    REFUSED_STREAMS = 8
    """How many foreign streams ``refused_streams`` remembers (the most recent)."""

    def __init__(
        self,
        kinds: frozenset[Kind],
        backlog: int = 0,
        *,
        single_sender: bool = False,
        joints: int | None = None,
        check: Callable[[Message], str | None] | None = None,
    ) -> None:
        self.kinds = kinds
        self.joints = joints
        self.single_sender = single_sender
        self.check = check
        self.foreign = 0
        self.owner: int | None = None
        """With ``single_sender``: the stream obeyed (None: free, the next accepted message claims it)."""
        self.owner_heard = -math.inf
        """``time.perf_counter()`` of the owner's newest accepted message."""
        self.claims = 0
        self.refused_streams: dict[int, int] = {}
        self.refused = 0
        self.refusals: collections.Counter[str] = collections.Counter()
        self._unread: collections.deque[tuple[float, Message]] = collections.deque(maxlen=backlog)
        self.overflowed = 0
        self.tracker = SequenceTracker()
        self.malformed = 0
        self._latest: Message | None = None
        self._arrivals = 0
        self.arrival_time = -math.inf
        """``time.perf_counter()`` when the newest message arrived."""
        self._condition = threading.Condition()

    def on_sample(self, sample: zenoh.Sample) -> None:
        """Zenoh thread: decode, check, keep if newest, wake the waiter."""
        message = valid_message(sample.payload.to_bytes(), self.kinds, self.joints)
        if message is None:
            self.malformed += 1
            return
        reason = None if self.check is None else self.check(message)
        with self._condition:
            stream = message.header.stream
            if reason is not None:
                self.refused += 1
                self.refusals[reason] += 1
                if not self.single_sender or stream == self.owner:
                    self.tracker.accept(stream, message.header.seq)  # received, not lost
                return
            if self.single_sender:
                if self.owner is None:
                    self.owner, self.claims = stream, self.claims + 1
                elif stream != self.owner:
                    self.foreign += 1
                    self.refused_streams[stream] = self.refused_streams.pop(stream, 0) + 1  # newest last
                    if len(self.refused_streams) > self.REFUSED_STREAMS:
                        del self.refused_streams[next(iter(self.refused_streams))]
                    return
            if self.tracker.accept(stream, message.header.seq):
                self.arrival_time = self.owner_heard = time.perf_counter()
                if self._unread.maxlen:
                    self.overflowed += len(self._unread) == self._unread.maxlen
                    self._unread.append((self.arrival_time, message))
                self._latest = message
                self._arrivals += 1
                self._condition.notify_all()

    def release(self) -> None:
        """With ``single_sender``: free the inbox; the next accepted message's stream, whichever it is, owns it."""
        with self._condition:
            self.owner = None

    def latest(self) -> tuple[int, Message | None]:
        """(arrivals so far, newest message)."""
        with self._condition:
            return self._arrivals, self._latest

    def wait(self, after: int, deadline: float, accept: Callable[[Message], bool] | None = None) -> tuple[int, Message | None]:
        """Wait until a message newer than arrival number ``after`` (and accepted by ``accept``)
        is in, or ``time.perf_counter()`` passes ``deadline``; returns :meth:`latest` either way."""
        with self._condition:
            while True:
                if self._arrivals > after:
                    if accept is None or accept(self._latest):
                        return self._arrivals, self._latest
                    after = self._arrivals  # not the one we wait for: wait for a newer one
                remaining = deadline - time.perf_counter()
                if remaining <= 0:
                    return self._arrivals, self._latest
                self._condition.wait(remaining)

    def take(self) -> list[Message]:
        """The messages that arrived since the last take, oldest first (at most ``backlog``)."""
        return [message for _, message in self.take_stamped()]

    def take_stamped(self) -> list[tuple[float, Message]]:
        """:meth:`take` with each message's arrival time (``time.perf_counter()``)."""
        with self._condition:
            unread = list(self._unread)
            self._unread.clear()
            return unread

    def counts(self) -> dict[str, int]:
        return {**self.tracker.counts(), "malformed": self.malformed, "refused": self.refused, "overflowed": self.overflowed, "foreign": self.foreign}


class Presence:
    """Which liveliness tokens on a key expression are alive (history included, so a token that
    predates us counts); ``alive``: any of them."""

    def __init__(self, session: zenoh.Session, key: str) -> None:
        self.alive_keys: set[str] = set()
        self.seen_keys: set[str] = set()
        self.appeared = 0
        self.vanished = 0
        self._changed = threading.Event()
        self._subscriber = session.liveliness().declare_subscriber(key, self._on_sample, history=True)

    @property
    def alive(self) -> bool:
        return bool(self.alive_keys)

    def gone(self, key: str) -> bool:
        """The token on ``key`` was seen alive and has vanished since."""
        return key in self.seen_keys and key not in self.alive_keys

    def _on_sample(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        if sample.kind == zenoh.SampleKind.PUT:
            self.alive_keys.add(key)
            self.seen_keys.add(key)
            self.appeared += 1
        else:
            self.alive_keys.discard(key)
            self.vanished += 1
        self._changed.set()

    def wait_alive(self, timeout: float) -> bool:
        end = time.perf_counter() + timeout
        while not self.alive:
            remaining = end - time.perf_counter()
            if remaining <= 0:
                return False
            self._changed.wait(min(remaining, 0.05))
            self._changed.clear()
        return True


class LinkEndpoint:
    """A Zenoh session bound to one robot's keys (:mod:`links.zenoh.keys`).

    Args:
        options: how to open the session.
        keys: the robot's key expressions.
    """

    def __init__(self, options: SessionOptions, keys: RobotKeys) -> None:
        self.options = options
        self.keys = keys
        self.session = options.open()
        self.stream = int.from_bytes(os.urandom(4), "little")
        """This sender's stream id (:mod:`links.zenoh.wire`): new at every start."""
        self._declared: list = []

    def publisher(self, key: str) -> zenoh.Publisher:
        """A publisher for control traffic: congestion control BLOCK, express, real-time priority."""
        publisher = self.session.declare_publisher(key, congestion_control=zenoh.CongestionControl.BLOCK, express=True, priority=zenoh.Priority.REAL_TIME)
        self._declared.append(publisher)
        return publisher

    def inbox(
        self, key: str, kinds: frozenset[Kind], backlog: int = 0, *, single_sender: bool = False, joints: int | None = None, check: Callable[[Message], str | None] | None = None
    ) -> Inbox:
        inbox = Inbox(kinds, backlog, single_sender=single_sender, joints=joints, check=check)
        self._declared.append(self.session.declare_subscriber(key, inbox.on_sample))
        return inbox

    def channel(self, key: str, kinds: frozenset[Kind], *, joints: int | None = None, capacity: int = 256, wake_after: float = 0.1) -> WakeableChannel:
        """A :class:`~links.zenoh.channel.WakeableChannel` on ``key``, closed with this endpoint."""
        channel = WakeableChannel(self.session, key, kinds, joints=joints, capacity=capacity, wake_after=wake_after)
        self._declared.append(channel)
        return channel

    def declare_presence(self, key: str) -> None:
        """Declare this side's liveliness token (it vanishes when the session closes or the process
        dies). Declare it last: declarations travel in order, so whoever sees the token can already
        reach this side's subscribers and queryables."""
        self._declared.append(self.session.liveliness().declare_token(key))

    def presence(self, key: str) -> Presence:
        return Presence(self.session, key)

    def serve_json(self, key: str, answer: Callable[[], dict]) -> None:
        """A queryable that replies with ``answer()`` as JSON."""

        def reply(query: zenoh.Query) -> None:
            query.reply(key, json.dumps(answer()).encode(), encoding=zenoh.Encoding.APPLICATION_JSON)

        self._declared.append(self.session.declare_queryable(key, reply))

    def query_json(self, key: str, timeout: float = 1.0) -> dict | None:
        """The first JSON reply to a get on ``key`` (None if nobody answered within ``timeout``)."""
        for reply in self.session.get(key, timeout=timeout):
            if reply.ok is not None:
                return json.loads(reply.ok.payload.to_bytes())
        return None

    def close(self) -> None:
        for entity in reversed(self._declared):
            try:
                entity.undeclare()
            except zenoh.ZError:
                pass
        self._declared.clear()
        self.session.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
