"""``interact``: list, run and benchmark the scenarios (headless), or watch one in MuJoCo's viewer (``view``).

Exit codes: 0 passed, 1 a scenario failed, 2 usage error.
"""

from __future__ import annotations

import json
import signal
import sys
from pathlib import Path

import click

from sims import scenarios as registry
from sims.tooling.arguments import CpuList, FiniteFloat, MavlinkAddress, OutputFile, RerunTarget, RerunViewerAddress, ZenohLocator
from sims.tooling.plots import series_figure
from sims.tooling.progress import SILENT, Progress
from sims.tooling.recording import DEFAULT_VIEWER_URL, LiveViewer, Recorder, display_missing


def _end_on_sigterm() -> None:
    """Let SIGTERM (``kill``, systemd's stop) end a long-running command as Ctrl-C does, through its ``except
    KeyboardInterrupt`` and ``finally`` (trace saved, link closed, its liveliness token gone at once), whatever
    it inherited for SIGINT (a job started in the background by a script ignores SIGINT)."""
    signal.signal(signal.SIGTERM, signal.default_int_handler)


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
def main() -> None:
    """Interaction control (impedance, admittance, force, hybrid) on MuJoCo and reference plants."""


@main.command("scenarios")
def list_scenarios() -> None:
    """List the scenarios, one line each ("*" marks the ones `interact demo` runs)."""
    scenarios = registry.all_scenarios()
    width = max(len(name) for name in scenarios)
    for name, scenario in scenarios.items():
        click.echo(f"{'*' if scenario.in_demo else ' '} {name:<{width}}  {scenario.description}")


@main.command("run")
@click.argument("name")
@click.option("--duration", type=FiniteFloat(min=0.0, min_open=True), default=None, help="Simulated seconds (the scenario's own default if omitted).")
@click.option("--record", "record", type=OutputFile(".rrd"), default=None, help="Write a rerun recording (.rrd) of the run (its folder must exist).")
@click.option("--plot", "plot", type=OutputFile(".png"), default=None, help="Write the scenario's figure (.png): its own, or its recorded series against time (its folder must exist).")
@click.option("--spawn", is_flag=True, help="Start a rerun viewer and stream the run's scene and series to it as it goes (needs a display).")
@click.option(
    "--connect", "connect", type=RerunViewerAddress(), is_flag=False, flag_value=DEFAULT_VIEWER_URL, default=None,
    help=f"Stream the run to a running rerun viewer: PORT, HOST:PORT or rerun+http://HOST:PORT/proxy (alone: {DEFAULT_VIEWER_URL}).",
)
@click.option("--json", "as_json", is_flag=True, help="Print exactly one JSON object instead of the table.")
def run(name: str, duration: float | None, record: str | None, plot: str | None, spawn: bool, connect: str | None, as_json: bool) -> None:
    """Run scenario NAME headless and report its metrics."""
    viewer = _live_viewer(spawn, connect)
    try:
        scenario = registry.get(name)
    except KeyError as error:
        raise click.UsageError(str(error.args[0])) from None
    progress = SILENT if as_json else Progress()
    recorder = Recorder(record, collect=plot is not None, viewer=viewer)
    options = registry.RunOptions(duration=duration, recorder=recorder, progress=progress, plot=Path(plot) if plot else None)
    report, figure = _run_with_figure(scenario, options)
    if as_json:
        click.echo(json.dumps(report.to_json()))
    else:
        click.echo(report.render())
        if record:
            click.echo(f"recording: {record} (open with `rerun {record}`)")
        if viewer:
            click.echo(f"streamed to the rerun viewer at {viewer.url}")
        if plot:
            click.echo(f"figure: {figure}" if figure else f"figure: none ({name} recorded no series)")
    if recorder.live_error:
        click.echo(f"interact run: the stream to the rerun viewer ended early: {recorder.live_error}", err=True)
    sys.exit(0 if report.passed else 1)


def _live_viewer(spawn: bool, url: str | None) -> LiveViewer | None:
    """The viewer ``--spawn`` / ``--connect`` name, checked before the run: a missing display or a
    viewer not listening is one line on stderr and exit 2."""
    if spawn and url:
        _refuse("--spawn and --connect exclude each other (--spawn starts its own viewer)")
    if spawn:
        missing = display_missing()
        if missing:
            _refuse(f"--spawn needs a display to open rerun's viewer: {missing}; use --connect ADDR to stream to a viewer elsewhere, or --record FILE.rrd")
        return LiveViewer(spawn=True)
    if url is None:
        return None
    viewer = LiveViewer(url)
    if not viewer.listening():
        _refuse(f"no rerun viewer listens at {url} (start one with `rerun`, or `rerun --serve-grpc` to relay)")
    return viewer


def _refuse(reason: str) -> None:
    click.echo(f"interact: {reason}", err=True)
    sys.exit(2)


