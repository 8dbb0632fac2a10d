"""A MAVLink 2 connection speaking the project dialect, over any pymavlink connection string.

``udpin:127.0.0.1:14540`` listens and serves a bounded set of peers (:class:`PeerPolicy`): a
source address earns a place with its first valid message while a place is free, and loses it
after a silence; datagrams from any other address are dropped unparsed and counted
(:attr:`MavlinkEndpoint.foreign_dropped`), so a flood of source ports costs one ``recvfrom`` each
and no telemetry. (pymavlink's own ``udpin`` keeps every address it ever heard and sends each
message to all of them.) ``udpout:127.0.0.1:14540`` sends to a fixed address,
``tcp:host:port``/``tcpin:…`` and serial devices work as pymavlink takes them. Messages that fail
to parse (bad CRC, bad signature, truncated) are dropped and counted in
:attr:`MavlinkEndpoint.malformed`; with a signing key, unsigned messages are refused unless
``accept_unsigned`` lets their message id through.

Signing follows the MAVLink 2 spec (mavlink.io, "Message Signing": timestamp handling, accepting
incoming packets), where pymavlink does not:

* the signature is verified *before* a stream's timestamp is looked at or stored, so a packet with
  a wrong key changes nothing (pymavlink stores the timestamp first: one forgery with a future
  timestamp locks the real sender out);
* the local timestamp is the wall clock (10 µs since 2015-01-01), never behind it, raised to the
  newest verified incoming timestamp; pymavlink only counts it up per sent packet;
* a new stream (link id, system, component) is accepted only from the timestamp the endpoint
  started with on (and, as the spec says, at most one minute behind the local timestamp), so a
  packet signed before a restart is a replay and refused. A sender whose clock lags catches up
  from the endpoint's own signed packets (its timestamp rises to theirs).
"""

from __future__ import annotations

import collections
import contextlib
import hashlib
import threading
import time
from collections.abc import Callable, Hashable
from dataclasses import dataclass

from interaction.errors import ConfigurationError
from links.mavlink import dialect

mavlink = dialect.load()

from pymavlink import mavutil

SIGNING_EPOCH = 1420070400.0  # [s]: 2015-01-01 GMT in Unix time, the signing timestamps' origin
SIGNING_UNIT = 1e-5  # [s]: one signing timestamp tick
NEW_STREAM_WINDOW = 6_000_000  # [ticks] = 1 minute: how far behind the local timestamp a new stream may start (the spec's rule)


@dataclass(frozen=True)
class PeerPolicy:
    """Which peers a ``udpin`` endpoint serves.

    Attributes:
        max_peers: at most this many at once (1: the first peer only).
        timeout: a peer silent this long [s] is forgotten and its place freed.
    """

    max_peers: int = 4
    timeout: float = 10.0

    def __post_init__(self) -> None:
        if self.max_peers < 1 or not self.timeout > 0:
            raise ConfigurationError(f"a peer policy needs max_peers >= 1 and timeout > 0, got {self.max_peers} and {self.timeout}")


DEFAULT_PEERS = PeerPolicy()


def wall_timestamp() -> int:
    """Now as a MAVLink 2 signing timestamp (10 µs ticks since 2015-01-01 GMT)."""
    return int((max(time.time(), SIGNING_EPOCH) - SIGNING_EPOCH) / SIGNING_UNIT)


class _WallClockSigning(mavlink.MAVLinkSigning):
    """Signing state whose timestamp never falls behind the wall clock; ``start`` is the timestamp
    the endpoint began with (new streams older than it are refused)."""

    def __init__(self) -> None:
        self._timestamp = 0
        super().__init__()
        self.start = 0

    @property
    def timestamp(self) -> int:
        return max(self._timestamp, wall_timestamp())

    @timestamp.setter
    def timestamp(self, value: int) -> None:
        self._timestamp = value


