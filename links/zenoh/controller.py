"""The controller side of a networked plant (the arm or the hexarotor): ``interact controller``.

Each state that arrives is answered by one command (torques, servo references or a body wrench,
by the command's type) that names the state's seq. When several states queued up while the
previous one was being computed, every one of them is still stepped through the controller, in
order, so its integrators (an admittance's compliant frame, a force loop's integral, the
resolved-rate reference) advance exactly as the plant's clock did. Each is answered whose answer
is still due: the plant applies the answer to state j at tick j + d (its contract of d periods),
so the newest state's seq n is the plant's tick now, and state j is answered when j + d > n. The
others are counted ``superseded``: a controller never answers what the plant can only apply late,
and never loses time either. The controller is built from the first state it receives, so a law can start from
where the arm is (bumpless: its first command is what holds the arm still). Once the first law is
built and warmed up, the objects alive are frozen out of the garbage collector
(:mod:`links.collector`): a full collection of them took 25–30 ms here, past the plant's 20 ms
torque deadline.

States are received in the control thread from a Zenoh handler channel
(:class:`~links.zenoh.channel.WakeableChannel`: no Python on Zenoh's thread, its watchdog wakes a
loop whose plant fell silent). Presence: the subscriber is declared before this side's liveliness token
(``alive/controller/<stream>``), so when the plant sees the controller it can already hear it. The
loop ends when the plant's token vanishes, after ``max_wall_time``, or when no state came for
``silence_timeout``.

One owner: the plant's status (queried at the start, then heard at 10 Hz) names the stream it
obeys (and lists the streams it refused). A controller that finds another owner is refused: it says so (``on_refused``) and either ends (``wait=False``) or
stops commanding and waits until the plant is free (``owner`` null), then starts afresh from the
newest state (bumpless) and claims it.

No state can end the loop: a step that raises an :class:`~interaction.errors.InteractionError`, an
arithmetic or a linear-algebra error on a wire-valid but absurd state (1e150 rad) is counted
(``step_errors``) and that state is not answered, as is a command that is not finite
(``nonfinite_commands``); the plant's watchdog then holds, and the law, whose state may be spoilt,
is built afresh from the next state.
"""

from __future__ import annotations

import collections
import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import pinocchio as pin

from interaction.errors import ConfigurationError, InteractionError
from interaction.gains import ImpedanceGains
from interaction.spatial import rotation_from_wxyz
from interaction.types import TorqueCommand, WrenchCommand
from links.collector import CollectorPauses, freeze_after_warmup
from links.realtime import current_scheduling
from links.zenoh import wire
from links.zenoh.endpoint import LinkEndpoint, PeerNotFound
from links.zenoh.keys import stream_name
from links.zenoh.sequence import ticks_after
from platforms.arm.controllers import ServoReference
from platforms.arm.model import ArmState
from platforms.hexarotor.controllers import BodyState

MeasuredState = ArmState | BodyState
PlatformCommand = TorqueCommand | ServoReference | WrenchCommand
"""What a platform controller answers a state with: joint torques, servo references, or a body wrench."""


@dataclass(frozen=True, slots=True)
class ControllerParams:
    """What a remote controller runs, as its ``params`` queryable answers it.

    Attributes:
        law: the behaviour law (``"impedance"``, ``"admittance"``).
        interface: the plant interface its commands drive (``"torque"``, ``"servo"``, ``"wrench"``).
        gains: the law's 𝔐, 𝔅, 𝔎 at the tool, translation first.
        frame: where the gains act, in words (e.g. ``"arm tool tip, translation first"``).
    """

    law: str
    interface: str
    gains: ImpedanceGains
    frame: str

    def as_json(self) -> dict:
        """The queryable's JSON object: law, interface, inertia, damping, stiffness, frame."""
        gains = self.gains
        return {"law": self.law, "interface": self.interface, "inertia": gains.inertia.tolist(), "damping": gains.damping.tolist(), "stiffness": gains.stiffness.tolist(), "frame": self.frame}