def _run_with_figure(scenario: registry.Scenario, options: registry.RunOptions):
    """Run ``scenario``; with ``options.plot``, its figure is the one it drew during this run, or else
    the figure of the scalar series it recorded. Returns the report and the figure's path (None: none)."""
    def stamp() -> int | None:
        return options.plot.stat().st_mtime_ns if options.plot is not None and options.plot.exists() else None

    before = stamp()
    report = scenario.run(options)
    if options.plot is None:
        return report, None
    if stamp() not in (None, before):
        return report, options.plot
    return report, series_figure(options.plot, options.recorder.series(), title=f"{scenario.name}: recorded series")


@main.command("demo")
@click.option("--plots", "plots", type=click.Path(file_okay=False, exists=True), default=None, help="Write each scenario's figure into this folder as NAME.png.")
def demo(plots: str | None) -> None:
    """Run the default scenarios and print their tables."""
    reports = []
    for scenario in registry.all_scenarios().values():
        if scenario.in_demo:
            plot = Path(plots) / f"{scenario.name}.png" if plots else None
            report, figure = _run_with_figure(scenario, registry.RunOptions(recorder=Recorder(None, collect=plot is not None), progress=Progress(), plot=plot))
            reports.append(report)
            click.echo(report.render() + (f"\nfigure: {figure}" if figure else "") + "\n")
    failed = [report.scenario for report in reports if not report.passed]
    click.echo(f"{len(reports) - len(failed)}/{len(reports)} scenarios passed" + (f"; failed: {', '.join(failed)}" if failed else ""))
    sys.exit(1 if failed else 0)


@main.command("view")
@click.argument("name")
@click.option("--seconds", type=FiniteFloat(min=0.0, min_open=True), default=None, help="Close the viewer after this many seconds of wall time (default: when its window is closed).")
def view_command(name: str, seconds: float | None) -> None:
    """Open scenario NAME in MuJoCo's viewer, its controller in real time: push the tool or probe with the mouse (see sims.viewer)."""
    import math

    from sims import viewer

    if name not in viewer.VIEWS:
        raise click.UsageError(f"interact view shows {', '.join(viewer.VIEWS)}; got {name!r}")
    problem = viewer.display_problem()
    if problem is not None:
        click.echo(f"interact view: no display to open a window on ({problem}); run it on a desktop, or under xvfb-run", err=True)
        sys.exit(2)
    loop = viewer.run_viewer(viewer.VIEWS[name](), seconds=seconds or math.inf, echo=click.echo)
    click.echo(viewer.summary(loop))


_FT_SENSOR = click.option(
    "--ft-sensor", type=click.Choice(["realistic", "ideal"]), default="realistic", show_default=True,
    help="The F/T wrench served: a Mini45-like sensor through the interaction.ft pipeline, tared at the start, or MuJoCo's ideal reading.",
)  # fmt: skip


def _sched_fifo_option(what: str, *, default: int | None, default_note: str = ""):
    """``--sched-fifo PRIORITY``: ``what`` runs under SCHED_FIFO (0: ordinary scheduling)."""
    return click.option(
        "--sched-fifo",
        type=click.IntRange(0, 99),
        default=default,
        show_default=default is not None,
        envvar="INTERACT_SCHED_FIFO",
        help=f"Run {what} under SCHED_FIFO at this priority where the host permits it (Linux, CAP_SYS_NICE; else a warning and ordinary scheduling); 0: ordinary scheduling{default_note}; also read from $INTERACT_SCHED_FIFO.",
    )


DEFAULT_FIFO_PRIORITY = 50
"""The SCHED_FIFO priority the loops of ``interact vehicle`` and the Zenoh commands take by default where the host permits it."""

_CPUS_OPTION = click.option("--cpus", type=CpuList(), default=None, help="Pin the process to these CPUs (comma-separated, e.g. 1 or 0,1).")
_WAKEUP_LATENCY_OPTION = click.option(
    "--wakeup-latency",
    type=click.IntRange(0, 2_000_000_000),
    default=None,
    help="While this runs, ask Linux (PM QoS, /dev/cpu_dma_latency) that no CPU take longer than this many µs to wake from idle; 0: idle CPUs poll, never halt"
    " (faster wake-ups on an idle host, cores that look busy). Default: the host's idle states.",
)


def _schedule(sched_fifo: int, cpus: frozenset[int] | None, wakeup_latency: int | None = None) -> str:
    """Apply ``--sched-fifo``, ``--cpus`` (:func:`links.realtime.apply_scheduling`) and ``--wakeup-latency``
    (:func:`links.realtime.request_wakeup_latency`) to this process, one warning line for each request the host
    refuses; returns the scheduling in effect, in words."""
    from links.realtime import apply_scheduling, current_scheduling, request_wakeup_latency

    scheduling = apply_scheduling(sched_fifo or None, cpus) if sched_fifo or cpus is not None else current_scheduling()
    refusals = list(scheduling.refused)
    if wakeup_latency is not None and (refusal := request_wakeup_latency(wakeup_latency)) is not None:
        refusals.append(refusal)
    for refusal in refusals:
        click.echo(f"warning: {refusal}", err=True)
    policy = "ordinary scheduling" if scheduling.fifo_priority is None else f"SCHED_FIFO {scheduling.fifo_priority}"
    return f"{policy} on CPUs {','.join(map(str, sorted(scheduling.cpus)))}"


