"""arm-delayed-contact: a delay line between the arm's measurement and its impedance law, pressing a 20 kN/m spring (MuJoCo arm, 1 kHz)."""

from __future__ import annotations

import pytest

from sims.rigs.stiff_press import predicted_growth_rate
from sims.scenarios import RunOptions, arm_delayed_contact, get

pytestmark = [pytest.mark.slow]


def test_arm_delayed_contact_meets_its_targets(tmp_path) -> None:
    """20 ms bare: growth ≥ 1 1/s, channel E_obs ≤ −0.1 J; with the PC: E_obs ≥ −0.05 J, force bounded, no growth, no bounce; figure drawn."""
    figure = tmp_path / "delayed_contact.png"
    report = get("arm-delayed-contact").run(RunOptions(plot=figure))
    assert report.passed, report.render()
    assert figure.stat().st_size > 0


def test_5ms_is_stable_bare_while_20ms_grows() -> None:
    """5 ms: the bare contact decays (the delay's phase lag stays below what 𝔅 pays for); 20 ms grows bare until the tool bounces."""
    short = arm_delayed_contact.delayed_run(5, False, duration=1.5)
    assert short.growth_rate() < 0 and not short.left_contact
    long = arm_delayed_contact.delayed_run(20, False, duration=1.5)
    assert long.growth_rate(0.1) > 1.0 and long.left_contact


def test_single_axis_root_says_which_delays_are_unstable() -> None:
    """The delayed spring's root Re s: < 0 at 5 ms, > 0 at 20 ms, as measured (its size is not a target; the arm's coupled modes grow faster)."""
    assert predicted_growth_rate(5) < 0 < predicted_growth_rate(20)