class PlatformController(Protocol):
    """A platform controller as a remote controller runs it: states in, commands out, and its params."""

    def step(self, measured: MeasuredState) -> PlatformCommand:
        """One tick: the command for the coming period."""
        ...

    def params(self) -> ControllerParams:
        """The law, interface, gains and frame it runs."""
        ...


class ControllerFactory(Protocol):
    def __call__(self, first_state: MeasuredState, period: float, actuation_delay: float) -> PlatformController:
        """The platform controller for a plant that applies each command ``actuation_delay`` seconds
        after the state it answers (its timing contract: ``delay_ticks`` periods)."""
        ...


def measured_state(message: wire.JointStateMessage | wire.BodyStateMessage) -> MeasuredState:
    """The platform's measured state from a state message (quaternion (w, x, y, z) → rotation)."""
    if isinstance(message, wire.JointStateMessage):
        return ArmState(message.position, message.velocity, message.wrench_ext_tool, applied_torque=message.effort)
    return BodyState(pin.SE3(rotation_from_wxyz(message.quaternion_wxyz), message.position_world.copy()), message.twist_body, message.wrench_ext_tool)


def command_payload(command: PlatformCommand, stream: int, seq: int, stamp: float, answers: int) -> bytes:
    """The wire form of a platform controller's command, by the command's type."""
    match command:
        case TorqueCommand():
            return wire.encode_torque_command(stream, seq, stamp, answers, command.torque)
        case ServoReference():
            return wire.encode_servo_command(stream, seq, stamp, answers, command.position, command.velocity, command.accel)
        case WrenchCommand():
            return wire.encode_body_wrench_command(stream, seq, stamp, answers, command.wrench)
    raise TypeError(f"expected a TorqueCommand, ServoReference or WrenchCommand, got {type(command).__name__}")


def timing_contract(status: dict) -> tuple[float, int]:
    """(period [s], actuation delay [periods]) from a plant's status: its ``period`` and ``delay_ticks``
    (:mod:`sims.servers.plant_server`).

    Raises:
        ConfigurationError: either missing, or outside what a plant serves (a period in
            (0, 1] s, 1 … 1000 ticks of delay).
    """
    period, ticks = status.get("period"), status.get("delay_ticks")
    if not (type(period) in (float, int) and 0.0 < period <= 1.0 and type(ticks) is int and 1 <= ticks <= 1000):  # JSON true is no tick count
        raise ConfigurationError(f"the plant's status gives no valid timing contract (period {period!r} s, delay_ticks {ticks!r})")
    return float(period), ticks


WAKE_AFTER = 0.1
"""How long the control thread stays blocked on a silent plant before it looks at the plant's
presence, its silence and the wall-time limit [s] (:class:`~links.zenoh.channel.WakeableChannel`)."""

TIMING = ("seq", "arrived", "woke", "computed", "sent")
"""What the controller notes per answered state: the state's seq, when the control thread took it
from Zenoh's channel (``arrived``), when it began to answer it (``woke``), when the command was
computed, when it was put."""
TIMING_KEPT = 100_000
"""How many answered states :attr:`RemoteController.timing` keeps, the latest (100 s at 1 kHz): a controller
that runs for hours must not grow without bound."""

STEP_ERRORS = (InteractionError, ArithmeticError, np.linalg.LinAlgError)
"""What a controller step may raise on a wire-valid but absurd state; the loop counts it and goes on."""


def _finite(command: PlatformCommand) -> bool:
    match command:
        case TorqueCommand():
            values = command.torque
        case ServoReference():
            values = np.concatenate((command.position, command.velocity, command.accel))
        case _:
            values = command.wrench
    return math.isfinite(float(np.dot(values, values)))