_RERUN = click.option(
    "--rerun", "rerun_targets", multiple=True, type=RerunTarget(),
    help="Draw the 3-D scene at 50 Hz into FILE.rrd (written as it goes) and/or stream it to a rerun viewer at PORT, HOST:PORT or rerun+http://HOST:PORT/proxy (repeatable: one of each).",
)


def _rerun_recorder(targets: tuple[str, ...], application_id: str) -> Recorder | None:
    """The recorder ``--rerun`` asks for (None: no --rerun): at most one file and one viewer, the viewer listening now."""
    files = [target for target in targets if target.endswith(".rrd")]
    urls = [target for target in targets if not target.endswith(".rrd")]
    if len(files) > 1 or len(urls) > 1:
        _refuse(f"--rerun takes at most one .rrd file and one viewer, got {', '.join(targets)}")
    if not targets:
        return None
    viewer = LiveViewer(urls[0]) if urls else None
    if viewer is not None and not viewer.listening():
        _refuse(f"no rerun viewer listens at {viewer.url} (start one with `rerun`, or `rerun --serve-grpc` to relay)")
    return Recorder(files[0] if files else None, application_id, viewer=viewer, incremental=True)


def _end_recording(recorder: Recorder | None) -> None:
    """Save what ``--rerun`` recorded and say where it went (and whether the viewer's stream ended early)."""
    if recorder is None:
        return
    recorder.save()
    where = [f"{recorder.path} (open with `rerun {recorder.path}`)"] if recorder.path else []
    where += [f"the viewer at {recorder.viewer.url}"] if recorder.viewer else []
    click.echo(f"rerun: the scene went to {' and '.join(where)}" + (f"; the stream ended early: {recorder.live_error}" if recorder.live_error else ""), err=True)


@main.command("vehicle")
@click.option("--mavlink", "address", type=MavlinkAddress(), default="udpin:127.0.0.1:14540", show_default=True, help="pymavlink connection string to serve on (loopback by default).")
@click.option("--lockstep", is_flag=True, help="Step the simulation once per received setpoint (deterministic, faster than real time).")
@click.option("--scene", type=click.Choice(["open", "wall"]), default="open", show_default=True, help="Open air, or a wall at x = 2 m facing the vehicle.")
@click.option("--signing-key", default=None, help="MAVLink 2 signing key as 64 hex digits: unsigned commands are then refused.")
@click.option("--max-wall-time", type=FiniteFloat(min=0.0, min_open=True), default=None, help="Stop after this many seconds of wall time.")
@click.option("--max-sim-time", type=FiniteFloat(min=0.0, min_open=True), default=None, help="Stop after this many simulated seconds.")
@click.option("--spin", is_flag=True, help="Poll the socket instead of sleeping (lowest latency, one core busy).")
@click.option("--max-peers", type=click.IntRange(min=1), default=None, help="udpin: serve at most this many peers at once (1: the first only; default 4); others are dropped and counted.")
@click.option("--peer-timeout", type=FiniteFloat(min=0.0, min_open=True), default=None, help="udpin: forget a peer silent this many seconds (default 10).")
@_FT_SENSOR
@_sched_fifo_option("the vehicle's loop", default=None, default_note=f"; default {DEFAULT_FIFO_PRIORITY}, 0 with --spin (a busy poll under SCHED_FIFO would hold its core against every other process)")
@_CPUS_OPTION
@_WAKEUP_LATENCY_OPTION
@_RERUN
def vehicle_command(
    address: str, lockstep: bool, scene: str, signing_key: str | None, max_wall_time: float | None, max_sim_time: float | None, spin: bool, max_peers: int | None,
    peer_timeout: float | None, ft_sensor: str, sched_fifo: int | None, cpus: frozenset[int] | None, wakeup_latency: int | None, rerun_targets,
) -> None:  # fmt: skip
    """Serve the MuJoCo hexarotor as a PX4-like vehicle over MAVLink (see sims.vehicle.stand_in)."""
    import math

    from links.mavlink.endpoint import DEFAULT_PEERS, PeerPolicy
    from sims.vehicle.stand_in import StandInVehicle

    try:
        key = None if signing_key is None else bytes.fromhex(signing_key)
    except ValueError:
        raise click.UsageError("--signing-key must be hex digits") from None
    if key is not None and len(key) != 32:
        raise click.UsageError(f"--signing-key must be 32 bytes (64 hex digits), got {len(key)} bytes")
    if spin and sched_fifo:
        raise click.UsageError("--spin busy-polls: under SCHED_FIFO it would hold its core against every other process; use --sched-fifo 0 with it")
    scheduling = _schedule((0 if spin else DEFAULT_FIFO_PRIORITY) if sched_fifo is None else sched_fifo, cpus, wakeup_latency)
    recorder = _rerun_recorder(rerun_targets, "interact-vehicle")
    vehicle = StandInVehicle(address, lockstep=lockstep, scene=scene, signing_key=key, peers=PeerPolicy(max_peers or DEFAULT_PEERS.max_peers, peer_timeout or DEFAULT_PEERS.timeout), ft_sensor=ft_sensor, recorder=recorder)
    click.echo(f"vehicle: MAV_TYPE_HEXAROTOR (PX4-like) on {address}, {'lockstep' if lockstep else 'real time'}, scene {scene}, {ft_sensor} F/T sensor, {scheduling}", err=True)
    _end_on_sigterm()
    try:
        vehicle.run(max_sim_time=max_sim_time or math.inf, max_wall_time=max_wall_time or math.inf, spin=spin)
    except KeyboardInterrupt:
        pass
    finally:
        vehicle.close()
        _end_recording(recorder)