class _SpecSigningMAVLink(mavlink.MAVLink):
    """The dialect's parser with the spec's order of signature checks (see the module docstring)."""

    def check_signature(self, msgbuf: bytearray, srcSystem: int, srcComponent: int) -> bool:
        signing = self.signing
        digest = hashlib.sha256(signing.secret_key + bytes(msgbuf[:-6])).digest()[:6]
        if digest != bytes(msgbuf[-6:]):
            return False  # a forgery: no stream state is touched
        link_id = msgbuf[-13]
        timestamp = int.from_bytes(bytes(msgbuf[-12:-6]), "little")
        stream = (link_id, srcSystem, srcComponent)
        last = signing.stream_timestamps.get(stream)
        if last is not None:
            if timestamp <= last:
                return False  # replayed or reordered within a stream
        elif timestamp < signing.start or timestamp + NEW_STREAM_WINDOW < signing.timestamp:
            return False  # a new stream signed before this endpoint started, or too old
        signing.stream_timestamps[stream] = timestamp
        signing.timestamp = max(signing.timestamp, timestamp)
        return True


class BoundedUdpServer(mavutil.mavudp):
    """pymavlink's ``udpin`` socket serving the peers a :class:`PeerPolicy` admits (see the module
    docstring). Each datagram is parsed on its own (a stranger's bytes never join a peer's), and
    each message remembers the address it came from (:func:`peer_of`).

    Args:
        device: ``host:port`` to bind.
        policy: which peers are served.
    """

    def __init__(self, device: str, policy: PeerPolicy, *, source_system: int, source_component: int) -> None:
        super().__init__(device, input=True, source_system=source_system, source_component=source_component)
        self.policy = policy
        self.peers: dict[tuple, float] = {}
        """Served peers' addresses → when each was last heard (monotonic [s])."""
        self.dropped = 0
        """Datagrams from addresses that are no peer: unread while no place is free, else without a valid message."""
        self._pending: collections.deque = collections.deque()

    def write(self, buf) -> None:
        for address in self.peers:
            try:
                self.port.sendto(buf, address)
            except OSError:  # an unreachable peer must not stop the others' telemetry
                pass

    def recv_msg(self):
        if not self._pending:
            self._read_datagram()
        if not self._pending:
            return None
        message = self._pending.popleft()
        self.post_message(message)
        return message

    def _read_datagram(self) -> None:
        try:
            data, address = self.port.recvfrom(mavutil.UDP_MAX_PACKET_LEN)
        except OSError:  # nothing waiting (EAGAIN), or an ICMP refusal from a gone peer
            return
        now = time.monotonic()
        for silent in [a for a, heard in self.peers.items() if now - heard > self.policy.timeout]:
            del self.peers[silent]
        known = address in self.peers
        if not known and len(self.peers) >= self.policy.max_peers:
            self.dropped += 1
            return
        messages = self._parse(data, address)
        if known or any(m.get_type() != "BAD_DATA" for m in messages):
            self.peers[address] = now
        else:
            self.dropped += 1  # a place is earned by a valid message, not by any datagram (its junk is still reported)
        self._pending.extend(messages)

    def _parse(self, data: bytes, address: tuple) -> list:
        messages = self.mav.parse_buffer(data) or []
        self.mav.buf, self.mav.buf_index = bytearray(), 0  # a datagram's leftover never joins the next
        for message in messages:
            message._peer = address
        return messages


def peer_of(message) -> tuple | None:
    """The UDP address a message came from, where the endpoint serves peers (None otherwise)."""
    return getattr(message, "_peer", None)


