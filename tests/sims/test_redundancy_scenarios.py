"""Seed 004's experiments on the MuJoCo arm (scenarios arm-nullspace-push, arm-nullspace-track,
arm-impedance-learning): their figures, recording and PNG figure."""

from __future__ import annotations

import pytest

from sims.scenarios import RunOptions, get
from sims.tooling.recording import Recorder

pytestmark = [pytest.mark.slow]


def test_elbow_push_the_tool_holds_and_the_joints_yield() -> None:
    """20 s of a 20–40 N push on the elbow: arm-nullspace-push's targets (with the observer the tool
    holds, under half the conventional controller's [47] error; the joints give way; no torque
    saturates). Without the observer the error is the conventional one's."""
    report = get("arm-nullspace-push").run(RunOptions())
    assert report.passed, report.render()
    assert report.metric("ee_rmse_max_no_dob_m").value == pytest.approx(report.metric("ee_rmse_max_conventional_m").value, rel=0.2)


def test_sine_tracking_under_a_push_is_better_with_the_observer() -> None:
    """Tracking the sine under the push: arm-nullspace-track's targets (RMSE, and under half of it without the observer)."""
    report = get("arm-nullspace-track").run(RunOptions())
    assert report.passed, report.render()


def test_impedance_learning_lowers_the_cost_and_records_every_iteration(tmp_path) -> None:
    """θ from the tool tip falls at every trial, to below half, the arm follows x_r and the first
    update points down θ's measured gradient; the reference model's books match the stiffness
    changes' Σ ½ΔG e², and with the tank they balance to the integrator's own term while θ still
    falls (arm-impedance-learning's targets); C_d, G_d and the energies of each trial are in the
    recording (saved by the registry), and the PNG figure is written."""
    from rerun.chunk import RrdReader

    record, plot = tmp_path / "learning.rrd", tmp_path / "learning.png"
    report = get("arm-impedance-learning").run(RunOptions(recorder=Recorder(record), plot=plot))
    assert report.passed, report.render()
    assert report.metric("theta_decrease_ratio").value == pytest.approx(report.metric("learner_record_cost_decrease_ratio").value, rel=0.02)  # x ≈ x_r
    summary = RrdReader(record).store().summary()
    for k in (1, 12):
        assert f"arm_impedance_learning/damping/trial_{k:02d}" in summary
        assert f"arm_impedance_learning/stiffness/trial_{k:02d}" in summary
        assert f"arm_impedance_learning/energy/bare/stiffness_work_J/trial_{k:02d}" in summary
        assert f"arm_impedance_learning/energy/tank/tank_J/trial_{k:02d}" in summary
    assert report.metric("stiffness_shortfall_max_N_per_m").value > 0.0  # the 1 mJ tank binds in the last trials
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
