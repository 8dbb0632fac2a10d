"""The fully actuated tilted-rotor hexarotor: geometry, allocation, onboard flight controller."""

from platforms.hexarotor.allocation import Allocation, Allocator
from platforms.hexarotor.model import HEXAROTOR_MJCF, HexarotorModel

__all__ = ["HEXAROTOR_MJCF", "Allocation", "Allocator", "HexarotorModel"]