def _serve(bridge, listening: str, max_wall_time: float | None) -> None:
    import math

    click.echo(listening, err=True)
    _end_on_sigterm()
    try:
        bridge.serve(max_wall_time=max_wall_time or math.inf)
    except KeyboardInterrupt:
        pass
    finally:
        bridge.close()


_SCENE = click.option("--scene", type=click.Choice(["open", "wall"]), default="open", show_default=True, help="Open air, or a wall at x = 2 m.")
_MAX_WALL_TIME = click.option("--max-wall-time", type=FiniteFloat(min=0.0, min_open=True), default=None, help="Stop after this many seconds of wall time.")
_DELAY_TICKS = click.option(
    "--delay-ticks",
    type=click.IntRange(1, 1000),
    default=1,
    show_default=True,
    help="Actuation delay d [periods]: the command answering state k is applied over period k + d (1: the timing contract; more adds a known delay).",
)
_OWNER_GRACE = click.option(
    "--owner-grace", type=FiniteFloat(min=0.0), default=1.0, show_default=True, help="A silent controller whose token lives keeps the plant this long past its deadline [s]."
)


_FT_LINK = click.option("--ft-link", type=click.IntRange(1, 65535), default=None, help="Send the probe's F/T (TOOL_WRENCH) to this UDP port on 127.0.0.1.")


@main.command("px4-bridge")
@click.option("--port", type=click.IntRange(1, 65535), default=4560, show_default=True, help="TCP port PX4 connects to (4560 + instance).")
@_SCENE
@_FT_LINK
@_MAX_WALL_TIME
def px4_bridge_command(port: int, scene: str, ft_link: int | None, max_wall_time: float | None) -> None:
    """Physics for real PX4 SITL (simulator_mavlink): start this first, then PX4 (see sims.bridges.px4)."""
    from sims.bridges.px4 import Px4Bridge

    _serve(Px4Bridge(port, scene=scene, ft_link=f"udpout:127.0.0.1:{ft_link}" if ft_link else None), f"px4-bridge: listening on tcp 127.0.0.1:{port}; start PX4 with the airframe from `interact sitl-files`", max_wall_time)


@main.command("ardupilot-bridge")
@click.option("--port", type=click.IntRange(1, 65535), default=9002, show_default=True, help="UDP port ArduPilot's JSON backend sends to.")
@_SCENE
@_FT_LINK
@_MAX_WALL_TIME
def ardupilot_bridge_command(port: int, scene: str, ft_link: int | None, max_wall_time: float | None) -> None:
    """Physics for real ArduPilot SITL (the JSON backend, see sims.bridges.ardupilot)."""
    from sims.bridges.ardupilot import ArduPilotBridge

    _serve(ArduPilotBridge(port, scene=scene, ft_link=f"udpout:127.0.0.1:{ft_link}" if ft_link else None), f"ardupilot-bridge: listening on udp 127.0.0.1:{port}", max_wall_time)


@main.command("sitl-flight")
@click.argument("autopilot", type=click.Choice(["px4", "ardupilot"]))
@_SCENE
@click.option(
    "--task",
    type=click.Choice(["hover", "wall", "twist"]),
    default=None,
    help="hover: arm, take off to 2 m, hold 30 s, land. wall (--scene wall): touch with 5 N, hold 10 s, slide 0.3 m, retreat, land."
    " twist (px4, --scene open): turn to 60° of yaw, move 1.4 m out and back; the client's twist against the bridge's truth. Default: the scene's.",
)
@click.option("--trace", type=click.Path(dir_okay=False), default=None, help="The wall and twist tasks: save the controller's record here (numpy .npz).")
@click.option("--json", "as_json", is_flag=True, help="Print exactly one JSON object instead of the table.")
def sitl_flight_command(autopilot: str, scene: str, task: str | None, trace: str | None, as_json: bool) -> None:
    """Fly real PX4 / ArduPilot SITL (PX4_SITL_BUILD / ARDUPILOT_SITL_BIN) on its bridge and report (see sims.rigs.sitl_flight, sims.rigs.sitl_wall)."""
    from pathlib import Path

    from sims.rigs import sitl_flight
    from sims.tooling.report import ScenarioReport

    task = task or ("wall" if scene == "wall" else "hover")
    if task == "wall" and scene != "wall":
        raise click.UsageError(f"the wall task flies in the wall scene only (sitl-flight {autopilot} --scene wall)")
    if task == "twist" and (autopilot != "px4" or scene != "open"):
        raise click.UsageError("the twist task flies on PX4 in the open scene only (sitl-flight px4 --task twist): ArduPilot sends no ODOMETRY")
    try:
        {"px4": sitl_flight.px4_build, "ardupilot": sitl_flight.ardupilot_binary}[autopilot]()
    except sitl_flight.MissingBuild as error:
        raise click.UsageError(str(error)) from None
    if not sitl_flight.ARDUPILOT_DEFAULTS.is_file():  # an installed package away from a checkout: the files from the MJCF, once
        from sims.bridges import sitl_files

        sitl_files.write(sitl_flight.SITL_FILES)
    report = ScenarioReport(f"hex-{autopilot}-wall" if task == "wall" else f"sitl-{autopilot}-{task}")
    if task == "wall":
        from sims.rigs.ardupilot_wall import fly_ardupilot_wall
        from sims.rigs.px4_wall import fly_px4_wall

        {"px4": fly_px4_wall, "ardupilot": fly_ardupilot_wall}[autopilot](report, trace=Path(trace) if trace else None)
    elif task == "twist":
        from sims.rigs.sitl_twist import fly_px4_twist

        fly_px4_twist(report, trace=Path(trace) if trace else None)
    else:
        sitl_flight.fly_hover(autopilot, scene, report)
    click.echo(json.dumps(report.to_json()) if as_json else report.render())
    for note in report.notes if as_json else ():  # the autopilot's warnings, which the JSON contract has no field for
        click.echo(f"note: {note}", err=True)
    sys.exit(0 if report.passed else 1)


