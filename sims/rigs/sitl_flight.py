"""Flights on real autopilot SITL (issue 15, item 5): the physics bridge and real PX4 v1.16 or
ArduCopter 4.7 as child processes, flown over MAVLink by :class:`~links.mavlink.offboard.OffboardClient`.

``interact sitl-flight px4|ardupilot``. The build comes from ``PX4_SITL_BUILD`` (``bin/px4``,
``etc/``) or ``ARDUPILOT_SITL_BIN`` (``arducopter``); each flight runs in a fresh temporary working
directory holding the shipped files of ``sitl/`` (the PX4 airframe; the ArduPilot defaults and Lua
mixer), the bridge first, then the autopilot, both always stopped on exit. Loopback only.

The figures come from what the autopilot reports over MAVLink (its estimate: LOCAL_POSITION_NED,
ATTITUDE; its motor outputs: SERVO_OUTPUT_RAW; STATUSTEXT), not from MuJoCo's ground truth, which
stays inside the bridge process.
"""

from __future__ import annotations

import contextlib
import math
import os
import shutil
import signal
import subprocess
import tempfile
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from sims.tooling.processes import child_process, interact_command, read
from sims.tooling.report import ScenarioReport, at_most, equal, reported

if TYPE_CHECKING:  # the link (and its generated dialect) loads only when a flight runs
    from links.mavlink.offboard import OffboardClient



SITL_CACHE = Path.home() / ".cache" / "interaction-control" / "sitl"
"""Where ``interact sitl-flight`` generates the SITL files from the MJCF when no checkout has them."""


def shipped_sitl_files() -> Path:
    """The SITL files: the checkout's ``sitl/`` beside the package (tested equal to what ``interact
    sitl-files`` generates), else ``./sitl`` (an installed package run in a checkout), else
    :data:`SITL_CACHE`."""
    for candidate in (Path(__file__).resolve().parents[2] / "sitl", Path.cwd() / "sitl"):
        if (candidate / "ardupilot").is_dir():
            return candidate
    return SITL_CACHE


SITL_FILES = shipped_sitl_files()
PX4_AIRFRAME = SITL_FILES / "px4" / "22100_mujoco_tilted_hexarotor"
PX4_MODEL = "mujoco_tilted_hexarotor"  # PX4_SIM_MODEL: rcS finds the airframe 22100_<model>
ARDUPILOT_DEFAULTS = SITL_FILES / "ardupilot" / "mujoco_tilted_hexarotor.parm"
ARDUPILOT_SCRIPTS = SITL_FILES / "ardupilot" / "scripts"
PX4_OFFBOARD = "udpin:127.0.0.1:14540"  # PX4's offboard link sends from 14580 to 14540
ARDUPILOT_SERIAL0 = "tcp:127.0.0.1:5760"
HOVER_ALTITUDE = 2.0  # [m] above home
HOLD = 30.0  # [s] of the hover measured
SETTLE = 5.0  # [s] after reaching the hover altitude, before the measured hold
SETPOINT_RATE = 50.0  # [Hz] position setpoints (PX4 wants > 2 Hz)
MAX_FLIGHT_WALL_TIME = 300.0  # [s] the bridge's own bound: it stops even if this process dies
WARNING = 4  # MAV_SEVERITY_WARNING: STATUSTEXTs of this severity or worse are autopilot warnings


class MissingBuild(RuntimeError):
    """The autopilot's SITL build is not where its environment variable points."""


def px4_build() -> Path:
    """``$PX4_SITL_BUILD`` (holding ``bin/px4`` and ``etc/``).

    Raises:
        MissingBuild: unset, or no PX4 there.
    """
    build = Path(os.environ.get("PX4_SITL_BUILD", "")).expanduser()
    if not os.environ.get("PX4_SITL_BUILD") or not (build / "bin" / "px4").is_file() or not (build / "etc").is_dir():
        raise MissingBuild(
            f"no PX4 SITL build: set PX4_SITL_BUILD to a px4_sitl_default build folder (bin/px4, etc/), got {os.environ.get('PX4_SITL_BUILD', '')!r}"
        )
    return build


def ardupilot_binary() -> Path:
    """``$ARDUPILOT_SITL_BIN`` (the ``arducopter`` SITL binary).

    Raises:
        MissingBuild: unset, or not an executable file.
    """
    binary = Path(os.environ.get("ARDUPILOT_SITL_BIN", "")).expanduser()
    if not os.environ.get("ARDUPILOT_SITL_BIN") or not binary.is_file() or not os.access(binary, os.X_OK):
        raise MissingBuild(
            f"no ArduPilot SITL build: set ARDUPILOT_SITL_BIN to the arducopter binary, got {os.environ.get('ARDUPILOT_SITL_BIN', '')!r}"
        )
    return binary


