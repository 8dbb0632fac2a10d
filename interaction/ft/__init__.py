"""The force/torque pipeline between a 6-axis sensor and the laws, one concept a module.

A raw reading goes, per tick: saturation check (:mod:`~interaction.ft.pipeline`) → bias removed
(:mod:`~interaction.ft.bias`, tared or estimated, changed only through a ramp) → the tool's and
payload's gravity and inertia compensated from their 10 inertial parameters, the result moved to the
tool tip (:mod:`~interaction.ft.compensation`, :mod:`~interaction.ft.payload`) → low-pass filter and
deadband (:mod:`~interaction.ft.filter`). :mod:`~interaction.ft.identification` estimates the
parameters and the bias: static least squares from poses, recursive least squares online, and a
residual test that detects a payload change.

Conventions: the sensor frame S is the sensor's measuring frame; the sensor reports the wrench it
exerts on what hangs beyond it (the tool side), about its origin, in S (MuJoCo's ``force``/``torque``
sensors do; a sensor reporting the opposite is negated by its driver). Twists (v, ω) and
accelerations are S's body twist and its derivative in S (Pinocchio's LOCAL frame velocity and
spatial acceleration); gravity is given in S, so the pipeline needs an attitude, never a world model.
"""

from interaction.ft.bias import BiasMode, SensorBias
from interaction.ft.compensation import PayloadCompensation
from interaction.ft.filter import LowPassDesign, WrenchFilter
from interaction.ft.identification import (
    PayloadChangeDetector,
    RecursiveInertialIdentification,
    StaticIdentification,
    icosahedron_directions,
    identify_static,
    physically_consistent,
    pseudo_inertia,
)
from interaction.ft.payload import InertialParameters, payload_regressor
from interaction.ft.pipeline import ForceTorquePipeline, FtSample

__all__ = [
    "BiasMode",
    "ForceTorquePipeline",
    "FtSample",
    "InertialParameters",
    "LowPassDesign",
    "PayloadChangeDetector",
    "PayloadCompensation",
    "RecursiveInertialIdentification",
    "SensorBias",
    "StaticIdentification",
    "WrenchFilter",
    "icosahedron_directions",
    "identify_static",
    "payload_regressor",
    "physically_consistent",
    "pseudo_inertia",
]
