"""``interact``: list, run and benchmark the scenarios (headless).

Exit codes: 0 passed, 1 a scenario failed, 2 usage error.
"""

from __future__ import annotations

import json
import sys

import click

from sims import scenarios as registry
from sims.progress import SILENT, Progress
from sims.recording import Recorder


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
@click.option("--duration", type=click.FloatRange(min=0.0, min_open=True), default=None, help="Simulated seconds (the scenario's own default if omitted).")
@click.option("--record", "record", type=click.Path(dir_okay=False), default=None, help="Write a rerun recording (.rrd) of the run.")
@click.option("--json", "as_json", is_flag=True, help="Print exactly one JSON object instead of the table.")
def run(name: str, duration: float | None, record: str | None, as_json: bool) -> None:
    """Run scenario NAME headless and report its metrics."""
    try:
        scenario = registry.get(name)
    except KeyError as error:
        raise click.UsageError(str(error.args[0])) from None
    if record is not None and not record.endswith(".rrd"):
        raise click.UsageError(f"--record expects a .rrd file, got {record!r}")
    progress = SILENT if as_json else Progress()
    report = scenario.run(registry.RunOptions(duration=duration, recorder=Recorder(record), progress=progress))
    if as_json:
        click.echo(json.dumps(report.to_json()))
    else:
        click.echo(report.render())
        if record:
            click.echo(f"recording: {record} (open with `rerun {record}`)")
    sys.exit(0 if report.passed else 1)


@main.command("demo")
def demo() -> None:
    """Run the default scenarios and print their tables."""
    reports = []
    for scenario in registry.all_scenarios().values():
        if scenario.in_demo:
            report = scenario.run(registry.RunOptions(progress=Progress()))
            reports.append(report)
            click.echo(report.render() + "\n")
    failed = [report.scenario for report in reports if not report.passed]
    click.echo(f"{len(reports) - len(failed)}/{len(reports)} scenarios passed" + (f"; failed: {', '.join(failed)}" if failed else ""))
    sys.exit(1 if failed else 0)


@main.command("vehicle")
@click.option("--mavlink", "address", default="udpin:127.0.0.1:14540", show_default=True, help="pymavlink connection string to serve on (loopback by default).")
@click.option("--lockstep", is_flag=True, help="Step the simulation once per received setpoint (deterministic, faster than real time).")
@click.option("--scene", type=click.Choice(["open", "wall"]), default="open", show_default=True, help="Open air, or a wall at x = 2 m facing the vehicle.")
@click.option("--signing-key", default=None, help="MAVLink 2 signing key as 64 hex digits: unsigned commands are then refused.")
@click.option("--max-wall-time", type=click.FloatRange(min=0.0, min_open=True), default=None, help="Stop after this many seconds of wall time.")
@click.option("--max-sim-time", type=click.FloatRange(min=0.0, min_open=True), default=None, help="Stop after this many simulated seconds.")
@click.option("--spin", is_flag=True, help="Poll the socket instead of sleeping (lowest latency, one core busy).")
def vehicle_command(address: str, lockstep: bool, scene: str, signing_key: str | None, max_wall_time: float | None, max_sim_time: float | None, spin: bool) -> None:
    """Serve the MuJoCo hexarotor as a PX4-like vehicle over MAVLink (see sims.mavlink_vehicle)."""
    import math

    from sims.mavlink_vehicle import StandInVehicle

    try:
        key = None if signing_key is None else bytes.fromhex(signing_key)
    except ValueError:
        raise click.UsageError("--signing-key must be hex digits") from None
    if key is not None and len(key) != 32:
        raise click.UsageError(f"--signing-key must be 32 bytes (64 hex digits), got {len(key)} bytes")
    vehicle = StandInVehicle(address, lockstep=lockstep, scene=scene, signing_key=key)
    click.echo(f"vehicle: MAV_TYPE_HEXAROTOR (PX4-like) on {address}, {'lockstep' if lockstep else 'real time'}, scene {scene}", err=True)
    try:
        vehicle.run(max_sim_time=max_sim_time or math.inf, max_wall_time=max_wall_time or math.inf, spin=spin)
    except KeyboardInterrupt:
        pass
    finally:
        vehicle.close()


