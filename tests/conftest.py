"""Shared fixtures: seeded generators and random SE(3) poses."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261213)


def random_pose(rng: np.random.Generator, *, scale: float = 1.0) -> pin.SE3:
    """A pose with a uniformly random rotation and a translation of size ~scale [m]."""
    quat = rng.normal(size=4)
    quat /= np.linalg.norm(quat)
    return pin.SE3(pin.Quaternion(*quat).toRotationMatrix(), scale * rng.normal(size=3))


def random_spd(rng: np.random.Generator, n: int, low: float = 0.5, high: float = 5.0) -> np.ndarray:
    """A symmetric positive definite matrix with eigenvalues in [low, high]."""
    q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    return q @ np.diag(rng.uniform(low, high, n)) @ q.T