@main.command("sitl-files")
@click.option("--out", "out", type=click.Path(file_okay=False), default="sitl", show_default=True, help="Directory to write px4/ and ardupilot/ into.")
def sitl_files_command(out: str) -> None:
    """Write the PX4 airframe and the ArduPilot defaults + Lua mixer for the MuJoCo hexarotor."""
    from pathlib import Path

    from sims.bridges import sitl_files

    for path in sitl_files.write(Path(out)):
        click.echo(str(path))


def _zenoh_options(default_endpoint_role: str, default_robot: str = "arm"):
    """The options every Zenoh command shares; ``default_endpoint_role`` is listen or connect."""

    def decorate(command):
        for option in reversed(
            [
                click.option("--zenoh", "config_file", type=click.Path(dir_okay=False, exists=True), default=None, help="A Zenoh JSON5 configuration file (the options below apply on top)."),
                click.option("--mode", type=click.Choice(["peer", "client"]), default="peer", show_default=True, help="Zenoh mode (client: through a router)."),
                click.option("--listen", multiple=True, type=ZenohLocator(), help=f"Zenoh locator to listen on (repeatable; default for this command: {'tcp/127.0.0.1:7450' if default_endpoint_role == 'listen' else 'none'})."),
                click.option("--connect", multiple=True, type=ZenohLocator(), help=f"Zenoh locator to connect to (repeatable; default for this command: {'tcp/127.0.0.1:7450' if default_endpoint_role == 'connect' else 'none'})."),
                click.option("--user", default=None, help="Zenoh user/password authentication: user name."),
                click.option("--password", default=None, help="Zenoh user/password authentication: password."),
                click.option("--low-latency", is_flag=True, help="Zenoh's low-latency transport, QoS off (both sides must agree)."),
                _sched_fifo_option("the loop and the Zenoh session's threads", default=DEFAULT_FIFO_PRIORITY),
                _CPUS_OPTION,
                _WAKEUP_LATENCY_OPTION,
                click.option("--namespace", default="interaction", show_default=True, help="First chunk of every key expression."),
                click.option("--robot", default=default_robot, show_default=True, help="Robot name in the key expressions."),
            ]
        ):
            command = option(command)
        return command

    return decorate


def _link(default_endpoint_role: str, config_file, mode, listen, connect, user, password, low_latency, sched_fifo, cpus, wakeup_latency, namespace, robot):
    from interaction.errors import ConfigurationError
    from links.zenoh.endpoint import LinkEndpoint
    from links.zenoh.keys import RobotKeys
    from links.zenoh.session import SessionOptions

    if not (config_file or listen or connect):
        default = ("tcp/127.0.0.1:7450",)
        # The connecting side also listens on an ephemeral loopback port, so other local peers that
        # learn of it by gossip (a monitor querying its params) can reach it: peers do not route.
        listen, connect = (default, ()) if default_endpoint_role == "listen" else (("tcp/127.0.0.1:0",), default)
    options = SessionOptions(mode=mode, listen=tuple(listen), connect=tuple(connect), config_file=config_file, user=user, password=password, low_latency=low_latency)
    _schedule(sched_fifo, cpus, wakeup_latency)  # before the session: its threads inherit the policy
    try:
        return LinkEndpoint(options, RobotKeys(namespace, robot))
    except ConfigurationError as error:
        raise click.UsageError(str(error)) from None