@contextlib.contextmanager
def autopilot_process(command: list[str], cwd: Path, env: dict | None = None) -> Iterator[subprocess.Popen]:
    """The autopilot in its own process group (PX4 starts helper processes), its output in
    ``cwd/autopilot.log``; on exit SIGINT to the group, SIGKILL after 10 s."""
    with open(cwd / "autopilot.log", "w") as log:
        process = subprocess.Popen(command, cwd=cwd, env=env, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, start_new_session=True)
    try:
        yield process
    finally:
        for sig in (signal.SIGINT, signal.SIGKILL):
            with contextlib.suppress(ProcessLookupError):
                os.killpg(process.pid, sig)
            try:
                process.wait(timeout=10.0)
                break
            except subprocess.TimeoutExpired:
                continue


@contextlib.contextmanager
def bridge_process(autopilot: str, scene: str, *options: str) -> Iterator[subprocess.Popen]:
    """``interact px4-bridge`` / ``interact ardupilot-bridge`` (with ``options``) as a child, returned once it listens."""
    with child_process(interact_command(f"{autopilot}-bridge", "--scene", scene, "--max-wall-time", str(MAX_FLIGHT_WALL_TIME), *options)) as process:
        deadline = time.monotonic() + 60.0  # a fresh environment compiles the plant's kernels first
        while "listening" not in read(process.log):
            if process.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"the {autopilot} bridge did not start: {read(process.log)[-1500:]}")
            time.sleep(0.1)
        yield process


@contextlib.contextmanager
def px4_sitl(scene: str, ft_port: int | None = None) -> Iterator[str]:
    """The bridge (sending the probe's F/T to 127.0.0.1:``ft_port``, if given), then PX4 with the shipped
    airframe in a fresh working directory; yields the client's address. Removes PX4's ``/tmp/px4-sock-0`` afterwards."""
    build = px4_build()
    with tempfile.TemporaryDirectory(prefix="sitl-flight-px4-") as directory:
        wd = Path(directory)
        shutil.copytree(build / "etc", wd / "etc", symlinks=True)
        shutil.copy(PX4_AIRFRAME, wd / "etc" / "init.d-posix" / "airframes" / PX4_AIRFRAME.name)
        env = dict(os.environ, PX4_SIM_MODEL=PX4_MODEL)
        env.pop("PX4_SYS_AUTOSTART", None)
        try:
            with bridge_process("px4", scene, *(("--ft-link", str(ft_port)) if ft_port else ())), autopilot_process([str(build / "bin" / "px4"), "-d", "-w", str(wd), str(wd / "etc")], wd, env):
                yield PX4_OFFBOARD
        finally:
            with contextlib.suppress(FileNotFoundError):
                os.remove("/tmp/px4-sock-0")


@contextlib.contextmanager
def ardupilot_sitl(scene: str, ft_port: int | None = None) -> Iterator[str]:
    """The bridge (sending the probe's F/T to 127.0.0.1:``ft_port``, if given), then arducopter on the JSON
    backend with copter.parm (if the source tree is beside the binary) and the shipped defaults, ``scripts/``
    in its working directory."""
    binary = ardupilot_binary()
    copter_parm = binary.parents[3] / "Tools" / "autotest" / "default_params" / "copter.parm"
    defaults = ",".join(str(p) for p in (copter_parm, ARDUPILOT_DEFAULTS) if p.is_file())
    with tempfile.TemporaryDirectory(prefix="sitl-flight-ardupilot-") as directory:
        wd = Path(directory)
        shutil.copytree(ARDUPILOT_SCRIPTS, wd / "scripts")
        command = [str(binary), "--model", "JSON:127.0.0.1", "--speedup", "1", "--defaults", defaults, "-I0"]
        with bridge_process("ardupilot", scene, *(("--ft-link", str(ft_port)) if ft_port else ())), autopilot_process(command, wd):
            yield ARDUPILOT_SERIAL0


def ardupilot_motor_range() -> tuple[float, float]:
    """The PWM [µs] at MOT_SPIN_MIN and MOT_SPIN_MAX of the shipped defaults: a motor at either is saturated."""
    values = dict(line.split()[:2] for line in ARDUPILOT_DEFAULTS.read_text().splitlines() if line.strip() and not line.startswith("#"))
    low, high = float(values["MOT_PWM_MIN"]), float(values["MOT_PWM_MAX"])
    return low + (high - low) * float(values["MOT_SPIN_MIN"]), low + (high - low) * float(values["MOT_SPIN_MAX"])