def _serve(bridge, listening: str, max_wall_time: float | None) -> None:
    import math

    click.echo(listening, err=True)
    try:
        bridge.serve(max_wall_time=max_wall_time or math.inf)
    except KeyboardInterrupt:
        pass
    finally:
        bridge.close()


_SCENE = click.option("--scene", type=click.Choice(["open", "wall"]), default="open", show_default=True, help="Open air, or a wall at x = 2 m.")
_MAX_WALL_TIME = click.option("--max-wall-time", type=click.FloatRange(min=0.0, min_open=True), default=None, help="Stop after this many seconds of wall time.")


@main.command("px4-bridge")
@click.option("--port", type=click.IntRange(1, 65535), default=4560, show_default=True, help="TCP port PX4 connects to (4560 + instance).")
@_SCENE
@_MAX_WALL_TIME
def px4_bridge_command(port: int, scene: str, max_wall_time: float | None) -> None:
    """Physics for real PX4 SITL (simulator_mavlink): start this first, then PX4 (see sims.px4_bridge)."""
    from sims.px4_bridge import Px4Bridge

    _serve(Px4Bridge(port, scene=scene), f"px4-bridge: listening on tcp 127.0.0.1:{port}; start PX4 with the airframe from `interact sitl-files`", max_wall_time)


@main.command("ardupilot-bridge")
@click.option("--port", type=click.IntRange(1, 65535), default=9002, show_default=True, help="UDP port ArduPilot's JSON backend sends to.")
@_SCENE
@_MAX_WALL_TIME
def ardupilot_bridge_command(port: int, scene: str, max_wall_time: float | None) -> None:
    """Physics for real ArduPilot SITL (the JSON backend, see sims.ardupilot_bridge)."""
    from sims.ardupilot_bridge import ArduPilotBridge

    _serve(ArduPilotBridge(port, scene=scene), f"ardupilot-bridge: listening on udp 127.0.0.1:{port}", max_wall_time)


@main.command("sitl-files")
@click.option("--out", "out", type=click.Path(file_okay=False), default="sitl", show_default=True, help="Directory to write px4/ and ardupilot/ into.")
def sitl_files_command(out: str) -> None:
    """Write the PX4 airframe and the ArduPilot defaults + Lua mixer for the MuJoCo hexarotor."""
    from pathlib import Path

    from sims import sitl_files

    for path in sitl_files.write(Path(out)):
        click.echo(str(path))


@main.command("bench")
@click.option("--json", "as_json", is_flag=True, help='Print one object {"benchmarks": {NAME: {"median_us", "p99_us", "n"}}}.')
@click.option("-n", "--calls", type=click.IntRange(min=100), default=20000, show_default=True, help="Timed calls per benchmark.")
@click.argument("names", nargs=-1)
def bench(as_json: bool, calls: int, names: tuple[str, ...]) -> None:
    """Run the benchmarks (all, or NAMES) and print median and p99 per call."""
    from sims.benchmarks import BENCHMARKS, run_benchmarks

    unknown = [name for name in names if name not in BENCHMARKS]
    if unknown:
        raise click.UsageError(f"unknown benchmark(s) {', '.join(unknown)}; known: {', '.join(BENCHMARKS)}")
    results = run_benchmarks(calls, list(names) or None)
    if as_json:
        click.echo(json.dumps({"benchmarks": {name: vars(result) for name, result in results.items()}}))
        return
    width = max(len(name) for name in results)
    click.echo(f"{'benchmark':<{width}}  {'median_us':>10}  {'p99_us':>10}  {'n':>7}")
    for name, result in results.items():
        click.echo(f"{name:<{width}}  {result.median_us:>10.2f}  {result.p99_us:>10.2f}  {result.n:>7}")


if __name__ == "__main__":
    main()
