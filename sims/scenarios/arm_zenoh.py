"""A networked deployment of arm-admittance: the plant and the controller are two processes on Zenoh.

``interact arm-server`` (the MuJoCo arm with its embedded servo and the guiding hand) and
``interact controller --law admittance`` run as children of this one, over TCP loopback, at 500 Hz
in real time: the plant's clock does not wait for the network. The plant keeps its timing contract
(:mod:`sims.servers.plant_server`): each reference is applied one period after the state it answers,
and the controller predicts over that period. The figures come from the plant's trace, compared with
the admittance model exactly as in-process ``arm-admittance`` does, and with in-process runs under the
same contract (the same one-period delay and prediction) at the same 500 Hz (the network's cost: the
ratio, 1 when every command is on time) and at 1 kHz (the rate's cost).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sims.rigs.arm import log_arm_trace_scene
from sims.rigs.hand_guiding import AdmittanceGuidance, guide
from sims.rigs.networked_guidance import ZENOH_RATE, networked_admittance, tracking_figures
from sims.rigs.tunings import ARM_PERIOD
from sims.scenarios import RunOptions, register
from sims.tooling.report import ScenarioReport, at_most, equal, reported


def _deviation_from(in_process, trace: dict) -> dict:
    """How far the networked tool strayed from the in-process one, tick by tick (both traces hold the
    tool at the end of each period); over the ticks up to the first that missed the contract and in all."""
    ticks = min(len(trace["time"]), len(in_process.times))
    deviation = np.linalg.norm(trace["tool_position"][:ticks] - in_process.tool_positions[:ticks], axis=1)
    missed = np.flatnonzero(~trace["fresh"][1:ticks].astype(bool))  # tick 0 waits under both
    kept = int(missed[0]) + 1 if len(missed) else ticks
    return {"contract_kept_ticks": kept, "deviation_while_kept_m": float(np.max(deviation[:kept])), "deviation_max_m": float(np.max(deviation))}


@dataclass(frozen=True)
class ZenohAdmittanceFigures:
    """arm-zenoh-admittance's figures: the networked run against in-process ones, and the link's health."""

    networked: AdmittanceGuidance
    """Plant and controller over Zenoh at 500 Hz, from the plant's trace."""
    in_process_500hz: AdmittanceGuidance
    """The same guidance in one process at 500 Hz, under the same one-period contract."""
    in_process_1khz: AdmittanceGuidance
    """The same guidance in one process at 1 kHz, under the same one-period contract."""
    commands_lost: int
    """Commands the plant never received."""
    commands_refused: int
    """Commands the plant refused at its border (a servo reference beyond its speed or acceleration limit)."""
    late_commands_per_1e4_ticks: float
    """Commands later than the contract (not in by the period after their state), per 10 000 plant ticks."""
    held_ticks: int
    """Plant ticks on which no command came within the deadline (the arm held)."""
    round_trip_p50_ms: float
    """Median state-out → command-in time on the plant's clock."""
    round_trip_p99_ms: float
    """Its 99th percentile."""
    controller_compute_p50_us: float
    """Median time the controller took per command."""
    states_superseded_at_controller: int
    """States the controller dropped for a newer one."""
    plant_slipped_ms: float
    """How long the plant's schedule slipped in all (its own process woke late; the contract held)."""
    plant_sched_fifo: int
    """The plant's SCHED_FIFO priority (0: ordinary scheduling: the host refused it, or it was not asked)."""
    controller_sched_fifo: int
    """The controller's."""
    contract_kept_ticks: int
    """Ticks from the start up to the first whose command was not the one due (late or held)."""
    deviation_while_kept_m: float
    """Largest |tool − in-process tool| (500 Hz, same contract) over those ticks: 0 up to rounding when
    the network's timing changes nothing, as the contract promises."""
    deviation_max_m: float
    """Largest |tool − in-process tool| over the whole run (late commands make the runs differ)."""

    @property
    def rmse_ratio_vs_inprocess(self) -> float:
        """Networked over in-process tracking RMSE, both at 500 Hz (dimensionless)."""
        return self.networked.tracking_rmse_m / self.in_process_500hz.tracking_rmse_m

    @property
    def rmse_ratio_vs_inprocess_1khz(self) -> float:
        """Networked (500 Hz) over in-process (1 kHz) tracking RMSE (dimensionless)."""
        return self.networked.tracking_rmse_m / self.in_process_1khz.tracking_rmse_m