@dataclass
class FlightLog:
    """What the autopilot sent during a flight, sampled as it arrived (wall-clock times)."""

    position_times: list[float] = field(default_factory=list)
    positions_world: list[np.ndarray] = field(default_factory=list)
    """LOCAL_POSITION_NED as world ENU [m]."""
    attitude_times: list[float] = field(default_factory=list)
    yaws_world: list[float] = field(default_factory=list)
    """ATTITUDE yaw as world ENU yaw [rad]."""
    yaw_rates: list[float] = field(default_factory=list)
    """ATTITUDE yawspeed [rad/s] (FRD, about down)."""
    servo_times: list[float] = field(default_factory=list)
    servo_pwm: list[np.ndarray] = field(default_factory=list)
    texts: list[tuple[int, str]] = field(default_factory=list)
    """STATUSTEXT (severity, text)."""
    texts_before_arm: int = 0
    """How many of :attr:`texts` came before the accepted arm."""
    arm_refusals: int = 0

    def take(self, m) -> None:
        from links.mavlink import frames

        kind, now = m.get_type(), time.monotonic()
        if kind == "LOCAL_POSITION_NED":
            self.position_times.append(now)
            self.positions_world.append(frames.ned_to_world(np.array((m.x, m.y, m.z))))
        elif kind == "ATTITUDE":
            self.attitude_times.append(now)
            self.yaws_world.append(frames.yaw_from_ned(m.yaw))
            self.yaw_rates.append(m.yawspeed)
        elif kind == "SERVO_OUTPUT_RAW":
            self.servo_times.append(now)
            self.servo_pwm.append(np.array([getattr(m, f"servo{i}_raw") for i in range(1, 7)], dtype=float))
        elif kind == "STATUSTEXT":
            self.texts.append((m.severity, m.text))

    def window(self, times: list[float], values: list, start: float, end: float) -> np.ndarray:
        """The values sampled within [start, end] (wall clock)."""
        return np.array([v for t, v in zip(times, values) if start <= t <= end])


def recording_client(address: str, listener: Callable[[OffboardClient, object], None] | None = None) -> tuple[OffboardClient, FlightLog]:
    """An :class:`OffboardClient` on ``address`` whose every message from the vehicle also goes into a :class:`FlightLog`
    and, after the client took it, to ``listener(client, message)``."""
    from links.mavlink.offboard import OffboardClient

    log = FlightLog()

    class RecordingClient(OffboardClient):
        def absorb(self, m) -> None:
            super().absorb(m)
            if m.get_srcSystem() == self.target_system:
                log.take(m)
                if listener is not None:
                    listener(self, m)

    return RecordingClient(address), log


def wait_for(client: OffboardClient, condition: Callable[[], bool], timeout: float, what: str) -> None:
    """Poll until ``condition()``.

    Raises:
        VehicleTimeout: not within ``timeout`` seconds (wall clock).
    """
    from links.mavlink.offboard import VehicleTimeout

    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise VehicleTimeout(what, timeout, "; ".join(client.telemetry.status_texts[-3:]))
        client.poll(0.05)


