"""The plant server's timing contract (sims.servers.plant_server): the command answering state k is
applied over period k + d, whatever moment inside its d periods it arrived; one later than that is
late (the newest earlier command is applied instead, and it is never applied afterwards); before the
first is due the plant waits; a command that answers a state not yet sent is dropped.

An in-process server on a recording plant, and a controller thread in the test that answers each
state with a torque naming it (torque[0] = the seq it answers), holding chosen answers back.
"""

from __future__ import annotations

import gc
import threading
import time

import numpy as np
import pytest

from links.zenoh import wire
from links.zenoh.endpoint import LinkEndpoint
from links.zenoh.keys import RobotKeys
from links.zenoh.sequence import ticks_after
from links.zenoh.session import loopback_pair
from links.zenoh.wire import PlantMode
from sims.servers.plant_server import PlantServer
from sims.tooling.ports import free_port

pytestmark = [pytest.mark.network]

KEYS = RobotKeys("interaction", "contract")
RATE = 200.0  # [Hz] slow enough for a loaded host to answer every state in time


class RecordingPlant:
    """A plant that records which command it applied at each tick (torque[0] names the state answered)."""

    platform = "arm"
    command_kinds = frozenset((wire.Kind.TORQUE_COMMAND,))
    joints = 1
    mirror_topics = ()

    def __init__(self) -> None:
        self.time = 0.0
        self.applied: list[float] = []  # per tick: the answered seq, or NaN for hold
        self.late_ticks: list[float] = []  # per tick: how many periods older than the due one its state was, or NaN for hold

    def state_payloads(self, stream, seq, mode):
        zero = np.zeros(1)
        return wire.encode_joint_state(stream, seq, self.time, mode, zero, zero, zero, np.zeros(6)), b""

    def mirror(self, mirror) -> None:
        pass

    def deadline(self, command) -> float:
        return 0.2

    def refusal(self, command):
        return None

    def apply(self, command, period, late_ticks):
        self.applied.append(float(command.torque[0]))
        self.late_ticks.append(float(late_ticks))
        self.time += period
        return PlantMode.TORQUE

    def trip(self, mode) -> None:
        pass

    def hold(self, period) -> None:
        self.applied.append(np.nan)
        self.late_ticks.append(np.nan)
        self.time += period

    def status(self) -> dict:
        return {}

    def record(self, trace) -> None:
        pass


def _serve(delay_ticks: int, ticks: int, answer, plant: RecordingPlant | None = None) -> tuple[RecordingPlant, dict, dict]:
    """Run ``ticks`` periods with a controller thread; ``answer(seq)`` says how state seq is answered:
    a list of (wait [s], the seq the command names), sent in that order once each wait is over."""
    plant_options, controller_options = loopback_pair(free_port())
    plant = plant or RecordingPlant()
    server = PlantServer(plant, LinkEndpoint(plant_options, KEYS), rate_hz=RATE, delay_ticks=delay_ticks)
    link = LinkEndpoint(controller_options, KEYS)
    states = link.inbox(KEYS.state, frozenset((wire.Kind.JOINT_STATE,)), backlog=64)
    commands = link.publisher(KEYS.command)
    link.declare_presence(KEYS.controller_token(link.stream))
    done = threading.Event()

    def controller() -> None:
        sequence, held, seen = 0, [], 0
        while not done.is_set():
            seen, _ = states.wait(seen, min([time.perf_counter() + 0.01] + [entry[0] for entry in held]))
            for message in states.take():
                now = time.perf_counter()
                held += [(now + wait, order, names) for order, (wait, names) in enumerate(answer(message.header.seq))]
            for when, _, names in sorted(held):
                if time.perf_counter() >= when:
                    commands.put(wire.encode_torque_command(link.stream, sequence, 0.0, names, np.array([float(names)])))
                    sequence += 1
            held = [entry for entry in held if time.perf_counter() < entry[0]]

    failures: list[BaseException] = []

    def guarded() -> None:
        try:
            controller()
        except BaseException as error:  # noqa: BLE001 (the test fails on it below: a dead controller would pass as silence)
            failures.append(error)

    thread = threading.Thread(target=guarded, daemon=True)
    thread.start()
    try:
        status = server.run(duration=ticks / RATE, max_wall_time=30.0, wait_for_controller=10.0)
        trace = {name: np.array(values) for name, values in server.trace.items()}
    finally:
        done.set()
        thread.join(2.0)
        server.close()
        link.close()
    assert not failures, failures
    return plant, status, trace


def _check_contract(plant: RecordingPlant, trace: dict, delay_ticks: int) -> np.ndarray:
    """What holds on every tick, on time or not; the ticks that applied their due command."""
    applied = np.array(plant.applied)
    ticks = np.arange(len(applied))
    assert np.all(np.isnan(applied[:delay_ticks]))  # nothing is due before tick d: the plant waits
    fresh = trace["fresh"].astype(bool)
    assert np.array_equal(applied[fresh], ticks[fresh] - delay_ticks)  # on time: exactly the state k − d's answer
    late = ~fresh & ~np.isnan(applied)
    assert np.all(applied[late] < ticks[late] - delay_ticks)  # late: an earlier one, never a later one
    assert np.array_equal(np.array(plant.late_ticks)[fresh | late], (ticks - delay_ticks - applied)[fresh | late])  # the plant is told how late
    answered = applied[~np.isnan(applied)]
    assert np.all(np.diff(answered) >= 0)  # a command overtaken by a newer one is never applied after it
    return fresh