ZENOH_ADMITTANCE_TARGETS = (
    at_most("tracking_rmse_m", 0.002, "m", field="networked.tracking_rmse_m"),
    at_most("rmse_ratio_vs_inprocess", 1.10, "1"),
    equal("commands_lost", 0.0),
    equal("commands_refused", 0.0),  # the law keeps within the servo's limits, through the wrist alignment too
    at_most("oscillation_growth", 0.0, "1/s", field="networked.oscillation_growth_per_s"),
    reported("rmse_inprocess_500hz_m", "m", field="in_process_500hz.tracking_rmse_m"),
    reported("rmse_ratio_vs_inprocess_1khz", "1"),
    at_most("late_commands_per_1e4_ticks", 1000.0, "1"),  # the contract is how the loop runs, not its fallback
    reported("held_ticks", "1"),
    reported("round_trip_ms_p50", "ms", field="round_trip_p50_ms"),
    reported("round_trip_ms_p99", "ms", field="round_trip_p99_ms"),
    reported("controller_compute_us_p50", "µs", field="controller_compute_p50_us"),
    reported("states_superseded_at_controller", "1"),
    reported("plant_slipped_ms", "ms"),
    reported("plant_sched_fifo", "1"),
    reported("controller_sched_fifo", "1"),
    at_most("deviation_while_kept_m", 1e-9, "m"),
    reported("contract_kept_ticks", "1"),
    reported("deviation_max_m", "m"),
)


@register("arm-zenoh-admittance", "arm-admittance with plant and controller in two processes over Zenoh at 500 Hz, against in-process")
def run_arm_zenoh_admittance(options: RunOptions, report: ScenarioReport) -> None:
    duration = options.duration or 8.0
    options.progress.start("plant + controller over Zenoh")
    run = networked_admittance(duration, options.progress)
    period = 1.0 / ZENOH_RATE
    plant, trace = run["plant"], run["trace"]
    in_process = guide(duration, period=period, delay_ticks=1)
    for name in ("tool_position", "hand_force"):
        for k in range(4, len(trace[name]), 5):  # 100 Hz: t = 0.01, 0.02, … (the trace's tick k ends at (k + 1) / 500 s)
            options.recorder.log(f"arm_zenoh_admittance/{name}", float(trace["time"][k]), trace[name][k])
    log_arm_trace_scene(options.recorder, trace)
    figures = ZenohAdmittanceFigures(
        networked=tracking_figures(trace),
        in_process_500hz=in_process.figures(),
        in_process_1khz=guide(duration, period=ARM_PERIOD, delay_ticks=1).figures(),
        commands_lost=plant["commands"]["lost"],
        commands_refused=plant["commands"]["refused"],
        late_commands_per_1e4_ticks=1e4 * plant["late_commands"] / plant["tick"],
        held_ticks=plant["held_ticks"],
        round_trip_p50_ms=plant["round_trip_ms_p50"],
        round_trip_p99_ms=plant["round_trip_ms_p99"],
        controller_compute_p50_us=run["controller"]["compute_us_p50"],
        states_superseded_at_controller=run["controller"]["superseded_states"],
        plant_slipped_ms=1e3 * plant["slipped_seconds"],
        plant_sched_fifo=plant["scheduling"]["sched_fifo"] or 0,
        controller_sched_fifo=run["controller"]["scheduling"]["sched_fifo"] or 0,
        **_deviation_from(in_process, trace),
    )
    report.judge(figures, ZENOH_ADMITTANCE_TARGETS)
    report.notes.append(
        "round trip = the plant's state leaving → the answering command arriving (plant clock); each command is applied"
        " one period after its state (the contract), one later than that is late and replaced by the newest earlier one,"
        " and none for the deadline holds the arm."
        " The 1 kHz ratio shows the cost of the rate, not of the network."
    )