class RemoteController:
    """Answers the plant's states with commands (see the module docstring).

    Args:
        endpoint: the controller's side of the link.
        make_controller: builds the platform controller from the first state, the period and the
            plant's actuation delay (its status's ``delay_ticks`` × ``period``).
        params: what the ``params`` queryable answers (JSON) until the controller is built; then
            it answers the controller's :meth:`PlatformController.params`.
        joints: the arm's joint count; joint states with another count are dropped as malformed.
        wait: when refused, wait for the plant to be free (True) or end the run (False).
        on_refused: told, once per refusal, the owner's stream name (8 hex digits).
    """

    def __init__(
        self,
        endpoint: LinkEndpoint,
        make_controller: ControllerFactory,
        *,
        params: dict,
        joints: int = 6,
        wait: bool = True,
        on_refused: Callable[[str], None] = lambda owner: None,
    ) -> None:
        keys = endpoint.keys
        self.endpoint = endpoint
        self.make_controller = make_controller
        self.params = params
        self.states = endpoint.channel(keys.state, frozenset((wire.Kind.JOINT_STATE, wire.Kind.BODY_STATE)), joints=joints, wake_after=WAKE_AFTER)
        self._commands = endpoint.publisher(keys.command)
        self.plant = endpoint.presence(keys.alive_plant)
        self.wait = wait
        self.on_refused = on_refused
        self.refused = False
        self.ended: str | None = None
        """Why the last run ended (None before one has)."""
        self.refusals = 0
        self.step_errors = 0
        self.nonfinite_commands = 0
        self._status: dict = {}
        self._subscriber = endpoint.session.declare_subscriber(keys.status, self._on_status)
        endpoint.serve_json(keys.params, self._params)
        endpoint.declare_presence(keys.controller_token(endpoint.stream))
        self.controller: PlatformController | None = None
        self.answered = 0
        self.superseded = 0
        self.timing: dict[str, collections.deque[float]] = {name: collections.deque(maxlen=TIMING_KEPT) for name in TIMING}
        """Per answered state (the latest :data:`TIMING_KEPT`), :data:`TIMING`'s entries (``time.perf_counter()``, CLOCK_MONOTONIC on Linux:
        one clock with the plant's trace on one host)."""
        self.collections = CollectorPauses()
        """The garbage collections during :meth:`run`."""
        self.frozen_objects = 0
        """How many objects the collector skips since the first law was built (:func:`~links.collector.freeze_after_warmup`)."""
        self._seq = 0

    def _params(self) -> dict:
        return self.params if self.controller is None else self.controller.params().as_json()

    def _on_status(self, sample) -> None:
        """Zenoh thread: keep the plant's newest status (one that does not parse is ignored)."""
        try:
            status = json.loads(sample.payload.to_bytes())
        except ValueError:
            return
        if isinstance(status, dict):
            self._status = status

    def _check_owner(self) -> None:
        """Refused when the plant obeys another stream; free again when it obeys none."""
        status, me = self._status, stream_name(self.endpoint.stream)
        owner = status.get("owner")
        if self.refused:
            if "owner" in status and owner is None:
                self.refused, self.controller = False, None  # free: start afresh from the newest state
            return
        if owner is not None and owner != me:
            self.refused, self.controller = True, None
            self.refusals += 1
            self.on_refused(str(owner))

    def _step(self, message: wire.JointStateMessage | wire.BodyStateMessage, period: float, actuation_delay: float):
        state = measured_state(message)
        if self.controller is None:
            self._compile(state, period, actuation_delay)
            self.controller = self.make_controller(state, period, actuation_delay)
            if not self.frozen_objects:  # once: a law rebuilt later stays collectable
                self.frozen_objects = freeze_after_warmup()
        return self.controller.step(state)

    def _compile(self, state: MeasuredState, period: float, actuation_delay: float) -> None:
        """Step a throwaway controller built from the first state a few times, answering nothing: numba
        compiles a kernel on its first call with each signature (seconds on a fresh install's cold cache:
        20 s seen), and a compile between two answers would leave the plant silent past its deadline."""
        scratch = self.make_controller(state, period, actuation_delay)
        for _ in range(3):
            scratch.step(state)

    def _answer(self, messages: list[tuple[float, wire.JointStateMessage | wire.BodyStateMessage]], period: float, delay_ticks: int) -> None:
        """Step every queued state in order; answer those whose answers are still due (see the module docstring)."""
        newest = messages[-1][1].header.seq
        actuation_delay = delay_ticks * period
        for arrived, message in messages:
            woke = time.perf_counter()
            try:
                command = self._step(message, period, actuation_delay)
            except STEP_ERRORS:
                self.step_errors += 1
                self.controller = None
                return
            if ticks_after(newest, message.header.seq) >= delay_ticks:  # due at or before the tick of the newest state: already late
                self.superseded += 1
                continue
            if not _finite(command):
                self.nonfinite_commands += 1
                self.controller = None
                return
            computed = time.perf_counter()
            self._commands.put(command_payload(command, self.endpoint.stream, self._seq, message.header.time, message.header.seq))
            self._seq += 1
            self.answered += 1
            for name, value in zip(TIMING, (message.header.seq, arrived, woke, computed, time.perf_counter()), strict=True):
                self.timing[name].append(value)

    def run(self, *, max_wall_time: float = math.inf, plant_timeout: float = 10.0, silence_timeout: float = 2.0) -> dict:
        """Serve until the plant goes away (or the limits); a summary of the run.

        Raises:
            PeerNotFound: no plant's liveliness token, or no reply to the status query, within
                ``plant_timeout``.
        """
        if not self.plant.wait_alive(plant_timeout):
            raise PeerNotFound("plant", self.endpoint.keys.alive_plant, plant_timeout)
        status = self.endpoint.query_json(self.endpoint.keys.status, timeout=plant_timeout)
        if status is None:
            raise PeerNotFound("plant", self.endpoint.keys.status, plant_timeout, reply=True)
        period, delay_ticks = timing_contract(status)
        self._status = self._status or status
        with self.collections:
            self._serve(period, delay_ticks, max_wall_time, silence_timeout)
        return self.summary()

    def _serve(self, period: float, delay_ticks: int, max_wall_time: float, silence_timeout: float) -> None:
        start = listening_since = time.perf_counter()
        self.ended = "the wall-time limit"
        while time.perf_counter() - start < max_wall_time:
            messages = self.states.receive()  # blocks; the channel's watchdog wakes it every WAKE_AFTER s of silence
            if not messages:
                if self.states.closed:
                    self.ended = "the link was closed"
                    break
                if not self.plant.alive:
                    self.ended = "the plant is gone (its liveliness token was dropped)"
                    break
                if time.perf_counter() - max(listening_since, self.states.arrival_time) > silence_timeout:  # silent while listened to
                    self.ended = f"the plant is lost (no state for {silence_timeout:g} s)"
                    break
                continue
            self._check_owner()
            if self.refused and not self.wait:
                self.ended = "refused by the plant (it obeys another controller)"
                break
            if not self.refused:
                self._answer(messages, period, delay_ticks)
                listening_since = time.perf_counter()  # a long step (the first one compiles) is not the plant's silence

    def save_timing(self, path: str) -> None:
        """Write :attr:`timing` as .npz, one array per entry of :data:`TIMING`, and the garbage
        collections (``gc_generation``, ``gc_started``, ``gc_seconds``)."""
        pauses = self.collections
        np.savez(path, **{name: np.array(values) for name, values in self.timing.items()}, gc_generation=np.array(pauses.generation), gc_started=np.array(pauses.started), gc_seconds=np.array(pauses.seconds))

    def summary(self) -> dict:
        compute = (np.array(self.timing["sent"]) - np.array(self.timing["woke"])) * 1e6
        return {
            "ended": self.ended,
            "answered": self.answered,
            "superseded_states": self.superseded,
            "refused": self.refused,
            "refusals": self.refusals,
            "step_errors": self.step_errors,
            "nonfinite_commands": self.nonfinite_commands,
            "states": self.states.counts(),
            "scheduling": current_scheduling().as_json(),
            "compute_us_p50": float(np.median(compute)) if len(compute) else None,
            "compute_us_p99": float(np.percentile(compute, 99)) if len(compute) else None,
            "collections": len(self.collections.seconds),
            "collection_ms_max": 1e3 * self.collections.longest(),
            "frozen_objects": self.frozen_objects,
        }