@main.command("arm-server")
@_zenoh_options("listen")
@click.option("--rate", type=FiniteFloat(100.0, 2000.0), default=500.0, show_default=True, help="State/command rate [Hz].")
@click.option("--torque-deadline", type=FiniteFloat(min=0.0, min_open=True), default=0.020, show_default=True, help="Hold after this long without a valid torque command [s].")
@click.option("--servo-deadline", type=FiniteFloat(min=0.0, min_open=True), default=0.100, show_default=True, help="Hold after this long without a valid servo command [s].")
@click.option("--torque-rate-limit", type=FiniteFloat(min=0.0, min_open=True), default=None, help="Largest change of a commanded torque the drivers apply [N·m/s] (default: the controllers' 1000).")
@click.option("--servo-speed-limit", type=FiniteFloat(min=0.0, min_open=True), default=None, help="Refuse servo references faster than this on any joint [rad/s] (default: π).")
@click.option("--servo-accel-limit", type=FiniteFloat(min=0.0, min_open=True), default=None, help="Refuse servo references with a larger acceleration on any joint [rad/s²] (default: 1000).")
@click.option("--hand", type=click.Choice(["none", "guide", "push"]), default="none", show_default=True, help="A person's hand on the tool: none, arm-admittance's guiding profile, or a steady 15 N push along world y from 0.5 s.")
@click.option("--environment", type=click.Choice(["none", "spring"]), default="none", show_default=True, help="spring: a lossless 20 kN/m spring under the tool tip (the stiff press of sims.rigs.stiff_press).")
@click.option("--passivity", is_flag=True, help="Run the channel's passivity controller on torque commands (sims.rigs.stiff_press's α_max).")
@click.option("--wait-for-controller", type=FiniteFloat(min=0.0), default=0.0, help="Start the clock only when the first command arrives (up to this many seconds).")
@click.option("--duration", type=FiniteFloat(min=0.0, min_open=True), default=None, help="Stop after this many simulated seconds.")
@_MAX_WALL_TIME
@_OWNER_GRACE
@_DELAY_TICKS
@click.option("--ros2-domain", type=click.IntRange(0, 232), default=None, help="Mirror joint states, the F/T wrench and the tool pose and twist as ROS 2 CDR on rmw_zenoh's keys for this domain.")
@click.option("--trace", type=OutputFile(".npz"), default=None, help="Write time, tool position, hand force, torque and mode per tick to this .npz.")
@_FT_SENSOR
@_RERUN
def arm_server_command(
    rate, torque_deadline, servo_deadline, torque_rate_limit, servo_speed_limit, servo_accel_limit, hand, environment, passivity, wait_for_controller, duration, max_wall_time, owner_grace, delay_ticks, ros2_domain, trace, ft_sensor, rerun_targets, **link
) -> None:
    """Serve the MuJoCo arm (torque and servo interfaces, limits, deadline watchdog, one owner) over Zenoh (see sims.servers.arm_plant)."""
    import numpy as np

    from platforms.arm.model import HOME
    from sims.plants.arm import ArmSim, build_arm_model
    from sims.rigs.hands import hand_guide, hand_push
    from sims.rigs.stiff_press import channel_controller, press_spring
    from sims.rigs.wrist_ft import RealisticWristSim
    from sims.servers.arm_plant import ArmDeadlines, ArmLimits, ArmPlant

    recorder = _rerun_recorder(rerun_targets, "interact-arm-server")  # checked before the link opens
    endpoint = _link("listen", **link)
    sim = (RealisticWristSim if ft_sensor == "realistic" else ArmSim)(build_arm_model(None), HOME)
    if hand == "guide":
        sim.hand = hand_guide()
    elif hand == "push":
        sim.hand = hand_push(np.array((0.0, 15.0, 0.0)))
    if environment == "spring":
        sim.environment = press_spring(sim.tool_tip_pose())
    limits = _given(ArmLimits(), torque_rate=torque_rate_limit, servo_speed=servo_speed_limit, servo_accel=servo_accel_limit)
    channel = channel_controller(1.0 / rate) if passivity else None
    scene = _plant_scene(recorder, sim.model, "base", rate)
    _serve_plant(ArmPlant(sim, ArmDeadlines(torque_deadline, servo_deadline), limits, channel=channel), endpoint, rate, ros2_domain, duration, max_wall_time, wait_for_controller, trace, owner_grace, delay_ticks, scene)


def _given(limits, **values):
    """``limits`` with the values given on the command line (None: the default stays)."""
    import dataclasses

    return dataclasses.replace(limits, **{name: value for name, value in values.items() if value is not None})


def _plant_scene(recorder: Recorder | None, model, robot: str, rate: float):
    """The 3-D scene a plant server draws for ``--rerun`` (None: none), every n-th of its ticks at ``rate`` [Hz]."""
    from sims.plants.scene_recording import SceneRecording, decimation

    return SceneRecording.of(recorder, model, robot=robot, rate_hz=rate / decimation(rate))


def _serve_plant(plant, endpoint, rate, ros2_domain, duration, max_wall_time, wait_for_controller, trace, owner_grace, delay_ticks, scene) -> None:
    import math

    from sims.servers.plant_server import PlantServer

    server = PlantServer(plant, endpoint, rate_hz=rate, delay_ticks=delay_ticks, ros2_domain=ros2_domain, owner_grace=owner_grace, scene=scene)
    click.echo(f"{plant.platform}: {endpoint.keys.namespace}/{endpoint.keys.robot}/* at {rate:g} Hz, listening on {endpoint.options.listen or 'the config file'}", err=True)
    _end_on_sigterm()
    try:
        status = server.run(duration=duration or math.inf, max_wall_time=max_wall_time or math.inf, wait_for_controller=wait_for_controller)
        click.echo(json.dumps(status))
    except TimeoutError as error:
        raise click.ClickException(str(error)) from None
    except KeyboardInterrupt:
        pass
    finally:
        if trace:
            server.save_trace(trace)
        server.close()
        _end_recording(None if scene is None else scene.recorder)


