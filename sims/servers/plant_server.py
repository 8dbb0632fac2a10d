"""A simulated plant behind the Zenoh link, in real time: the loop every networked stand-in shares.

**The timing contract: a fixed actuation delay of d periods** (d = ``delay_ticks``, 1 unless an
experiment adds a known delay). Tick k starts on the schedule t_k = t_0 + k h: the server publishes
the plant's state (seq k), and at once applies, over the period [t_k, t_k + h], the command that
answers state k − d. That command had d whole periods to come back (d = 1: the controller's compute
and the two trips fit in one period), so *when* it arrived inside that window changes nothing: a run
in which every command is on time is exactly the run of the same law in one process with the same
delay (:func:`sims.rigs.hand_guiding.admittance_guidance` with ``delay_ticks``), and the controller,
told d in the status, can predict over it (:class:`~platforms.arm.controllers.ArmAdmittanceController`'s
``actuation_delay``). Physics no longer waits for the network: it runs while the controller computes.

Every command gets at least (1 − :data:`SCHEDULE_SLACK`) h after its state actually left: when the
server itself wakes late (its host descheduled it: a stand-in's stall that real hardware would not
have), the schedule slips by the lateness instead of running the missed ticks back to back, which
would leave their answers no time (``slips``, ``slipped_seconds``: the simulation's real-time factor
dips, the contract holds).

The command applied is one of:

* the command due (it answers k − d: ``fresh_commands``);
* the newest earlier command, if any command answering a state sent arrived within its interface's deadline
  (``late_commands``: the due one is later than d whole periods). The plant is told how many periods
  older than the due one its state is, and carries it over them as its interface defines (the arm's
  servo along the reference's velocity: :mod:`sims.servers.arm_plant`);
* otherwise **hold**: the deadline watchdog trips (no valid command for T), the plant takes its
  own safe action (:meth:`Plant.hold`) and the status says ``hold`` until a valid command
  arrives again. Before the first command is due (k < d) the plant holds in ``waiting``. With a
  delay d h longer than the deadline, the commands already in hand are applied after the controller
  falls silent, so the hold comes d h after the last arrival.

Commands are checked at the border: one the plant refuses (:meth:`Plant.refusal`: outside its
limits) is dropped and counted by reason, as if it had not come; one that answers a state not yet
sent is dropped and counted (``future_answers``).

The plant obeys one controller, its owner: the first command stream it accepts. Commands from any
other stream are dropped and counted (``foreign``, and per stream in the status's
``refused_streams``, which is how an intruder learns it is refused). The owner keeps the plant
through watchdog trips; it loses it only when its liveliness token (``alive/controller/<stream>``)
is gone, or when it has been silent for its interface's deadline plus ``owner_grace``. Then the
plant is free (``owner`` null in the status) and whoever speaks next takes over (a restarted
controller is a new stream).

It runs in real time: a late or missing controller costs what it would cost real hardware. The
objects alive once the server is built are frozen out of the garbage collector
(:mod:`links.collector`), so no full collection walks them between two ticks. Status
(JSON) answers queries on ``<ns>/<robot>/status`` and is published there at 10 Hz; with a ROS 2
domain the plant also mirrors its state as ROS 2 CDR (:mod:`links.zenoh.ros2`).
"""

from __future__ import annotations

import json
import math
import time
from typing import Protocol

import numpy as np

from links.collector import CollectorPauses, freeze_after_warmup
from links.realtime import current_scheduling
from links.zenoh import wire
from links.zenoh.endpoint import LinkEndpoint, PeerNotFound
from links.zenoh.keys import stream_name
from links.zenoh.ros2 import Ros2Mirror
from links.zenoh.sequence import ticks_after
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

    def apply(self, command: wire.Message, period: float, late_ticks: int) -> PlantMode:
        """Run one period under ``command``, which answers a state ``late_ticks`` periods older than the
        one due (0: the due command; more: a late tick); the mode it ran in."""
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


SEQ_MASK = 0xFFFFFFFF
"""Seqs and ``answers`` are 32-bit on the wire (:mod:`links.zenoh.wire`): compared modulo 2³²."""

SCHEDULE_SLACK = 0.1
"""How much of a period a tick may start late (a sleep's overshoot) before the schedule slips."""

MAX_DELAY_TICKS = 1000
"""The longest actuation delay a server accepts [periods] (1 s at 1 kHz)."""


