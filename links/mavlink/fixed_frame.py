"""MAVLink 2 frames of one fixed-size message packed from one precompiled struct, byte for byte as
pymavlink packs them, for the messages a lockstep vehicle sends every tick (ODOMETRY, TOOL_WRENCH).

pymavlink builds a message object per send (its fields one attribute each), packs it field by field
and frames it through a header object and several byte-array copies. :class:`FixedFrame` takes the
payload's values already in wire order, packs them with the message class's own ``struct`` format
and frames them as the MAVLink 2 spec and pymavlink's ``MAVLink_message._pack`` do (mavlink.io,
"Packet Serialization"): payload truncated of trailing zero bytes (at least one kept), header
``0xFD len incompat compat seq sys comp msgid[3]``, CRC-16/MCRF4XX over everything after the magic
byte plus the message's CRC_EXTRA, and with signing on the 13-byte signature block (link id, 48-bit
timestamp, the first 6 bytes of SHA-256(key ‖ frame ‖ link id ‖ timestamp)), the timestamp then
counted up by one. The frame leaves through the endpoint's own ``MAVLink.send``, so the sequence
number, the counters and the signing state move exactly as for any other message.
"""

from __future__ import annotations

import hashlib
import struct

from fastcrc import crc16

MAGIC_V2 = 0xFD
IFLAG_SIGNED = 0x01
_HEADER = struct.Struct("<BBBBBBBHB")
_CRC = struct.Struct("<H")
_LINK_ID_TIMESTAMP = struct.Struct("<BQ")


class FixedFrame:
    """Packs MAVLink 2 frames of one message type (a generated ``MAVLink_*_message`` class).

    Args:
        message_class: the dialect's class, e.g. ``mavlink.MAVLink_odometry_message``.
    """

    def __init__(self, message_class) -> None:
        self.message_class = message_class
        self.payload = struct.Struct(message_class.unpacker.format)
        """The payload in wire order (the fields sorted by size, arrays expanded), as pymavlink packs it."""
        self._crc_extra = bytes((message_class.crc_extra,))
        self._id = message_class.id

    def send(self, mav, *wire_values) -> None:
        """Send one message through ``mav`` (the endpoint's ``MAVLink`` object), its payload's values
        in wire order (:attr:`payload`).

        Raises:
            struct.error, OverflowError: a value the field's type cannot hold (as pymavlink's own
                packing raises them).
        """
        mav.send(_Packed(self, self.payload.pack(*wire_values)))

    def frame(self, mav, payload: bytes) -> bytes:
        """The frame of ``payload`` with ``mav``'s sequence number, ids and signing (the signing
        timestamp advanced, as pymavlink does per signed frame)."""
        length = len(payload.rstrip(b"\0")) or 1  # MAVLink 2 drops trailing zeros, keeping one byte
        signing = mav.signing
        signed = signing.sign_outgoing
        frame = _HEADER.pack(MAGIC_V2, length, IFLAG_SIGNED if signed else 0, 0, mav.seq, mav.srcSystem, mav.srcComponent, self._id & 0xFFFF, self._id >> 16) + payload[:length]
        frame += _CRC.pack(crc16.mcrf4xx(self._crc_extra, crc16.mcrf4xx(frame[1:])))
        if signed:
            frame += _LINK_ID_TIMESTAMP.pack(signing.link_id, signing.timestamp)[:7]
            frame += hashlib.sha256(signing.secret_key + frame).digest()[:6]
            signing.timestamp += 1
        return frame


class _Packed:
    """A payload that ``MAVLink.send`` frames through its :class:`FixedFrame` (what ``send`` asks of a message)."""

    __slots__ = ("_fixed", "_payload")

    def __init__(self, fixed: FixedFrame, payload: bytes) -> None:
        self._fixed, self._payload = fixed, payload

    def pack(self, mav, force_mavlink1: bool = False) -> bytes:
        if force_mavlink1:
            raise ValueError("a FixedFrame packs MAVLink 2 frames only")
        return self._fixed.frame(mav, self._payload)