@main.command("hex-server")
@_zenoh_options("listen", default_robot="hex")
@click.option("--wrench-deadline", type=FiniteFloat(min=0.0, min_open=True), default=0.020, show_default=True, help="Hold after this long without a valid body-wrench command [s].")
@click.option("--setpoint-deadline", type=FiniteFloat(min=0.0, min_open=True), default=0.100, show_default=True, help="Hold after this long without a valid setpoint command [s].")
@click.option("--geofence-radius", type=FiniteFloat(min=0.0, min_open=True), default=None, help="Refuse setpoints farther than this horizontally from the start [m] (GF_MAX_HOR_DIST; default 20).")
@click.option("--geofence-height", type=FiniteFloat(min=0.0, min_open=True), default=None, help="Refuse setpoints higher than this above the ground, or below it [m] (GF_MAX_VER_DIST; default 10).")
@click.option("--max-horizontal-speed", type=FiniteFloat(min=0.0, min_open=True), default=None, help="Refuse setpoints with a faster horizontal velocity [m/s] (MPC_XY_VEL_MAX; default 5).")
@click.option("--max-vertical-speed", type=FiniteFloat(min=0.0, min_open=True), default=None, help="Refuse setpoints with a faster vertical velocity [m/s] (MPC_Z_VEL_MAX_UP; default 2).")
@click.option("--max-accel", type=FiniteFloat(min=0.0, min_open=True), default=None, help="Refuse setpoints with a larger feed-forward acceleration [m/s²] (MPC_ACC_HOR_MAX; default 5).")
@click.option("--wait-for-controller", type=FiniteFloat(min=0.0), default=0.0, help="Start the clock only when the first command arrives (up to this many seconds).")
@click.option("--duration", type=FiniteFloat(min=0.0, min_open=True), default=None, help="Stop after this many simulated seconds.")
@_MAX_WALL_TIME
@_OWNER_GRACE
@_DELAY_TICKS
@click.option("--ros2-domain", type=click.IntRange(0, 232), default=None, help="Mirror the probe's wrench, pose and twist as ROS 2 CDR on rmw_zenoh's keys for this domain.")
@click.option("--trace", type=OutputFile(".npz"), default=None, help="Write time, body pose, probe force and mode per tick to this .npz.")
@_FT_SENSOR
@_RERUN
def hex_server_command(
    wrench_deadline, setpoint_deadline, geofence_radius, geofence_height, max_horizontal_speed, max_vertical_speed, max_accel, wait_for_controller, duration, max_wall_time, owner_grace, delay_ticks, ros2_domain, trace, ft_sensor, rerun_targets, **link
) -> None:
    """Serve the MuJoCo hexarotor in hover (body-wrench and setpoint commands, limits, deadline watchdog, one owner) over Zenoh at 500 Hz (see sims.servers.hex_plant)."""
    from sims.rigs.hexarotor import new_sim
    from sims.rigs.probe_ft import probe_sim
    from sims.rigs.tunings import HEX_PERIOD
    from sims.servers.hex_plant import HexDeadlines, HexLimits, HexPlant

    recorder = _rerun_recorder(rerun_targets, "interact-hex-server")  # checked before the link opens
    endpoint = _link("listen", **link)
    limits = _given(
        HexLimits(), geofence_radius=geofence_radius, geofence_height=geofence_height, horizontal_speed=max_horizontal_speed, vertical_speed=max_vertical_speed, accel=max_accel
    )
    plant = HexPlant(probe_sim() if ft_sensor == "realistic" else new_sim(), HexDeadlines(wrench_deadline, setpoint_deadline), limits)
    scene = _plant_scene(recorder, plant.sim.model, "airframe", 1.0 / HEX_PERIOD)
    _serve_plant(plant, endpoint, 1.0 / HEX_PERIOD, ros2_domain, duration, max_wall_time, wait_for_controller, trace, owner_grace, delay_ticks, scene)