@pytest.mark.parametrize("delay_ticks", [1, 3])
def test_each_command_is_applied_d_periods_after_its_state(delay_ticks) -> None:
    plant, status, trace = _serve(delay_ticks, 120, lambda seq: [(0.0, seq)])
    fresh = _check_contract(plant, trace, delay_ticks)
    assert fresh.sum() >= 0.5 * (len(fresh) - delay_ticks), status  # the contract was exercised, not only its fallback
    assert status["delay_ticks"] == delay_ticks and status["future_answers"] == 0 and status["commands"]["lost"] == 0


def test_an_answer_later_than_its_periods_is_late_and_never_applied() -> None:
    """State 40's answer comes 3 periods late (d = 1): tick 41 re-applies state 39's, tick 42 applies state 41's;
    state 40's answer, when it comes, is overtaken and dropped."""
    period = 1.0 / RATE
    plant, status, trace = _serve(1, 80, lambda seq: [(3 * period if seq == 40 else 0.0, seq)])
    _check_contract(plant, trace, 1)
    applied = np.array(plant.applied)
    assert 40.0 not in applied
    if trace["fresh"][40] and trace["fresh"][42]:  # its neighbours were on time (on a loaded host they may not be)
        assert applied[41] == 39.0 and applied[42] == 41.0
    assert status["late_commands"] >= 1


def test_an_answer_to_a_state_not_yet_sent_is_dropped() -> None:
    """Each state's answer also names a state 5 ahead (a confused or hostile controller): those are counted and
    never applied."""
    plant, status, _ = _serve(1, 60, lambda seq: [(0.0, seq + 5), (0.0, seq)])  # the lie first
    applied = np.array(plant.applied)
    ticks = np.arange(len(applied))
    assert status["future_answers"] >= 50
    assert np.all(applied[1:][~np.isnan(applied[1:])] <= ticks[1:][~np.isnan(applied[1:])] - 1)


def test_a_controller_that_only_answers_states_not_yet_sent_is_held_after_the_deadline() -> None:
    """From state 20 on, every answer names a state 5 ahead: those commands arrive but are dropped, so they are
    not a controller speaking; the plant re-applies state 19's answer until the deadline (0.2 s), then holds."""
    plant, status, _ = _serve(1, 120, lambda seq: [(0.0, seq if seq < 20 else seq + 5)])
    applied = np.array(plant.applied)
    assert status["watchdog_trips"] >= 1 and np.all(np.isnan(applied[-20:])), applied[-25:]
    reapplied = applied[21:50][~np.isnan(applied[21:50])]  # state 19's answer, or on a loaded host an earlier one that came in time
    assert len(set(reapplied)) <= 1 and np.all(reapplied <= 19.0), applied[15:50]


class _FreezeWitnessPlant(RecordingPlant):
    """A recording plant that also notes, per tick, how many objects the collector has frozen."""

    def __init__(self) -> None:
        super().__init__()
        self.frozen: list[int] = []

    def apply(self, command, period, late_ticks):
        self.frozen.append(gc.get_freeze_count())
        return super().apply(command, period, late_ticks)

    def hold(self, period) -> None:
        self.frozen.append(gc.get_freeze_count())
        super().hold(period)


def test_the_server_freezes_the_collector_once_built() -> None:
    """From the first tick on (waiting included), the objects alive once the server was built are frozen out of the
    collector, and the status says how many."""
    gc.unfreeze()
    plant, status, _ = _serve(1, 10, lambda seq: [(0.0, seq)], _FreezeWitnessPlant())
    assert len(plant.frozen) == 10 and min(plant.frozen) > 1000 and status["frozen_objects"] > 1000


def test_seq_order_is_modulo_two_to_the_32() -> None:
    assert ticks_after(5, 3) == 2 and ticks_after(3, 5) == -2
    assert ticks_after(2, 0xFFFFFFFE) == 4 and ticks_after(0xFFFFFFFE, 2) == -4


@pytest.mark.parametrize("delay_ticks", [0, 1001, 1.5, True])
def test_a_delay_outside_the_contract_is_refused(delay_ticks) -> None:
    with pytest.raises(ValueError, match="delay_ticks"):
        PlantServer(RecordingPlant(), None, delay_ticks=delay_ticks)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    "status",
    [{}, {"period": 0.002}, {"period": 0.002, "delay_ticks": True}, {"period": 0.002, "delay_ticks": 0}, {"period": float("nan"), "delay_ticks": 1}, {"period": 5.0, "delay_ticks": 1}, {"period": 0.002, "delay_ticks": 1.0}],
)
def test_a_controller_refuses_a_status_without_a_valid_contract(status) -> None:
    from interaction.errors import ConfigurationError
    from links.zenoh.controller import timing_contract

    with pytest.raises(ConfigurationError, match="timing contract"):
        timing_contract(status)
    assert timing_contract({"period": 0.002, "delay_ticks": 3}) == (0.002, 3)
