"""A simulated plant behind the Zenoh link, in real time: the loop every networked stand-in shares.

Each period h the server publishes the plant's state (seq k), waits for the command that answers
seq k until the period ends, then applies one of:

* a fresh command (it answers k);
* the newest earlier command, if it arrived within its interface's deadline (``late_commands``);
* otherwise **hold**: the deadline watchdog trips (no valid command for T), the plant takes its
  own safe action (:meth:`Plant.hold`) and the status says ``hold`` until a valid command
  arrives again.

Commands are checked at the border: one the plant refuses (:meth:`Plant.refusal`: outside its
limits) is dropped and counted by reason, as if it had not come.

The plant obeys one controller, its owner: the first command stream it accepts. Commands from any
other stream are dropped and counted (``foreign``, and per stream in the status's
``refused_streams``, which is how an intruder learns it is refused). The owner keeps the plant
through watchdog trips; it loses it only when its liveliness token (``alive/controller/<stream>``)
is gone, or when it has been silent for its interface's deadline plus ``owner_grace``. Then the
plant is free (``owner`` null in the status) and whoever speaks next takes over (a restarted
controller is a new stream).

It runs in real time (a period's physics is computed as soon as its command is in, and the next
state leaves when the period is over), so a late or missing controller costs what it would cost
real hardware. Status (JSON) answers queries on ``<ns>/<robot>/status`` and is published there at
10 Hz; with a ROS 2 domain the plant also mirrors its state as ROS 2 CDR (:mod:`links.zenoh.ros2`).
"""

from __future__ import annotations

import json
import math
import time
from typing import Protocol

import numpy as np

from links.zenoh import wire
from links.zenoh.endpoint import LinkEndpoint, PeerNotFound
from links.zenoh.keys import stream_name
from links.zenoh.ros2 import Ros2Mirror
from links.zenoh.wire import PlantMode
from sims.plants.scene_recording import SceneRecording, decimation


class Plant(Protocol):
    """What a simulated plant gives the server."""

    platform: str
    command_kinds: frozenset[wire.Kind]
    joints: int | None
    """The joint count commands must have (None: not a joint-space plant)."""
    mirror_topics: tuple[str, ...]

    @property
    def time(self) -> float: ...

    def state_payloads(self, stream: int, seq: int, mode: PlantMode) -> tuple[bytes, bytes]:
        """(state, wrench) payloads of the current instant."""
        ...

    def mirror(self, mirror: Ros2Mirror) -> None:
        """Publish the current instant on the ROS 2 mirror's topics."""
        ...

    def deadline(self, command: wire.Message) -> float:
        """T [s] for this command's interface."""
        ...

    def refusal(self, command: wire.Message) -> str | None:
        """Why a well-formed command is refused (outside the plant's limits), or None to accept it.
        Called on the link's thread: it reads only the plant's fixed limits."""
        ...

    def apply(self, command: wire.Message, period: float) -> PlantMode:
        """Run one period under ``command``; the mode it ran in."""
        ...

    def trip(self, mode: PlantMode) -> None:
        """The watchdog tripped while in ``mode``: take the hold from the state as it is now."""
        ...

    def hold(self, period: float) -> None:
        """Run one period of the plant's own safe action."""
        ...

    def status(self) -> dict:
        """Plant-specific status entries (deadlines, limits)."""
        ...

    def record(self, trace: dict[str, list]) -> None:
        """Append this period's plant-specific trace entries."""
        ...

    def log_scene(self, scene: SceneRecording) -> None:
        """Draw the current instant's 3-D scene (bodies, arrows, the tool's frame)."""
        ...


