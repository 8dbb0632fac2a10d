"""hex-probe-ft against MuJoCo's ground truth: the probe's compensated wrench in free flight is zero (the wall task on the
realistic sensor is hex-wall-contact itself; its sensor is tested in test_ft_measurement)."""

from __future__ import annotations

import math

import pytest

from sims.scenarios import hexarotor_ft

pytestmark = [pytest.mark.slow]


def test_probe_wrench_in_accelerated_free_flight() -> None:
    """≥ 2 m/s², realistic sensor with rotor vibration: ≤ 0.2 N rms compensated and filtered; gravity-only and unfiltered
    each at least 2× worse (the inertial terms and the filter both matter)."""
    result = hexarotor_ft.probe_ft()
    assert result.peak_accel_mps2 >= 2.0
    assert result.force_rms_N <= 0.2
    assert result.force_rms_gravity_only_N >= 2 * result.force_rms_N
    assert result.force_rms_unfiltered_N >= 2 * result.force_rms_N


def test_a_flight_cut_short_is_incomplete() -> None:
    """Less than 2 s of the figure (1.5 s of flight after the 1 s hover): no figures (NaN), so the report cannot pass."""
    assert math.isnan(hexarotor_ft.probe_ft(duration=2.5).force_rms_N)