class MavlinkEndpoint:
    """One MAVLink 2 endpoint (a vehicle, a ground station or an offboard controller).

    Args:
        address: a pymavlink connection string.
        system_id, component_id: this endpoint's ids.
        signing_key: 32-byte secret for MAVLink 2 signing (sign outgoing, check incoming).
        accept_unsigned: with a key, which unsigned message ids are still accepted (none by default).
        peers: ``udpin`` only: which peers are served.
        signing_start: the signing timestamp to start from (10 µs ticks since 2015; e.g. one
            persisted at shutdown); the wall clock if later or None.
    """

    def __init__(
        self,
        address: str,
        *,
        system_id: int,
        component_id: int,
        signing_key: bytes | None = None,
        accept_unsigned: Callable[[int], bool] | None = None,
        peers: PeerPolicy = DEFAULT_PEERS,
        signing_start: int | None = None,
    ) -> None:
        if signing_key is not None and len(signing_key) != 32:  # refused before a socket is opened
            raise ConfigurationError(f"a MAVLink 2 signing key must have 32 bytes, got {len(signing_key)}")
        if address.startswith("udpin:"):
            self.connection = BoundedUdpServer(address[len("udpin:"):], peers, source_system=system_id, source_component=component_id)
        else:
            self.connection = mavutil.mavlink_connection(address, source_system=system_id, source_component=component_id)
        mav = _SpecSigningMAVLink(self.connection, srcSystem=system_id, srcComponent=component_id)
        mav.robust_parsing = True  # a malformed packet becomes BAD_DATA, never an exception
        mav.signing = _WallClockSigning()
        self.connection.mav = mav
        self.connection.WIRE_PROTOCOL_VERSION = "2.0"
        if signing_key is not None:
            self.connection.setup_signing(signing_key, sign_outgoing=True, allow_unsigned_callback=self._unsigned_policy, initial_timestamp=signing_start)
            mav.signing.start = mav.signing.timestamp
        self._accept_unsigned = accept_unsigned
        self.system_id = system_id
        self.component_id = component_id
        self._send_lock = threading.Lock()  # the sequence number and the signing state are shared by sending threads
        self.malformed = 0
        """Packets dropped because they did not parse (CRC, signature, length)."""
        self.unsigned_refused = 0
        """Unsigned packets refused while signing is on."""

    @property
    def mav(self):
        """The dialect's MAVLink object: ``endpoint.mav.heartbeat_send(...)`` and the other senders
        (from one thread; other threads use :meth:`send` or :meth:`locked`)."""
        return self.connection.mav

    @property
    def foreign_dropped(self) -> int:
        """``udpin``: datagrams dropped because they came from no served peer (0 otherwise)."""
        return getattr(self.connection, "dropped", 0)

    @property
    def signing_timestamp(self) -> int:
        """The local signing timestamp now (persist it to start the next run from it)."""
        return self.connection.mav.signing.timestamp

    def source_of(self, message) -> Hashable:
        """Who sent ``message``: its UDP address (where peers are served) and its MAVLink ids."""
        return (peer_of(message), message.get_srcSystem(), message.get_srcComponent())

    def locked(self):
        """A context in which this thread may use :attr:`mav` while other threads send too."""
        return self._send_lock

    def _unsigned_policy(self, mav, message_id: int) -> bool:
        accepted = self._accept_unsigned is not None and self._accept_unsigned(message_id)
        if not accepted:
            self.unsigned_refused += 1
        return accepted

    @contextlib.contextmanager
    def one_datagram(self):
        """A context whose messages, sent through :attr:`mav` (from its one thread), leave in one
        write at its end: one UDP datagram (MAVLink 2 frames are self-delimiting; pymavlink and
        MAVSDK parse every frame of a datagram), so the receiver wakes once for all of them."""
        mav = self.connection.mav
        frames: list[bytes] = []
        mav.file = _Collector(frames)
        try:
            yield
        finally:
            mav.file = self.connection
            if frames:
                self.connection.write(b"".join(frames))

    def send(self, message) -> None:
        """Send a message built with the dialect's ``*_encode`` methods (thread-safe)."""
        with self._send_lock:
            self.connection.mav.send(message)

    def receive(self, timeout: float = 0.0, *, spin: bool = False):
        """The next valid message, or None when none arrives within ``timeout`` seconds.

        The wait happens outside the send lock; the parse (which updates the signing state) inside
        it. ``spin`` polls instead of sleeping in select(): lowest latency, one core busy.
        """
        deadline = time.monotonic() + timeout
        while True:
            with self._send_lock:
                message = self.connection.recv_match(blocking=False)
            if message is None:
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    return None
                if not spin:
                    self.connection.select(remaining)
                continue
            if message.get_type() == "BAD_DATA":
                if not _is_noise_or_signature(message):  # signature refusals are counted by the policy
                    self.malformed += 1
                continue
            return message

    def close(self) -> None:
        self.connection.close()


class _Collector:
    """Stands for the connection as pymavlink's ``MAVLink.file``: keeps each frame written."""

    def __init__(self, frames: list[bytes]) -> None:
        self.write = frames.append


def _is_noise_or_signature(message) -> bool:
    """pymavlink reports bytes between frames as BAD_DATA 'Bad prefix' (not packets) and signing
    refusals as 'Invalid signature' (counted in ``unsigned_refused``)."""
    reason = str(getattr(message, "reason", "")).lower()
    return "prefix" in reason or "signature" in reason