@main.command("controller")
@_zenoh_options("connect")
@click.option(
    "--law",
    type=click.Choice(["admittance", "impedance", "press"]),
    required=True,
    help="admittance: the arm's servo interface (hand guiding); impedance: the arm's torque interface or the hexarotor's body wrench (hold pose); press: the arm's torque interface, 1 cm down into what is under the tool (sims.rigs.stiff_press).",
)
@click.option("--plant-timeout", type=FiniteFloat(min=0.0, min_open=True), default=10.0, show_default=True, help="Give up if no plant is present within this many seconds.")
@click.option("--when-refused", type=click.Choice(["wait", "exit"]), default="wait", show_default=True, help="When the plant obeys another controller: wait until it is free, then take over, or exit with status 3.")
@_MAX_WALL_TIME
@click.option("--trace", type=OutputFile(".npz"), default=None, help="Write per answered state its seq and when it arrived, was taken, computed and answered (CLOCK_MONOTONIC) to this .npz.")
def controller_command(law: str, plant_timeout: float, when_refused: str, max_wall_time: float | None, trace: str | None, **link) -> None:
    """Run an interaction controller for a remote arm or hexarotor over Zenoh (see links.zenoh.controller)."""
    import math

    from interaction.errors import ConfigurationError
    from links.zenoh.controller import RemoteController
    from sims.servers import remote_laws

    endpoint = _link("connect", **link)
    def refused(owner: str) -> None:
        then = "waiting until it is free" if when_refused == "wait" else "exiting"
        click.echo(f"controller: refused: the plant obeys controller stream {owner}; {then}", err=True)

    node = RemoteController(endpoint, remote_laws.LAWS[law], params={"law": law}, wait=when_refused == "wait", on_refused=refused)
    click.echo(f"controller: {law} for {endpoint.keys.namespace}/{endpoint.keys.robot}", err=True)
    _end_on_sigterm()
    try:
        summary = node.run(max_wall_time=max_wall_time or math.inf, plant_timeout=plant_timeout)
        if trace:
            node.save_timing(trace)
        click.echo(json.dumps(summary))
        click.echo(f"controller: ended: {summary['ended']}", err=True)
        if summary["refused"] and when_refused == "exit":
            raise SystemExit(3)
    except (ConnectionError, ConfigurationError) as error:
        raise click.ClickException(str(error)) from None
    except KeyboardInterrupt:
        pass
    finally:
        endpoint.close()


@main.command("host-stalls")
@click.option("--seconds", type=FiniteFloat(0.1, 86400.0), default=20.0, show_default=True, help="How long to probe.")
@click.option("--cpus", type=CpuList(), default=None, help="Probe these CPUs (default: all this process may use).")
@click.option("--json", "as_json", is_flag=True, help="Print links.host_stalls.HostStalls.summary() as one JSON object.")
def host_stalls_command(seconds: float, cpus, as_json: bool) -> None:
    """How often the host takes a CPU away (a pinned top-priority probe per CPU, links.host_stalls): run it on
    a controller's host before trusting a rate there. A loop at f Hz under a contract of d periods gets a late
    command from every stall longer than d/f less its round trip."""
    import math

    from links.host_stalls import LENGTHS, measure_host_stalls

    summary = measure_host_stalls(seconds, cpus).summary()
    if as_json:
        click.echo(json.dumps(summary))
        return
    if not summary["fifo"]:
        click.echo("SCHED_FIFO refused: the probes ran under ordinary scheduling, so other processes' load shows as stalls too", err=True)
    columns = [f"over_{1e3 * length:g}ms_per_s" for length in LENGTHS]
    click.echo(f"stalls per second over {seconds:g} s, each CPU")
    click.echo(f"{'cpu':>4}  " + "  ".join(f"{'> ' + format(1e3 * length, 'g') + ' ms':>9}" for length in LENGTHS) + f"  {'longest ms':>10}")
    for cpu, figures in summary["cpus"].items():
        click.echo(f"{cpu:>4}  " + "  ".join(f"{figures[column]:>9.2f}" for column in columns) + f"  {figures['longest_ms']:>10.2f}")
    shared = summary["shared_share"]
    click.echo(f"stalls over 1 ms that another CPU shared: {'none over 1 ms' if math.isnan(shared) else format(shared, '.0%')}")


@main.command("bench")
@click.option("--json", "as_json", is_flag=True, help='Print one object {"benchmarks": {NAME: {"median_us", "p99_us", "n"}}}.')
@click.option("-n", "--calls", type=click.IntRange(min=100), default=20000, show_default=True, help="Timed calls per benchmark.")
@click.argument("names", nargs=-1)
def bench(as_json: bool, calls: int, names: tuple[str, ...]) -> None:
    """Run the benchmarks (all, or NAMES) and print median and p99 per call; the controller ticks also
    as a multiple of baseline.osc_step (a plain-Python operational-space step) when it ran too."""
    from sims.benchmarks import BASELINE, BENCHMARKS, ratios_to_baseline, run_benchmarks

    unknown = [name for name in names if name not in BENCHMARKS]
    if unknown:
        raise click.UsageError(f"unknown benchmark(s) {', '.join(unknown)}; known: {', '.join(BENCHMARKS)}")
    results = run_benchmarks(calls, list(names) or None)
    ratios = ratios_to_baseline(results)
    if as_json:
        click.echo(json.dumps({"benchmarks": {name: vars(result) for name, result in results.items()}, "ratios_to_baseline": ratios}))
        return
    width = max(len(name) for name in results)
    click.echo(f"{'benchmark':<{width}}  {'median_us':>10}  {'p99_us':>10}  {'n':>7}  {'x ' + BASELINE if ratios else ''}")
    for name, result in results.items():
        ratio = f"{ratios[name]:.2f}" if name in ratios else ""
        click.echo(f"{name:<{width}}  {result.median_us:>10.2f}  {result.p99_us:>10.2f}  {result.n:>7}  {ratio}".rstrip())


if __name__ == "__main__":
    main()
