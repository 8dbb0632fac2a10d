"""arm-zenoh-delay: the stiff press over the Zenoh link, the delay added by the plant's timing contract.

The 20 ms pair (bare, with the channel's passivity controller at the plant): bare the contact goes
unstable, with the controller it settles on the spring's closed-form force and the channel's books
hold. Then the figures of the same runs cut short are incomplete, not passed.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sims.rigs.stiff_press import static_force
from sims.scenarios import arm_zenoh_delay
from sims.scenarios.arm_zenoh_delay import DURATION

pytestmark = [pytest.mark.slow, pytest.mark.process, pytest.mark.network]


@pytest.fixture(scope="module")
def runs_20ms():
    return arm_zenoh_delay.networked_press(20, False), arm_zenoh_delay.networked_press(20, True)


def test_the_press_over_zenoh_goes_unstable_bare_and_holds_with_the_passivity_controller(runs_20ms) -> None:
    bare, passive = runs_20ms
    figures = arm_zenoh_delay.delay_figures(20, bare, passive)
    assert figures.commands_lost == 0
    assert figures.force_max_without_pc_N >= 5 * static_force()  # bare: the 20 ms loop swings far past the static force
    assert figures.growth_rate_with_pc_per_s <= 0.0 and figures.force_max_with_pc_N <= 2 * static_force()
    assert figures.channel_energy_min_with_pc_J >= -arm_zenoh_delay.ENERGY_TOLERANCE
    # the plant's books and the controller's own E_obs agree to what the drivers' limits took off its output
    assert figures.controller_books_error_J < 0.1 * arm_zenoh_delay.ENERGY_TOLERANCE, passive.status["clamped_torque_commands"]
    assert bare.channel_energy is None  # no controller ran, so no books


def test_with_the_controller_the_press_settles_on_the_springs_closed_form(runs_20ms) -> None:
    """The steady force over the last 0.5 s is K K_env d / (K + K_env), to 1 %: the delayed law still presses as designed."""
    _, passive = runs_20ms
    assert np.mean(passive.force[passive.time > DURATION - 0.5]) == pytest.approx(static_force(), rel=0.01)


def test_runs_cut_short_have_no_growth_to_read(runs_20ms) -> None:
    bare, passive = runs_20ms
    short = [arm_zenoh_delay.PressRun(run.time[run.time <= 1.0], run.force[run.time <= 1.0], None if run.channel_energy is None else run.channel_energy[run.time <= 1.0], None if run.controller_energy is None else run.controller_energy[run.time <= 1.0], run.status) for run in runs_20ms]
    figures = arm_zenoh_delay.delay_figures(20, *short)
    assert math.isnan(figures.growth_rate_without_pc_per_s) and math.isnan(figures.growth_rate_with_pc_per_s)