class PlantServer:
    """Serves a :class:`Plant` over a :class:`~links.zenoh.endpoint.LinkEndpoint` (see the module docstring).

    Args:
        plant: the simulated plant.
        endpoint: the plant's side of the link.
        rate_hz: state/command rate.
        delay_ticks: the actuation delay d: the command answering state k is applied over period k + d.
        ros2_domain: mirror the plant's state as ROS 2 CDR on this domain (None: off).
        status_rate_hz: rate of the status publication.
        owner_grace: how long past its deadline a silent owner whose token is alive keeps the plant [s].
        scene: where the plant draws its 3-D scene, every n-th tick (:func:`~sims.plants.scene_recording.decimation`,
            n from the scene's rate); the caller saves its recorder (None: nowhere).

    Raises:
        ValueError: ``delay_ticks`` not an integer in 1 … :data:`MAX_DELAY_TICKS`.
    """

    def __init__(
        self,
        plant: Plant,
        endpoint: LinkEndpoint,
        *,
        rate_hz: float = 500.0,
        delay_ticks: int = 1,
        ros2_domain: int | None = None,
        status_rate_hz: float = 10.0,
        owner_grace: float = 1.0,
        scene: SceneRecording | None = None,
    ) -> None:
        if type(delay_ticks) is not int or not 1 <= delay_ticks <= MAX_DELAY_TICKS:
            raise ValueError(f"delay_ticks must be an integer in 1 … {MAX_DELAY_TICKS}, got {delay_ticks!r}")
        self.plant = plant
        self.endpoint = endpoint
        self.period = 1.0 / rate_hz
        self.delay_ticks = delay_ticks
        self.owner_grace = owner_grace
        self.status_period = 1.0 / status_rate_hz
        self.scene = scene
        self._scene_every = 0 if scene is None else decimation(rate_hz, scene.rate_hz)
        keys = endpoint.keys
        self._state_publisher = endpoint.publisher(keys.state)
        self._wrench_publisher = endpoint.publisher(keys.wrench)
        self._status_publisher = endpoint.session.declare_publisher(keys.status)
        backlog = 2 * delay_ticks + 16  # every command of the d periods in flight, and a burst
        self.commands = endpoint.inbox(keys.command, plant.command_kinds, backlog, single_sender=True, joints=plant.joints, check=plant.refusal)
        self.controller = endpoint.presence(keys.alive_controller)
        self.handovers = 0
        """Times the owner lost the plant (token gone, or silent past its deadline plus the grace)."""
        self.mirror = None if ros2_domain is None else Ros2Mirror(endpoint.session, keys, domain=ros2_domain, topics=plant.mirror_topics)
        self.mode = PlantMode.WAITING
        self.tick = 0
        self.fresh_commands = 0
        self.late_commands = 0
        self.future_answers = 0
        """Commands dropped because they answer a state not yet sent."""
        self.held_ticks = 0
        self.watchdog_trips = 0
        self.overruns = 0
        """Ticks whose work ran past the start of the next."""
        self.slips = 0
        """Times the schedule slipped (a tick left later than its slack allows)."""
        self.slipped_seconds = 0.0
        self.round_trips: list[float] = []
        """Seconds from a state leaving to a command that answers it arriving, one per command received."""
        self.trace: dict[str, list] = {"time": [], "wall_time": [], "mode": [], "fresh": [], "arrived": [], "state_sent": [], "command_answers": [], "command_arrived": []}
        self._wall_start = time.perf_counter()
        self._published_at = np.full(backlog, -math.inf)  # ring: when state seq s left, at s mod backlog
        self._pending: dict[int, wire.Message] = {}  # commands not yet due, by the seq they answer
        self._last: wire.Message | None = None  # the newest command that was due
        self._late_ticks = 0  # how many periods older than the due one the state the applied command answers is
        self._heard = -math.inf  # perf_counter() of the newest command that answers a state sent
        self._fresh = self._arrived = False
        self._chosen_at = self._state_sent = self._wall_start
        self._scheduling = current_scheduling().as_json()
        self.collections = CollectorPauses()
        """The garbage collections during :meth:`run`."""
        self.frozen_objects = freeze_after_warmup()
        """How many objects the collector skips: those alive once the server is built (:mod:`links.collector`)."""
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
            "delay_ticks": self.delay_ticks,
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
            "future_answers": self.future_answers,
            "held_ticks": self.held_ticks,
            "watchdog_trips": self.watchdog_trips,
            "overruns": self.overruns,
            "slips": self.slips,
            "slipped_seconds": self.slipped_seconds,
            "collections": len(self.collections.seconds),
            "collection_ms_max": 1e3 * self.collections.longest(),
            "frozen_objects": self.frozen_objects,
            "scheduling": self._scheduling,
            "round_trip_ms_p50": float(np.median(round_trips)) if len(round_trips) else None,
            "round_trip_ms_p99": float(np.percentile(round_trips, 99)) if len(round_trips) else None,
        }

    def _publish_state(self) -> None:
        state, wrench = self.plant.state_payloads(self.endpoint.stream, self.tick, self.mode)
        self._published_at[self.tick % len(self._published_at)] = sent = time.perf_counter()
        self._state_publisher.put(state)
        self._wrench_publisher.put(wrench)
        if self.mirror is not None:
            self.plant.mirror(self.mirror)
        self._state_sent = sent

    def _take_commands(self) -> None:
        """Move the commands that arrived into the pending ones; stamp their round trips."""
        self._arrived = False
        ring = len(self._published_at)
        for arrival, command in self.commands.take_stamped():
            self._arrived = True
            age = ticks_after(self.tick & SEQ_MASK, command.answers)
            if age < 0 or age > self.tick:
                self.future_answers += 1
                continue
            if age < ring:
                self.round_trips.append(arrival - self._published_at[(self.tick - age) % ring])
            self.trace["command_answers"].append(command.answers)
            self.trace["command_arrived"].append(arrival)
            self._pending[command.answers] = command
            self._heard = arrival

    def _command_for_this_tick(self) -> wire.Message | None:
        """The command to apply over this period, or None for hold (see the module docstring); ``_late_ticks``
        says how many periods older than the due one the state it answers is."""
        self._take_commands()
        self._chosen_at = time.perf_counter()
        self._fresh = False
        if self.tick < self.delay_ticks:
            return None  # no command is due yet: waiting
        due = (self.tick - self.delay_ticks) & SEQ_MASK
        ready = sorted((answers for answers in self._pending if ticks_after(due, answers) >= 0), key=lambda answers: ticks_after(answers, due))
        for answers in ready:  # oldest first: the newest one due or overtaken is kept
            self._last = self._pending.pop(answers)
        if self._last is None:
            return None
        command = self._last
        self._late_ticks = ticks_after(due, command.answers)
        if ready and command.answers == due:
            self._fresh = True
            self.fresh_commands += 1
            return command
        if self._chosen_at - self._heard <= self.plant.deadline(command):  # the controller still speaks (a future answer does not count)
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
            self.mode = self.plant.apply(command, self.period, self._late_ticks)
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
        and after tick 0 waits as long for the answer to state 0: the clock starts with the
        controller, so a run is comparable with an in-process one. Every later tick keeps the schedule.

        Raises:
            PeerNotFound: no controller's liveliness token within ``wait_for_controller``.
        """
        if wait_for_controller > 0 and not self.controller.wait_alive(wait_for_controller):
            raise PeerNotFound("controller", self.endpoint.keys.alive_controller, wait_for_controller)
        with self.collections:
            self._serve(duration, max_wall_time, wait_for_controller)
        self._publish_state()  # the final state, so a controller sees the end
        return self.status()

    def _serve(self, duration: float, max_wall_time: float, wait_for_controller: float) -> None:
        wall_start = self._wall_start = time.perf_counter()
        origin = wall_start  # the schedule: tick k's state leaves at origin + k h
        next_status = wall_start
        while self.plant.time < duration - 1e-9 and time.perf_counter() - wall_start < max_wall_time:
            started = time.perf_counter()
            lateness = started - (origin + self.tick * self.period)
            if lateness > SCHEDULE_SLACK * self.period:  # woke late: the next answer still gets its period
                origin += lateness
                self.slips += 1
                self.slipped_seconds += lateness
            self._release_lost_owner()
            self._publish_state()
            self._apply(self._command_for_this_tick())
            self._record()
            first = self.tick == 0 and wait_for_controller > 0
            if first:
                self.commands.wait(0, started + wait_for_controller, lambda message: message.answers == 0)
                origin = time.perf_counter() - self.period  # the clock starts now: tick 1 leaves at once
            if started >= next_status:
                self._status_publisher.put(json.dumps(self.status()).encode())
                next_status = started + self.status_period
            self.tick += 1
            remaining = origin + self.tick * self.period - time.perf_counter()
            if remaining > 0:
                time.sleep(remaining)
            elif not first:
                self.overruns += 1

    def _record(self) -> None:
        self.trace["time"].append(self.plant.time)
        self.trace["wall_time"].append(self._chosen_at - self._wall_start)
        self.trace["mode"].append(int(self.mode))
        self.trace["fresh"].append(self._fresh)
        self.trace["arrived"].append(self._arrived)
        self.trace["state_sent"].append(self._state_sent)
        self.plant.record(self.trace)
        if self.scene is not None and self.tick % self._scene_every == 0:
            self.plant.log_scene(self.scene)

    def save_trace(self, path: str) -> None:
        """Write the run's trace as .npz: per tick the plant time at its end, the wall time since
        the start at which the tick's command (or hold) was chosen [s], the mode, whether the command
        was fresh, whether any new command had arrived (fresh or late), when its state was put
        (``state_sent``: ``time.perf_counter()``, CLOCK_MONOTONIC on Linux, one clock with the
        controller's timing on one host), and the plant's own entries; per command received, the seq
        it answers and when it arrived (``command_answers``, ``command_arrived``); ``wall_start``, the
        ``time.perf_counter()`` of wall time 0; the garbage collections (``gc_generation``,
        ``gc_started``, ``gc_seconds``)."""
        pauses = self.collections
        np.savez(path, **{name: np.array(values) for name, values in self.trace.items()}, wall_start=self._wall_start, gc_generation=np.array(pauses.generation), gc_started=np.array(pauses.started), gc_seconds=np.array(pauses.seconds))

    def close(self) -> None:
        if self.mirror is not None:
            self.mirror.close()
        self.endpoint.close()