class PlantServer:
    """Serves a :class:`Plant` over a :class:`~links.zenoh.endpoint.LinkEndpoint` (see the module docstring).

    Args:
        plant: the simulated plant.
        endpoint: the plant's side of the link.
        rate_hz: state/command rate.
        ros2_domain: mirror the plant's state as ROS 2 CDR on this domain (None: off).
        status_rate_hz: rate of the status publication.
        owner_grace: how long past its deadline a silent owner whose token is alive keeps the plant [s].
        scene: where the plant draws its 3-D scene, every n-th tick (:func:`~sims.plants.scene_recording.decimation`,
            n from the scene's rate); the caller saves its recorder (None: nowhere).
    """

    def __init__(
        self, plant: Plant, endpoint: LinkEndpoint, *, rate_hz: float = 500.0, ros2_domain: int | None = None, status_rate_hz: float = 10.0, owner_grace: float = 1.0,
        scene: SceneRecording | None = None,
    ) -> None:
        self.plant = plant
        self.endpoint = endpoint
        self.period = 1.0 / rate_hz
        self.owner_grace = owner_grace
        self.status_period = 1.0 / status_rate_hz
        self.scene = scene
        self._scene_every = 0 if scene is None else decimation(rate_hz, scene.rate_hz)
        keys = endpoint.keys
        self._state_publisher = endpoint.publisher(keys.state)
        self._wrench_publisher = endpoint.publisher(keys.wrench)
        self._status_publisher = endpoint.session.declare_publisher(keys.status)
        self.commands = endpoint.inbox(keys.command, plant.command_kinds, single_sender=True, joints=plant.joints, check=plant.refusal)
        self.controller = endpoint.presence(keys.alive_controller)
        self.handovers = 0
        """Times the owner lost the plant (token gone, or silent past its deadline plus the grace)."""
        self.mirror = None if ros2_domain is None else Ros2Mirror(endpoint.session, keys, domain=ros2_domain, topics=plant.mirror_topics)
        self.mode = PlantMode.WAITING
        self.tick = 0
        self.fresh_commands = 0
        self.late_commands = 0
        self.held_ticks = 0
        self.watchdog_trips = 0
        self.overruns = 0
        self.round_trips: list[float] = []
        """Seconds from a state leaving to its answer arriving, one per answered tick."""
        self.trace: dict[str, list] = {"time": [], "wall_time": [], "mode": [], "fresh": [], "arrived": []}
        self._wall_start = time.perf_counter()
        self._consumed = 0  # command arrivals already looked at
        self._fresh = self._arrived = False
        self._chosen_at = self._wall_start
        endpoint.serve_json(keys.status, self.status)  # once status() has everything it reads
        endpoint.declare_presence(keys.alive_plant)  # last: whoever sees it can already query and hear us

    def status(self) -> dict:
        """The plant's status (also the queryable's JSON reply)."""
        round_trips = np.array(self.round_trips[-10000:]) * 1e3
        commands = self.commands
        owner = commands.owner
        return {
            "platform": self.plant.platform,
            "mode": self.mode.name.lower(),
            "tick": self.tick,
            "time": self.plant.time,
            "period": self.period,
            **self.plant.status(),
            "controller_present": self.controller.alive,
            "owner": None if owner is None else stream_name(owner),
            "owner_claims": commands.claims,
            "owner_handovers": self.handovers,
            "owner_grace": self.owner_grace,
            "refused_streams": {stream_name(stream): count for stream, count in list(commands.refused_streams.items())},
            "refusals": dict(commands.refusals),
            "commands": commands.counts(),
            "fresh_commands": self.fresh_commands,
            "late_commands": self.late_commands,
            "held_ticks": self.held_ticks,
            "watchdog_trips": self.watchdog_trips,
            "overruns": self.overruns,
            "round_trip_ms_p50": float(np.median(round_trips)) if len(round_trips) else None,
            "round_trip_ms_p99": float(np.percentile(round_trips, 99)) if len(round_trips) else None,
        }

    def _publish_state(self) -> None:
        state, wrench = self.plant.state_payloads(self.endpoint.stream, self.tick, self.mode)
        self._state_publisher.put(state)
        self._wrench_publisher.put(wrench)
        if self.mirror is not None:
            self.plant.mirror(self.mirror)

    def _command_for_this_tick(self, published_at: float, deadline: float) -> wire.Message | None:
        """The command to apply over this period, or None for hold (see the module docstring)."""
        k = self.tick & 0xFFFFFFFF
        arrivals, command = self.commands.wait(self._consumed, deadline, lambda message: message.answers == k)
        fresh = command is not None and command.answers == k and arrivals > self._consumed
        self._arrived = arrivals > self._consumed
        self._consumed = arrivals
        self._fresh = fresh
        self._chosen_at = time.perf_counter()
        if fresh:
            self.fresh_commands += 1
            self.round_trips.append(self.commands.arrival_time - published_at)
            return command
        if command is not None and time.perf_counter() - self.commands.arrival_time <= self.plant.deadline(command):
            self.late_commands += 1
            return command
        return None

    def _release_lost_owner(self) -> None:
        """Free the plant if its owner's token is gone or it was silent past its deadline plus the grace."""
        commands = self.commands
        owner = commands.owner
        if owner is None:
            return
        _, last = commands.latest()
        silent = time.perf_counter() - commands.owner_heard
        if self.controller.gone(self.endpoint.keys.controller_token(owner)) or silent > self.plant.deadline(last) + self.owner_grace:
            commands.release()
            self.handovers += 1

    def _apply(self, command: wire.Message | None) -> None:
        if command is not None:
            self.mode = self.plant.apply(command, self.period)
            return
        if self.mode not in (PlantMode.WAITING, PlantMode.HOLD):
            self.watchdog_trips += 1
            self.plant.trip(self.mode)
            self.mode = PlantMode.HOLD
        self.held_ticks += self.mode is PlantMode.HOLD
        self.plant.hold(self.period)

    def run(self, *, duration: float = math.inf, max_wall_time: float = math.inf, wait_for_controller: float = 0.0) -> dict:
        """Serve until ``duration`` simulated seconds or ``max_wall_time`` wall seconds; the final status.

        With ``wait_for_controller`` > 0 the server first waits up to that long for the
        controller's liveliness token (declared after its subscriber, so it hears the first state),
        and the first tick waits as long for its answer: the clock starts with the controller, so a
        run is comparable with an in-process one. Every later tick gets one period.

        Raises:
            PeerNotFound: no controller's liveliness token within ``wait_for_controller``.
        """
        if wait_for_controller > 0 and not self.controller.wait_alive(wait_for_controller):
            raise PeerNotFound("controller", self.endpoint.keys.alive_controller, wait_for_controller)
        wall_start = self._wall_start = time.perf_counter()
        origin = wall_start  # the schedule: tick k's state leaves at origin + k h
        next_status = wall_start
        while self.plant.time < duration - 1e-9 and time.perf_counter() - wall_start < max_wall_time:
            published_at = time.perf_counter()
            self._release_lost_owner()
            self._publish_state()
            first = self.tick == 0 and wait_for_controller > 0
            tick_end = origin + (self.tick + 1) * self.period
            self._apply(self._command_for_this_tick(published_at, published_at + wait_for_controller if first else tick_end))
            self._record()
            if first:
                origin = time.perf_counter() - self.period  # the clock starts now: tick 1 leaves at once
                tick_end = origin + self.period
            if published_at >= next_status:
                self._status_publisher.put(json.dumps(self.status()).encode())
                next_status = published_at + self.status_period
            self.tick += 1
            remaining = tick_end - time.perf_counter()
            if remaining > 0:
                time.sleep(remaining)
            elif not first:
                self.overruns += 1
        self._publish_state()  # the final state, so a controller sees the end
        return self.status()

    def _record(self) -> None:
        self.trace["time"].append(self.plant.time)
        self.trace["wall_time"].append(self._chosen_at - self._wall_start)
        self.trace["mode"].append(int(self.mode))
        self.trace["fresh"].append(self._fresh)
        self.trace["arrived"].append(self._arrived)
        self.plant.record(self.trace)
        if self.scene is not None and self.tick % self._scene_every == 0:
            self.plant.log_scene(self.scene)

    def save_trace(self, path: str) -> None:
        """Write the run's trace as .npz: per tick the plant time at its end, the wall time since
        the start at which the tick's command (or hold) was chosen [s], the mode, whether the command
        was fresh, whether any new command had arrived (fresh or late), and the plant's own entries."""
        np.savez(path, **{name: np.array(values) for name, values in self.trace.items()})

    def close(self) -> None:
        if self.mirror is not None:
            self.mirror.close()
        self.endpoint.close()
