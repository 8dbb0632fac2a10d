"""A CDR reader for the tests, written from the OMG CDR rules and independent of rosbags."""

from __future__ import annotations

import struct


class CdrReader:
    """A CDR (XCDR1, little-endian) reader written from the OMG spec, independent of rosbags:
    a 4-byte encapsulation header, then primitives aligned to their size from the body's start."""

    def __init__(self, data: bytes) -> None:
        assert data[:2] == b"\x00\x01", "CDR_LE encapsulation"
        self.body, self.at = data[4:], 0

    def _read(self, fmt: str, size: int):
        self.at += -self.at % size
        (value,) = struct.unpack_from("<" + fmt, self.body, self.at)
        self.at += size
        return value

    def int32(self) -> int:
        return self._read("i", 4)

    def uint32(self) -> int:
        return self._read("I", 4)

    def float64(self) -> float:
        return self._read("d", 8)

    def string(self) -> str:
        length = self.uint32()  # includes the terminating NUL
        text = self.body[self.at : self.at + length - 1].decode()
        self.at += length
        return text

    def float64_sequence(self) -> list[float]:
        return [self.float64() for _ in range(self.uint32())]

    def header(self) -> tuple[int, int, str]:
        return self.int32(), self.uint32(), self.string()

    def joint_state(self) -> dict:
        """sensor_msgs/msg/JointState: header, name[], position[], velocity[], effort[]."""
        header = self.header()
        names = [self.string() for _ in range(self.uint32())]
        return {"header": header, "name": names, "position": self.float64_sequence(), "velocity": self.float64_sequence(), "effort": self.float64_sequence()}
