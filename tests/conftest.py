"""Shared fixtures: ordinary scheduling restored after every test, a seeded generator, samplers of random SE(3) poses and SPD matrices (given a generator), a small
rigid body with its tool off the CoM, a CDR reader."""

from __future__ import annotations

import os
import struct
from typing import Callable

import numpy as np
import pinocchio as pin
import pytest

from platforms.rigid_body import RigidBody


@pytest.fixture(autouse=True)
def _ordinary_scheduling_after_each_test():
    """A test that runs a Zenoh command or the vehicle in-process (CliRunner) puts pytest itself under SCHED_FIFO and
    on the CPUs it asked for, as those commands do: put it back, so no later test runs real time by accident."""
    cpus = os.sched_getaffinity(0) if hasattr(os, "sched_getaffinity") else None
    yield
    if hasattr(os, "sched_getscheduler") and os.sched_getscheduler(0) != os.SCHED_OTHER:
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    if cpus is not None and os.sched_getaffinity(0) != cpus:
        os.sched_setaffinity(0, cpus)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261213)


@pytest.fixture(scope="session")
def random_pose() -> Callable[..., pin.SE3]:
    """``random_pose(rng, scale=1.0)``: a pose with a uniformly random rotation and a translation of size ~scale [m]."""

    def draw(rng: np.random.Generator, *, scale: float = 1.0) -> pin.SE3:
        quat = rng.normal(size=4)
        quat /= np.linalg.norm(quat)
        return pin.SE3(pin.Quaternion(*quat).toRotationMatrix(), scale * rng.normal(size=3))

    return draw


@pytest.fixture(scope="session")
def random_spd() -> Callable[..., np.ndarray]:
    """``random_spd(rng, n, low=0.5, high=5.0)``: a symmetric positive definite matrix with eigenvalues in [low, high]."""

    def draw(rng: np.random.Generator, n: int, low: float = 0.5, high: float = 5.0) -> np.ndarray:
        q, _ = np.linalg.qr(rng.normal(size=(n, n)))
        return q @ np.diag(rng.uniform(low, high, n)) @ q.T

    return draw


@pytest.fixture(scope="session")
def rigid_body() -> RigidBody:
    """A 3 kg body, body frame at its CoM, whose tool frame is 18 cm away and turned (gravity on)."""
    return RigidBody(
        mass=3.0,  # [kg]
        inertia_com=np.diag((0.05, 0.06, 0.08)),  # [kg·m²]
        T_body_tool=pin.SE3(pin.rpy.rpyToMatrix(0.2, -0.1, 0.4), np.array((0.1, 0.0, -0.15))),  # [m]
    )


@pytest.fixture
def cdr_reader() -> type:
    """The independent CDR reader (written from the OMG spec, not rosbags) the ROS 2 mirror's payloads are checked with."""
    return CdrReader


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
