"""arm-zenoh-delay: the stiff press over the Zenoh link, the delay added by the plant's timing contract.

The 20 ms pair (bare, with the channel's passivity controller at the plant) against the in-process
delay line of arm-delayed-contact: two independent ways of delaying the same law by 20 periods (a
deque in one process; the plant server holding each command until its tick comes) must give the same
contact dynamics. Then the figures of the same runs cut short are incomplete, not passed.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sims.rigs.stiff_press import RAMP, static_force
from sims.scenarios import arm_delayed_contact, arm_zenoh_delay

pytestmark = [pytest.mark.slow, pytest.mark.process, pytest.mark.network]


@pytest.fixture(scope="module")
def runs_20ms():
    return arm_zenoh_delay.networked_press(20, False), arm_zenoh_delay.networked_press(20, True)


def test_the_press_over_zenoh_grows_bare_and_holds_with_the_passivity_controller(runs_20ms) -> None:
    bare, passive = runs_20ms
    figures = arm_zenoh_delay.delay_figures(20, bare, passive)
    assert figures.commands_lost == 0
    assert figures.growth_rate_without_pc_per_s >= 1.0
    assert figures.growth_rate_with_pc_per_s <= 0.0 and figures.force_max_with_pc_N <= 2 * static_force()
    assert figures.channel_energy_min_with_pc_J >= -arm_zenoh_delay.ENERGY_TOLERANCE
    # the plant's books and the controller's own E_obs agree to what the drivers' limits took off its output
    assert figures.controller_books_error_J < 0.1 * arm_zenoh_delay.ENERGY_TOLERANCE, passive.status["clamped_torque_commands"]
    # the bare run's books are not kept: no controller ran
    assert bare.channel_energy is None


def test_the_contract_delays_the_law_as_the_in_process_delay_line_does(runs_20ms) -> None:
    """The growth rates of arm-delayed-contact's deque of 20 states (to 20 %: the drivers' limits act here, and a late
    command perturbs a run; 0.2 % apart on a quiet host), and the same steady force (1 %)."""
    bare, passive = runs_20ms
    in_bare, in_passive = arm_delayed_contact.delayed_run(20, False), arm_delayed_contact.delayed_run(20, True)
    assert bare.growth_rate(0.1) == pytest.approx(in_bare.growth_rate(0.1), rel=0.2)
    assert passive.growth_rate(RAMP) == pytest.approx(in_passive.growth_rate(), rel=0.2)
    steady = passive.time > 2.0
    assert np.mean(passive.force[steady]) == pytest.approx(np.mean(in_passive.force[in_passive.time > 2.0]), rel=0.01)


def test_runs_cut_short_have_no_growth_to_read(runs_20ms) -> None:
    bare, passive = runs_20ms
    short = [arm_zenoh_delay.PressRun(run.time[run.time <= 1.0], run.force[run.time <= 1.0], None if run.channel_energy is None else run.channel_energy[run.time <= 1.0], None if run.controller_energy is None else run.controller_energy[run.time <= 1.0], run.status) for run in runs_20ms]
    figures = arm_zenoh_delay.delay_figures(20, *short)
    assert math.isnan(figures.growth_rate_without_pc_per_s) and math.isnan(figures.growth_rate_with_pc_per_s)
