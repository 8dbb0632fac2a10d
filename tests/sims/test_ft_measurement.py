"""The realistic F/T measurement behind the arm's and the hexarotor's state (sims.rigs.ft_measurement,
wrist_ft, probe_ft): tared held, noisy as the sensor model says, and what the contact scenarios run on."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from interaction.types import Fault
from platforms.arm.model import HOME
from platforms.hexarotor.flight_controller import FlightSetpoint
from sims.plants.arm import build_arm_model
from sims.plants.ft_sensor_model import MINI45, RealisticFtSensor
from sims.rigs import ft_measurement
from sims.rigs.ft_measurement import FtMeasurement
from sims.rigs.hexarotor import HOVER, FlightLoop
from sims.rigs.probe_ft import PROBE_FILTER, probe_sim
from sims.rigs.tunings import ARM_PERIOD, HEX_PERIOD
from sims.rigs.wrist_ft import RealisticWristSim, wrist_pipeline

SIGMA_FORCE = MINI45.noise_sigma[0]  # [N] per sample, per force axis


def test_wrist_sim_state_carries_the_tared_noisy_reading_not_the_ideal_one() -> None:
    """Held at HOME for 0.3 s: state()'s tip force minus the ideal driver's has a mean within the tare's
    and the window's noise (4σ/√200 + 4σ/√300: the sensor's ~3 N bias is gone) and a per-axis spread of the
    sensor's σ = 1/16 N (±20 %): the law sees the realistic reading, tared."""
    sim = RealisticWristSim(build_arm_model(None), HOME)
    errors = []
    for _ in range(300):
        sim.step_servo(HOME, np.zeros(6), ARM_PERIOD)
        errors.append(sim.state().wrench_ext_tool[:3] - sim.wrench_ext_tool_ideal()[:3])
    errors = np.array(errors)
    assert np.max(np.abs(sim.ft.sensor.bias_initial[:3])) > 1.0  # there was a bias to remove
    assert np.all(np.abs(errors.mean(axis=0)) < 4 * SIGMA_FORCE * (1 / math.sqrt(200) + 1 / math.sqrt(300)))
    assert np.all(np.abs(errors.std(axis=0) / SIGMA_FORCE - 1.0) < 0.2)


def test_probe_sim_in_hover_reads_no_contact_with_the_filtered_noise_of_the_sensor() -> None:
    """In hover from probe_sim(): the tip force error against the ideal driver averages to < 0.03 N (the
    held tare averaged the rotors' vibration out) and spreads at least as the sensor's white noise through
    the 30 Hz Butterworth does, σ √(2 · 1.11 f_c / f_s) per axis (its noise bandwidth 1.11 f_c), less 20 %."""
    sim = probe_sim()
    loop = FlightLoop(sim)
    hover = FlightSetpoint(HOVER.copy(), np.eye(3))
    errors = []
    for k in range(500):
        state = loop.fly(hover)
        if k >= 100:
            errors.append(state.wrench_ext_tool[:3] - sim.wrench_ext_tool_ideal()[:3])
    errors = np.array(errors)
    filtered_sigma = SIGMA_FORCE * math.sqrt(2 * 1.11 * PROBE_FILTER.cutoff / PROBE_FILTER.sample_rate)
    assert np.linalg.norm(errors.mean(axis=0)) < 0.03
    assert np.all(errors.std(axis=0) > 0.8 * filtered_sigma)


def test_a_held_tare_of_a_noiseless_sensor_recovers_its_bias_to_the_converter_step() -> None:
    """No noise, no drift: the held tare's bias is the sensor's true one within half a quantum per axis."""
    spec = replace(MINI45, noise_sigma=np.zeros(6), drift_sigma=np.zeros(6))
    sim = RealisticWristSim(build_arm_model(None), HOME)
    measurement = FtMeasurement(RealisticFtSensor(spec, seed=5), wrist_pipeline(), gravity_world=sim.model.opt.gravity, period=ARM_PERIOD)
    measurement.tare_held(sim.sensor_frame_sample(), sim.time, tare_samples=20)
    error = measurement.pipeline.bias.value_sensor - measurement.sensor.bias_initial
    assert np.all(np.abs(error) <= 0.5 * spec.quantum + 1e-12)


def test_a_saturated_or_absurd_sample_is_a_fault_not_a_number() -> None:
    """Beyond the range, or NaN: the measurement is NaN with Fault.INVALID_MEASUREMENT, counted; the next good sample is finite."""
    sim = RealisticWristSim(build_arm_model(None), HOME)
    sample = sim.sensor_frame_sample()
    beyond = sample._replace(wrench_sensor=np.array((0.0, 0.0, 1000.0, 0.0, 0.0, 0.0)))
    assert np.all(np.isnan(sim.ft.measure(beyond, sim.time)))
    assert sim.ft.last.fault is Fault.INVALID_MEASUREMENT and sim.ft.last.saturated[2]
    assert np.all(np.isnan(sim.ft.measure(sample._replace(wrench_sensor=np.full(6, np.nan)), sim.time)))
    assert sim.ft.faults == 2
    assert np.all(np.isfinite(sim.ft.measure(sample, sim.time)))


