"""The Zenoh tests' loopback pair (a plant's and a controller's endpoint on a free port, closed after the
test) and a stand-in plant on it as a remote controller expects one."""

from __future__ import annotations

import socket
from dataclasses import dataclass

import pytest

from links.zenoh import wire
from links.zenoh.endpoint import Inbox, LinkEndpoint, Presence
from links.zenoh.keys import RobotKeys
from links.zenoh.session import loopback_pair
from sims.tooling.ports import free_port

KEYS = RobotKeys("test", "arm")


@pytest.fixture
def pair():
    plant_options, controller_options = loopback_pair(free_port(socket.SOCK_STREAM))
    plant = LinkEndpoint(plant_options, KEYS)
    controller = LinkEndpoint(controller_options, KEYS)
    yield plant, controller
    controller.close()
    plant.close()


@dataclass
class StandInPlant:
    """The plant side of :func:`pair` without a plant: it publishes what the test puts, hears the commands and
    answers the status query with a valid timing contract (2 ms, one tick)."""

    commands: Inbox
    states: object
    controllers: Presence


@pytest.fixture
def stand_in_plant(pair) -> StandInPlant:
    plant, _ = pair
    commands = plant.inbox(KEYS.command, frozenset((wire.Kind.TORQUE_COMMAND, wire.Kind.SERVO_COMMAND)), backlog=1024, joints=6)
    plant.serve_json(KEYS.status, lambda: {"period": 0.002, "delay_ticks": 1, "owner": None})
    states = plant.publisher(KEYS.state)
    controllers = plant.presence(KEYS.alive_controller)
    plant.declare_presence(KEYS.alive_plant)
    return StandInPlant(commands, states, controllers)
