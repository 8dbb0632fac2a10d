"""The control thread's receive path (links.zenoh.channel): a handler channel whose watchdog wakes a blocked
receive, wake-ups that never leave the session and cannot be forged, and a controller on it that notices a
silent plant.

Loopback peers on free ports with scouting off, closed at the end of each test; every blocking receive runs in
a thread joined with a timeout, and a planted wake-up releases it if the watchdog failed.
"""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from links.zenoh import wire
from links.zenoh.controller import RemoteController
from links.zenoh.keys import RobotKeys

pytestmark = [pytest.mark.network]

KEYS = RobotKeys("test", "arm")  # the pair's (conftest)
STATES = frozenset((wire.Kind.JOINT_STATE,))
ZERO = np.zeros(6)


def _receive_in_thread(channel) -> tuple[threading.Thread, list]:
    got: list = []
    thread = threading.Thread(target=lambda: got.append(channel.receive()), daemon=True)
    thread.start()
    return thread, got


def test_the_watchdog_wakes_a_receive_blocked_on_silence(pair) -> None:
    """Nothing is sent: receive() still returns, with no message, within a few wake_after (0.05 s), and the
    wake-up is counted, not taken for a malformed sample."""
    _, controller = pair
    channel = controller.channel(KEYS.state, STATES, joints=6, wake_after=0.05)
    thread, got = _receive_in_thread(channel)
    thread.join(timeout=2.0)
    woken = not thread.is_alive()
    if not woken:
        channel.wake()  # release the thread so the test can end and say what failed
        thread.join(timeout=2.0)
    assert woken and got == [[]]
    assert channel.counts()["wakes"] >= 1 and channel.counts()["malformed"] == 0 and channel.counts()["received"] == 0


def test_states_are_returned_in_order_and_forged_or_broken_samples_are_malformed(pair) -> None:
    """From the plant: a state, an empty payload, the bytes of a state of another kind, 16 random bytes, a second
    state. Only the two states come back, oldest first; the other three are malformed, none is a wake-up."""
    plant, controller = pair
    channel = controller.channel(KEYS.state, STATES, joints=6, wake_after=5.0)
    publisher = plant.publisher(KEYS.state)
    time.sleep(0.3)  # declarations propagate
    state = lambda seq: wire.encode_joint_state(plant.stream, seq, 0.002 * seq, wire.PlantMode.TORQUE, ZERO, ZERO, ZERO, ZERO)
    for payload in (state(0), b"", wire.encode_torque_command(plant.stream, 0, 0.0, 0, ZERO), np.random.default_rng(3).bytes(16), state(1)):
        publisher.put(payload)
    received: list = []
    end = time.monotonic() + 3.0
    while len(received) < 2 and time.monotonic() < end:
        received += channel.receive()
    assert [message.header.seq for _, message in received] == [0, 1]
    assert [stamp for stamp, _ in received] == sorted(stamp for stamp, _ in received)
    assert channel.counts()["malformed"] == 3 and channel.counts()["wakes"] == 0


def test_a_wake_up_never_leaves_the_session(pair) -> None:
    """A subscriber in the plant's session on the same key hears none of the controller's wake-ups, though the
    controller's channel counts them."""
    plant, controller = pair
    heard: list[bytes] = []
    plant.session.declare_subscriber(KEYS.state, lambda sample: heard.append(sample.payload.to_bytes()))
    channel = controller.channel(KEYS.state, STATES, wake_after=0.02)
    time.sleep(0.3)  # the watchdog wakes the idle channel several times meanwhile
    for _ in range(3):
        channel.wake()
    assert channel.receive() == [] and channel.counts()["wakes"] >= 3
    time.sleep(0.2)
    assert heard == []


def test_a_controller_on_the_channel_notices_its_plant_fall_silent(pair, stand_in_plant) -> None:
    """The plant's token stays alive but its states stop after 5: the controller, blocked in the channel, ends
    with "the plant is lost" about silence_timeout (0.3 s) after the last state, having answered all 5."""
    from interaction.types import TorqueCommand
    from platforms.arm.model import HOME

    class Still:
        def step(self, measured):
            return TorqueCommand(np.zeros(6))

    plant, controller = pair
    commands, states, controllers = stand_in_plant.commands, stand_in_plant.states, stand_in_plant.controllers
    remote = RemoteController(controller, lambda first, period, actuation_delay: Still(), params={"law": "still"})
    summary: dict = {}
    thread = threading.Thread(target=lambda: summary.update(remote.run(max_wall_time=20.0, plant_timeout=5.0, silence_timeout=0.3)), daemon=True)
    thread.start()
    assert controllers.wait_alive(5.0)
    time.sleep(0.2)  # declarations propagate
    for seq in range(5):
        states.put(wire.encode_joint_state(plant.stream, seq, 0.002 * seq, wire.PlantMode.TORQUE, HOME, ZERO, ZERO, ZERO))
        end = time.monotonic() + 3.0
        while commands.counts()["received"] <= seq and time.monotonic() < end:
            time.sleep(0.005)
    last = time.perf_counter()
    thread.join(timeout=5.0)
    ended_after = time.perf_counter() - last
    assert not thread.is_alive() and summary["ended"] == "the plant is lost (no state for 0.3 s)", summary
    assert summary["answered"] == 5 and summary["states"]["wakes"] >= 1
    assert 0.25 <= ended_after <= 0.3 + 1.0, ended_after  # silence_timeout from its last answer, then at most a wake_after late (and a loaded host)