def _arm_contact_runs():
    from interaction import Formulation
    from interaction.impedance_learning import ImpedanceProfile
    from sims.rigs.hand_guiding import admittance_guidance
    from sims.scenarios import arm, arm_redundancy

    def learning_trial(duration: float):
        setup = arm_redundancy.LearningSetup()
        return arm_redundancy.press_trial(setup, ImpedanceProfile.constant(setup.initial_damping, setup.initial_stiffness, round(duration / ARM_PERIOD)), 1.0)

    return {
        "arm-impedance-learning": learning_trial,
        "arm-compliance": lambda d: arm.compliance_contact(arm.COMPLIANCE_CASES[0], d),
        "arm-impedance": lambda d: arm.impedance_pulse(Formulation.TASK_DYNAMICS, d),
        "arm-admittance": lambda d: admittance_guidance(d),
        "arm-force": lambda d: arm.force_regulation_on_table(d),
        "arm-wipe": lambda d: arm.wipe(d),
        "arm-stiff-contact": lambda d: arm.stiff_contact(Formulation.TASK_DYNAMICS, d),
        "arm-fast-tracking": lambda d: arm.fast_tracking(d),
    }


def _hex_contact_runs():
    from sims.rigs.wall_mission import wall_contact
    from sims.scenarios import hexarotor

    return {
        "hex-impedance": lambda d: hexarotor.impedance_push(d),
        "hex-admittance": lambda d: hexarotor.admittance_push(d),
        "hex-wall-contact": lambda d: wall_contact(duration=d),
    }


@pytest.mark.filterwarnings("ignore:Mean of empty slice", "ignore:invalid value encountered")
@pytest.mark.parametrize("name", [*_arm_contact_runs(), *_hex_contact_runs()])
def test_the_contact_scenarios_measure_through_the_realistic_sensor(name: str, monkeypatch) -> None:
    """Each contact scenario's run, cut to 20 control periods, samples a realistic sensor through the
    pipeline every period (a run on the ideal driver samples none)."""
    calls = []
    measure = FtMeasurement.measure
    monkeypatch.setattr(ft_measurement.FtMeasurement, "measure", lambda self, *a, **k: calls.append(1) or measure(self, *a, **k))
    runs = {**_arm_contact_runs(), **_hex_contact_runs()}
    period = ARM_PERIOD if name.startswith("arm") else HEX_PERIOD
    runs[name](20 * period)
    assert len(calls) >= 20


@pytest.mark.slow  # the stand-in's imports (pymavlink's dialect) take ~3 s the first time
@pytest.mark.network
@pytest.mark.parametrize("ft_sensor", ["realistic", "ideal"])
def test_the_stand_in_vehicle_serves_the_probe_sensor_it_is_given(ft_sensor: str) -> None:
    """On the ground, 0.4 s: TOOL_WRENCH's source (the sim's state) differs from the ideal driver by the
    tared sensor's filtered noise (mean < 0.03 N, spread > half the closed-form filtered σ: the 200 filtered
    samples hold ~30 independent ones), or not at all with ft_sensor="ideal"."""
    from sims.plants.hexarotor import HexSim
    from sims.tooling.ports import free_port
    from sims.vehicle.stand_in import StandInVehicle

    vehicle = StandInVehicle(f"udpin:127.0.0.1:{free_port()}", lockstep=True, ft_sensor=ft_sensor)
    try:
        errors = []
        for _ in range(200):
            vehicle.tick()
            errors.append(vehicle.sim.state().wrench_ext_tool[:3] - HexSim.state(vehicle.sim).wrench_ext_tool[:3])
    finally:
        vehicle.close()
    errors = np.array(errors)
    if ft_sensor == "ideal":
        assert np.max(np.abs(errors)) == 0.0
    else:
        filtered_sigma = SIGMA_FORCE * math.sqrt(2 * 1.11 * PROBE_FILTER.cutoff / PROBE_FILTER.sample_rate)
        assert np.linalg.norm(errors.mean(axis=0)) < 0.03
        assert np.all(errors.std(axis=0) > 0.5 * filtered_sigma)


def test_the_stand_in_vehicle_refuses_an_unknown_sensor() -> None:
    """ft_sensor is "realistic" or "ideal"; anything else is refused at construction, naming both."""
    from interaction.errors import ConfigurationError
    from sims.vehicle.stand_in import StandInVehicle

    with pytest.raises(ConfigurationError, match="realistic"):
        StandInVehicle("udpin:127.0.0.1:1", ft_sensor="perfect")
