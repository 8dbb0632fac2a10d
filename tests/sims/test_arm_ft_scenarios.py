"""arm-ft-calibration against MuJoCo's ground truth: the payload's mass and CoM, the sensor's true bias."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from interaction.ft import icosahedron_directions
from platforms.arm.model import HOME
from sims.rigs.arm import arm_model
from sims.scenarios import RunOptions, arm_ft, get

pytestmark = [pytest.mark.slow]


def test_calibration_poses_put_gravity_on_the_icosahedron() -> None:
    """At the 12 IK poses, R_world_sensorᵀ (−ẑ) runs over the 12 icosahedron vertices (1e-8), each once."""
    model = arm_model()
    data = model.pinocchio.createData()
    seen = []
    for q in arm_ft.calibration_poses(HOME):
        pin.framesForwardKinematics(model.pinocchio, data, q)
        seen.append(data.oMf[model.ft_frame_id].rotation.T @ np.array((0.0, 0.0, -1.0)))
    match = np.array(seen) @ icosahedron_directions().T
    assert sorted(np.argmax(match, axis=1).tolist()) == list(range(12))
    np.testing.assert_allclose(match.max(axis=1), 1.0, atol=1e-8)


def test_static_calibration_meets_the_issue_targets() -> None:
    """1.5 kg payload at 40 mm off-axis, Mini45-like sensor: mass ≤ 1 %, CoM ≤ 2 mm, bias ≤ 0.05 N / 0.005 N·m; condition number 1."""
    result = arm_ft.ft_calibration()
    assert result.poses == 12
    assert result.mass_rel_error <= 0.01 and result.com_error_m <= 0.002
    assert result.bias_force_error_N <= 0.05 and result.bias_torque_error_Nm <= 0.005
    assert result.condition_number == pytest.approx(1.0, abs=1e-6)


FT_SCENARIOS = ("arm-ft-calibration", "arm-ft-inertial", "arm-ft-rebias", "arm-payload-pickup", "arm-admittance-payload", "hex-probe-ft")


@pytest.mark.parametrize("name", FT_SCENARIOS)
def test_a_run_cut_short_is_incomplete_not_passed(name: str) -> None:
    """--duration 0.3 s, before every figure's window: not passed, incomplete, some metric without a value (test_cli's contract)."""
    report = get(name).run(RunOptions(duration=0.3))
    assert not report.passed and report.incomplete
    assert any(metric.incomplete and not metric.ok for metric in report.metrics)


def test_inertial_compensation_in_a_fast_swing_and_online_rls() -> None:
    """Free swing (≥ 10 m/s² at the sensor): inertial compensation ≤ 0.3 N rms, gravity-only ≥ 10× worse; RLS mass ≤ 1 %, CoM ≤ 2 mm."""
    result = arm_ft.ft_inertial()
    assert result.peak_accel_mps2 >= 10.0
    assert result.force_rms_inertial_N <= 0.3
    assert result.force_rms_gravity_only_N >= 10 * result.force_rms_inertial_N
    assert result.rls_mass_rel_error <= 0.01 and result.rls_com_error_m <= 0.002


def test_rebias_while_pressing_10_N_keeps_the_command_continuous_and_removes_the_drift() -> None:
    """Re-bias in steady 10 N contact (warm-up drift): the command's added step ≤ 0.1 N ramped, > 3× that at once;
    the re-biased bias within 0.05 N of the truth, closer than the tare's."""
    result = arm_ft.ft_rebias()
    assert result.command_step_ramp_N <= 0.1
    assert result.command_step_no_ramp_N > 3 * result.command_step_ramp_N
    assert result.bias_error_rebiased_N <= 0.05 and result.bias_error_rebiased_N < result.bias_error_kept_N


def test_a_payload_picked_up_mid_swing_is_detected_and_reidentified() -> None:
    """1.5 kg attached at 1 s: no false alarm before, detected within 0.1 s, RLS within 1 % / 2 mm for good within 3 s, compensated ≤ 0.3 N rms."""
    result = arm_ft.payload_pickup()
    assert result.false_alarms == 0
    assert 0.0 <= result.detection_delay_s <= 0.1
    assert result.reidentified_after_s <= 3.0
    assert result.mass_rel_error <= 0.01 and result.com_error_m <= 0.002
    assert result.force_rms_after_N <= 0.3


def test_hand_guiding_with_the_calibrated_payload_stays_put_and_follows_the_hand() -> None:
    """No hand for 10 s: ≤ 5 mm with the calibrated compensation, > 10 cm without; the hand profile tracked within 2 mm of the admittance ODE."""
    result = arm_ft.payload_guidance()
    assert result.drift_compensated_m <= 0.005
    assert result.drift_uncompensated_m > 0.1 and result.sink_uncompensated_m > 0.1
    assert result.guided.tracking_rmse_m <= 0.002
    assert result.guided.oscillation_growth_per_s < 0.0