def hold_for(client: OffboardClient, seconds: float) -> None:
    """Keep reading (and announcing ourselves) for ``seconds`` of wall time."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        client.poll(min(0.05, max(0.0, end - time.monotonic())))


def pre_arm_ok(client: OffboardClient) -> bool:
    """SYS_STATUS health has the pre-arm bit (0x10000000)."""
    status = client.latest.get("SYS_STATUS")
    return status is not None and bool(status.onboard_control_sensors_health & 0x10000000)


def request_streams(client: OffboardClient, period: float = 0.02) -> None:
    """LOCAL_POSITION_NED, ATTITUDE, SERVO_OUTPUT_RAW and SYS_STATUS every ``period`` s (or as the autopilot allows)."""
    from links.mavlink.endpoint import mavlink
    from links.mavlink.offboard import CommandError

    for message_id in (
        mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
        mavlink.MAVLINK_MSG_ID_ATTITUDE,
        mavlink.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW,
        mavlink.MAVLINK_MSG_ID_SYS_STATUS,
    ):
        with contextlib.suppress(CommandError):
            client.set_message_interval(message_id, period if message_id != mavlink.MAVLINK_MSG_ID_SYS_STATUS else 0.5, retries=5)


def arm_until_accepted(client: OffboardClient, log: FlightLog, timeout: float) -> None:
    """ARM_DISARM, retried until accepted (ArduPilot refuses until its EKF uses GPS); the refusals
    and the texts before the accepted arm go into ``log``."""
    from links.mavlink.offboard import CommandError

    deadline = time.monotonic() + timeout
    while True:
        try:
            client.arm()
            log.texts_before_arm = len(log.texts)
            return
        except CommandError:
            log.arm_refusals += 1
            if time.monotonic() > deadline:
                raise
            hold_for(client, 2.0)


def current_position(client: OffboardClient) -> np.ndarray:
    from links.mavlink import frames

    m = client.latest["LOCAL_POSITION_NED"]
    return frames.ned_to_world(np.array((m.x, m.y, m.z)))


def current_yaw(client: OffboardClient) -> float:
    from links.mavlink import frames

    return frames.yaw_from_ned(client.latest["ATTITUDE"].yaw)


def hover_reference(client: OffboardClient) -> tuple[np.ndarray, float]:
    """The hover setpoint: :data:`HOVER_ALTITUDE` above the estimated position now, world ENU [m], and the yaw now [rad]."""
    ground = current_position(client)
    return np.array((ground[0], ground[1], HOVER_ALTITUDE)), current_yaw(client)


@dataclass(frozen=True)
class HoverFigures:
    """A hover of :data:`HOLD` s at :data:`HOVER_ALTITUDE` m, as the autopilot reported it."""

    position_rms_error_m: float
    """rms of |estimated position − setpoint| over the hold."""
    position_max_error_m: float
    position_offset_m: float
    """|mean of (estimated position − setpoint)| over the hold: the steady part of the error."""
    yaw_max_error_deg: float
    yaw_rate_peak_deg_s: float
    """Largest |yaw rate| over the hold (a limit cycle shows here)."""
    yaw_rate_frequency_hz: float
    """Dominant frequency of the yaw rate over the hold (0 when it is noise-level)."""
    saturated_outputs: int
    """SERVO_OUTPUT_RAW samples over the hold with a rotor at its lowest or highest output."""
    max_output_fraction: float
    """Highest rotor output over the hold, 0..1 of its range."""
    autopilot_warnings: int
    """STATUSTEXTs of severity WARNING or worse from the accepted arm to the disarm."""
    arm_refusals: int
    """Arm commands refused before the autopilot was ready (ArduPilot: until its EKF uses GPS)."""
    hold_s: float
    flight_wall_time_s: float


HOVER_TARGETS = (
    at_most("position_rms_error_m", 0.02, "m"),
    reported("position_max_error_m", "m"),
    reported("position_offset_m", "m"),
    at_most("yaw_max_error_deg", 1.0, "deg"),
    reported("yaw_rate_peak_deg_s", "deg/s"),
    reported("yaw_rate_frequency_hz", "Hz"),
    equal("saturated_outputs", 0.0),
    reported("max_output_fraction", "1"),
    equal("autopilot_warnings", 0.0),
    reported("arm_refusals", ""),
    reported("hold_s", "s"),
    reported("flight_wall_time_s", "s"),
)


def dominant_frequency(times: np.ndarray, values: np.ndarray) -> float:
    """The strongest non-zero frequency [Hz] of an unevenly sampled signal (resampled evenly)."""
    if len(times) < 16 or np.ptp(values) < 1e-3:
        return 0.0
    even = np.linspace(times[0], times[-1], len(times))
    spectrum = np.abs(np.fft.rfft(np.interp(even, times, values) - np.mean(values)))
    frequencies = np.fft.rfftfreq(len(even), (even[-1] - even[0]) / (len(even) - 1))
    return float(frequencies[1 + np.argmax(spectrum[1:])])


def hover_figures(
    log: FlightLog, reference_world: np.ndarray, yaw_reference: float, start: float, end: float, output_range: tuple[float, float], started: float
) -> HoverFigures:
    positions = log.window(log.position_times, log.positions_world, start, end)
    errors = np.linalg.norm(positions - reference_world, axis=1) if len(positions) else np.array([math.nan])
    yaws = log.window(log.attitude_times, log.yaws_world, start, end)
    yaw_errors = np.degrees(np.abs(np.angle(np.exp(1j * (yaws - yaw_reference))))) if len(yaws) else np.array([math.nan])
    rate_times = log.window(log.attitude_times, log.attitude_times, start, end)
    rates = log.window(log.attitude_times, log.yaw_rates, start, end)
    pwm = log.window(log.servo_times, log.servo_pwm, start, end)
    low, high = output_range
    fractions = (pwm - low) / (high - low) if len(pwm) else np.array([[math.nan]])
    saturated = int(np.sum(np.any((pwm <= low + 0.5) | (pwm >= high - 0.5), axis=1))) if len(pwm) else 0
    return HoverFigures(
        position_rms_error_m=float(np.sqrt(np.mean(errors**2))),
        position_max_error_m=float(np.max(errors)),
        position_offset_m=float(np.linalg.norm(np.mean(positions - reference_world, axis=0))) if len(positions) else math.nan,
        yaw_max_error_deg=float(np.max(yaw_errors)),
        yaw_rate_peak_deg_s=float(np.degrees(np.max(np.abs(rates)))) if len(rates) else math.nan,
        yaw_rate_frequency_hz=dominant_frequency(rate_times, rates) if len(rates) else math.nan,
        saturated_outputs=saturated,
        max_output_fraction=float(np.max(fractions)),
        autopilot_warnings=sum(severity <= WARNING for severity, _ in log.texts[log.texts_before_arm :]),
        arm_refusals=log.arm_refusals,
        hold_s=end - start,
        flight_wall_time_s=time.monotonic() - started,
    )


PX4_OUTPUT_RANGE = (1000.0, 2000.0)  # [µs] PX4 SITL's SERVO_OUTPUT_RAW for a rotor at 0 and 1


def ardupilot_arm_in_guided(client: OffboardClient, log: FlightLog) -> None:
    """ArduCopter: GUIDED, then arm (retried until its EKF uses GPS; the refusals into ``log``)."""
    from links.mavlink import ardupilot

    client.set_mode(ardupilot.GUIDED)
    arm_until_accepted(client, log, 90.0)


def ardupilot_climb(client: OffboardClient) -> None:
    """ArduCopter, armed in GUIDED: take off to :data:`HOVER_ALTITUDE` above home (NAV_TAKEOFF's param 7)."""
    client.takeoff(HOVER_ALTITUDE)
    wait_for(client, lambda: current_position(client)[2] > HOVER_ALTITUDE - 0.1, 30.0, "take-off")


def fly_hover(autopilot: str, scene: str, report: ScenarioReport) -> None:
    """Arm, take off to :data:`HOVER_ALTITUDE`, hold :data:`HOLD` s on a position setpoint, land, disarm."""
    from links.mavlink import ardupilot, px4
    from links.mavlink.offboard import SetpointStream

    started = time.monotonic()
    sitl = px4_sitl if autopilot == "px4" else ardupilot_sitl
    with sitl(scene) as address:
        client, log = recording_client(address)
        try:
            client.connect(timeout=60.0)
            request_streams(client)
            wait_for(
                client,
                lambda: pre_arm_ok(client) and "LOCAL_POSITION_NED" in client.latest and "ATTITUDE" in client.latest,
                120.0,
                "pre-arm checks and a position estimate",
            )
            with SetpointStream(SETPOINT_RATE) as stream:
                if autopilot == "px4":  # OFFBOARD takes off on the setpoint; it must stream before the switch
                    reference, yaw_reference = hover_reference(client)
                    stream.set(client.send_position_target, reference, yaw_reference)
                    hold_for(client, 1.0)
                    client.set_mode(px4.MainMode.OFFBOARD)
                    arm_until_accepted(client, log, 30.0)
                else:  # GUIDED: the reference once armed (the EKF's position jumps when it starts using GPS)
                    ardupilot_arm_in_guided(client, log)
                    reference, yaw_reference = hover_reference(client)
                    ardupilot_climb(client)
                    stream.set(client.send_position_target, reference, yaw_reference)
                wait_for(client, lambda: abs(current_position(client)[2] - HOVER_ALTITUDE) < 0.05, 30.0, "the hover altitude")
                hold_for(client, SETTLE)
                start = time.monotonic()
                hold_for(client, HOLD)
                end = time.monotonic()
                stream.set(None)
                if autopilot == "px4":
                    client.land()
                else:
                    client.set_mode(ardupilot.LAND)
            wait_for(client, lambda: not client.telemetry.armed, 60.0, "landing and disarm")
        finally:
            client.close()
    output_range = PX4_OUTPUT_RANGE if autopilot == "px4" else ardupilot_motor_range()
    report.judge(hover_figures(log, reference, yaw_reference, start, end, output_range, started), HOVER_TARGETS)
    report.notes += [f"STATUSTEXT {severity} before the accepted arm: {text}" for severity, text in log.texts[: log.texts_before_arm] if severity <= WARNING]
    report.notes += [f"STATUSTEXT {severity} in flight: {text}" for severity, text in log.texts[log.texts_before_arm :] if severity <= WARNING]
