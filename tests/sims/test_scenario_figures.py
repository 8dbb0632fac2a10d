"""`--plot`: every scenario writes a figure, its own or its recorded series against time (sims.tooling.plots.series_figure)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sims.tooling.plots import Panel, save_figure, series_figure

COLORED_PIXELS = 500
"""A figure with curves has at least this many coloured pixels; axes, ticks and text are grey."""


def colored_pixels(path: Path) -> int:
    """Pixels whose channels differ by more than 60 (a curve's colour, not the black, grey and white of the frame)."""
    from PIL import Image

    pixels = np.asarray(Image.open(path).convert("RGB")).astype(int)
    return int(np.sum(pixels.max(axis=2) - pixels.min(axis=2) > 60))


def test_a_figure_without_curves_counts_as_blank(tmp_path) -> None:
    path = save_figure(tmp_path / "empty.png", [Panel("nothing", "t [s]", "y")])
    assert colored_pixels(path) == 0


def test_recorded_series_make_one_panel_each_or_one_per_parent(tmp_path) -> None:
    """Few series: a panel each, a vector's components as curves; many: a panel per parent entity."""
    t = np.linspace(0.0, 1.0, 50)
    few = {"demo/force": (t, np.c_[np.sin(t), np.cos(t), t]), "demo/error": (t, np.c_[t**2])}
    path = series_figure(tmp_path / "few.png", few, title="demo")
    assert path == tmp_path / "few.png" and colored_pixels(path) > COLORED_PIXELS
    many = {f"demo/{group}/trial_{k}": (t, np.c_[t * k]) for group in ("a", "b") for k in range(4)}
    from PIL import Image

    wide = Image.open(series_figure(tmp_path / "many.png", many, title="demo")).size
    assert wide == Image.open(path).size  # two panels side by side, as for the two series above
    assert series_figure(tmp_path / "none.png", {}, title="demo") is None and not (tmp_path / "none.png").exists()


LEFT_OUT = {"arm-zenoh-admittance", "arm-zenoh-delay", "hex-mavlink-wall", "arm-impedance-learning", "arm-ft-calibration"}
"""The three scenarios that start processes, arm-impedance-learning, whose own figure its test draws, and
arm-ft-calibration, whose first pose takes longer than the 0.3 s run (it records nothing before)."""


def in_process_scenarios() -> list[str]:
    from sims import scenarios as registry

    return sorted(set(registry.all_scenarios()) - LEFT_OUT)


@pytest.mark.slow
@pytest.mark.parametrize("name", in_process_scenarios())
def test_every_scenario_writes_a_figure_with_curves(name, tmp_path) -> None:
    """`interact run NAME --duration 0.3 --plot F.png` (in-process): the PNG exists and has curves."""
    from click.testing import CliRunner

    from sims.cli import main

    path = tmp_path / f"{name}.png"
    result = CliRunner().invoke(main, ["run", name, "--duration", "0.3", "--plot", str(path)])
    assert result.exit_code in (0, 1), result.output  # 0.3 s is too short to pass; never a usage error
    assert f"figure: {path}" in result.output
    assert colored_pixels(path) > COLORED_PIXELS


@pytest.mark.slow
def test_a_scenario_that_draws_its_own_figure_keeps_it(tmp_path) -> None:
    """`interact run arm-admittance --plot` writes the rig's own figure (tool against the admittance
    model), not the recorded series': the same pixels as the rig drawing it directly."""
    from click.testing import CliRunner
    from PIL import Image

    from sims.cli import main
    from sims.rigs.hand_guiding import admittance_guidance

    admittance_guidance(1.0, plot=tmp_path / "rig.png")
    CliRunner().invoke(main, ["run", "arm-admittance", "--duration", "1", "--plot", str(tmp_path / "cli.png")])
    rig, cli = (np.asarray(Image.open(tmp_path / name)) for name in ("rig.png", "cli.png"))
    assert colored_pixels(tmp_path / "rig.png") > COLORED_PIXELS
    assert rig.shape == cli.shape and np.array_equal(rig, cli)


@pytest.mark.slow
def test_the_wall_mission_draws_force_against_target_and_the_slide(tmp_path) -> None:
    """hex-wall-contact's own figure, cut just after the touch (6 s): four panels with curves."""
    from PIL import Image

    from sims.rigs.wall_mission import wall_contact

    path = tmp_path / "wall.png"
    wall_contact(duration=6.0, plot=path)
    assert colored_pixels(path) > COLORED_PIXELS and Image.open(path).size == (1320, 792)  # 2 × 2 panels at 110 dpi


@pytest.mark.parametrize(("mass", "damping", "stiffness", "force"), [(0.5, 1.2566, 19.74, 2.29), (2.0, 1.2566, 19.74, -1.0), (1.5, 6.0, 90.0, 3.0)])
def test_the_figures_closed_form_step_is_scipys_step_of_the_same_second_order(mass, damping, stiffness, force) -> None:
    """SecondOrder.step_trajectory (drawn against the simulated steps) = scipy.signal's step response of f/(m s² + b s + k)."""
    from scipy import signal

    from sims.tooling.identification import SecondOrder

    times = np.linspace(0.0, 6.0, 600)
    _, expected = signal.step(signal.lti([force], [mass, damping, stiffness]), T=times)
    np.testing.assert_allclose(SecondOrder(mass, damping, stiffness).step_trajectory(times, force), expected, atol=1e-9 * abs(force / stiffness))
    with pytest.raises(ValueError, match="underdamped"):
        SecondOrder(1.0, 20.0, 1.0).step_trajectory(times, 1.0)
