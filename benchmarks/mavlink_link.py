"""MAVLink link benchmarks against the stand-in vehicle in its own process, UDP loopback.

    python benchmarks/mavlink_link.py [--rate 250] [--duration 10] [--blocks 5] [--stress 2] [--sched-fifo 50] [--loss-rate 500] [--loss-duration 60] [--stages N]

Round trip: the controller sends a BODY_WRENCH_SETPOINT (hover wrench); the vehicle, in lockstep,
applies it for one 2 ms step and sends the ODOMETRY and TOOL_WRENCH of the new instant; the
time from send to the arrival of both is one setpoint → actuation → telemetry round trip.
Setpoints are paced at ``--rate`` Hz of wall time.

Scheduling, A/B/C in one run: "ordinary" (both processes under SCHED_OTHER, the controller pacing as
``--pacing`` says; what the link ran under before ``interact vehicle --sched-fifo``), "fifo" (both
under SCHED_FIFO ``--sched-fifo``, one core each, the controller sleeping between setpoints: a
busy wait under SCHED_FIFO would hold its core against every other process; it busy-polls only for
the reply, under a millisecond, so that no wake-up from an idle core, hundreds of µs on a virtual
machine, enters the round trip twice) and "fifo_one_core" (:data:`ARMS`; both waits in select(), the
controller's core being the vehicle's). They alternate in ``--blocks`` blocks of ``--duration / --blocks`` s each, so a
change of the host's load between them falls on all; quiet first, then with ``--stress N`` CPU-bound background processes
(:func:`sims.tooling.processes.cpu_stress`). The load average is printed with each condition.

Loss: setpoints paced at ``--loss-rate`` Hz for ``--loss-duration`` s under the fifo scheduling
(quiet); every setpoint must produce its own new instant (a lost setpoint or a lost reply shows as
a setpoint without its instant). Prints medians and percentiles as JSON.

Stages (``--stages N``: N round trips first, before the rest): the same round trip with both ends in
this process and thread (a :class:`~sims.vehicle.stand_in.StandInVehicle` stepped by hand, the
client on loopback), paced at ``--rate``, each stage's CPU time (``thread_time``: time on a core,
not the waits for one, so a loaded host disturbs it little) and wall time: the client's pack and
send, the vehicle's receive and parse, its checks and rules (validate), its physics step and F/T
read-out (tick), its telemetry (the instant's views, pack, send), the client's receive and parse.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time

import numpy as np

from links.mavlink.endpoint import mavlink
from links.mavlink.offboard import OffboardClient
from links.realtime import request_wakeup_latency
from platforms.hexarotor import HexarotorModel
from sims.rigs.offboard import vehicle_process
from sims.tooling.ports import free_port
from sims.tooling.processes import cpu_stress
from sims.vehicle.stand_in import StandInVehicle

ARMS = ("ordinary", "fifo", "fifo_one_core")
"""The scheduling compared: SCHED_OTHER, one core each (before); SCHED_FIFO, one core each; SCHED_FIFO
with both on the vehicle's core, the controller one priority above the vehicle. In lockstep the two
alternate (one waits while the other computes), so one core serves both; no wake-up has to cross to
a core that went idle (hundreds of µs on a virtual machine), and the higher priority lets the
controller read its instant before the vehicle sends its slower streams."""


def _paced(client: OffboardClient, wrench: np.ndarray, rate: float, duration: float, spin: bool, reply_spin: bool = False) -> tuple[list[float], int, int]:
    """Send at ``rate`` Hz for ``duration`` s (``spin``: busy-wait for the reply and between setpoints; ``reply_spin``:
    for the reply only); returns round trips [s], setpoints sent, instants received."""
    round_trips, sent, received = [], 0, 0
    period = 1.0 / rate
    start = time.perf_counter()
    after = client.telemetry.time
    while (now := time.perf_counter()) - start < duration:
        client.send_body_wrench(wrench)
        sent += 1
        try:
            state = client.next_state(after=after, timeout=0.5, spin=spin or reply_spin)
        except TimeoutError:
            continue
        round_trips.append(time.perf_counter() - now)
        received += 1
        after = state.time
        next_send = start + sent * period
        idle = next_send - time.perf_counter() - (math.inf if spin else 0.5e-3)
        if idle > 0:
            time.sleep(idle)  # sleep most of the gap …
        while time.perf_counter() < next_send:
            pass  # … and spin the rest for an exact schedule
    return round_trips, sent, received


STAGES = ("client_send", "vehicle_receive", "vehicle_validate", "vehicle_tick", "vehicle_telemetry", "client_receive")
"""A lockstep round trip's stages, in order (see the module docstring)."""


def _stages(count: int, rate: float) -> dict[str, dict[str, float]]:
    """``count`` round trips with both ends here; each stage's CPU and wall time, p50 and p99 [µs]
    (the first tenth dropped as warm-up)."""
    port = free_port()
    vehicle = StandInVehicle(f"udpin:127.0.0.1:{port}", lockstep=True, scene="open")
    client = OffboardClient(f"udpout:127.0.0.1:{port}")
    try:
        client.send_body_wrench(np.zeros(6))  # the vehicle's first peer; its first setpoint starts the physics
        _vehicle_step(vehicle, client.telemetry.time)
        for message_id in (mavlink.MAVLINK_MSG_ID_ODOMETRY, mavlink.MAVLINK_MSG_ID_TOOL_WRENCH):
            vehicle.telemetry.set_interval(message_id, 2000)  # every tick, as a lockstep controller asks
        cpu, wall = np.zeros((count, len(STAGES))), np.zeros((count, len(STAGES)))
        wrench, period = np.zeros(6), 1.0 / rate
        for k in range(count):
            client.poll()  # the last instant's other messages: outside the round trip, as in a controller's idle time
            marks = [(time.thread_time_ns(), time.perf_counter_ns())]
            client.send_body_wrench(wrench)
            marks.append((time.thread_time_ns(), time.perf_counter_ns()))
            marks += _vehicle_step(vehicle, client.telemetry.time)
            client.next_state(after=client.telemetry.time, timeout=1.0)
            marks.append((time.thread_time_ns(), time.perf_counter_ns()))
            stamps = np.array(marks, dtype=float) / 1e3
            cpu[k], wall[k] = np.diff(stamps[:, 0]), np.diff(stamps[:, 1])
            time.sleep(max(0.0, period - (stamps[-1, 1] - stamps[0, 1]) * 1e-6))
    finally:
        client.close()
        vehicle.close()
    kept = slice(count // 10, None)
    result = {name: {"cpu_p50_us": float(np.percentile(cpu[kept, i], 50)), "cpu_p99_us": float(np.percentile(cpu[kept, i], 99)), "wall_p50_us": float(np.percentile(wall[kept, i], 50))} for i, name in enumerate(STAGES)}
    total_cpu, total_wall = cpu[kept].sum(axis=1), wall[kept].sum(axis=1)
    result["round_trip"] = {"cpu_p50_us": float(np.percentile(total_cpu, 50)), "cpu_p99_us": float(np.percentile(total_cpu, 99)), "wall_p50_us": float(np.percentile(total_wall, 50))}
    return result


def _vehicle_step(vehicle: StandInVehicle, after: float) -> list[tuple[int, int]]:
    """What :meth:`StandInVehicle.run` does with one setpoint, timed: (thread, wall) ns after its
    receive, its checks, its tick and its telemetry."""
    marks = []
    while True:
        message = vehicle.link.receive(1.0)
        if message is None:
            raise TimeoutError("no setpoint reached the vehicle")
        if message.get_type() == "BODY_WRENCH_SETPOINT":
            break
        vehicle.handle(message)  # a heartbeat: not part of the round trip's stages
    marks.append((time.thread_time_ns(), time.perf_counter_ns()))
    vehicle.handle(message)
    vehicle.release()
    marks.append((time.thread_time_ns(), time.perf_counter_ns()))
    vehicle.tick()
    marks.append((time.thread_time_ns(), time.perf_counter_ns()))
    vehicle.telemetry.send_due()
    marks.append((time.thread_time_ns(), time.perf_counter_ns()))
    vehicle.sample()
    return marks


def _threads(pid: int) -> list[int]:
    """The thread ids of process ``pid`` (0: this one)."""
    return sorted(int(tid) for tid in os.listdir(f"/proc/{pid or os.getpid()}/task"))


def _set_policy(pid: int, fifo_priority: int | None) -> None:
    """Put every thread of process ``pid`` (0: this one) under SCHED_FIFO at ``fifo_priority``, or
    back under SCHED_OTHER for None."""
    policy, priority = (os.SCHED_OTHER, 0) if fifo_priority is None else (os.SCHED_FIFO, fifo_priority)
    for tid in _threads(pid):
        os.sched_setscheduler(tid, policy, os.sched_param(priority))


def _policies(pid: int) -> list[str]:
    """Each thread's scheduling, e.g. ``"FIFO 50"``, ``"OTHER"``."""
    names = {os.SCHED_FIFO: "FIFO", os.SCHED_OTHER: "OTHER", os.SCHED_RR: "RR"}
    return [f"{names.get(os.sched_getscheduler(tid), '?')} {os.sched_getparam(tid).sched_priority}".replace("OTHER 0", "OTHER") for tid in _threads(pid)]


def _summary(trips: list[float]) -> dict[str, float]:
    """Percentiles of round trips [s], in µs."""
    trips_us = np.array(trips) * 1e6
    return {"n": len(trips), "p50_us": float(np.percentile(trips_us, 50)), "p99_us": float(np.percentile(trips_us, 99)), "p999_us": float(np.percentile(trips_us, 99.9)), "max_us": float(trips_us.max())}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rate", type=float, default=250.0)
    parser.add_argument("--duration", type=float, default=10.0, help="seconds of round trips per scheduling and condition")
    parser.add_argument("--blocks", type=int, default=5, choices=range(1, 101), metavar="N", help="alternate the schedulings in N blocks (1-100)")
    parser.add_argument("--stress", type=int, default=2, choices=range(33), metavar="N", help="then again with N (0-32; 0: quiet only) CPU-bound background processes")
    parser.add_argument("--sched-fifo", type=int, default=50, choices=range(1, 99), metavar="PRIORITY", help="the fifo arms' SCHED_FIFO priority (1-98; the one-core arm's controller takes one more)")
    parser.add_argument("--loss-rate", type=float, default=500.0)
    parser.add_argument("--loss-duration", type=float, default=60.0)
    parser.add_argument("--pin", action=argparse.BooleanOptionalAction, default=True, help="pin controller and vehicle to separate cores")
    parser.add_argument("--pacing", choices=("spin", "sleep"), default="spin", help="how the controller waits in the ordinary arm, between setpoints and for the reply (sleep lets the cores idle: slower wake-ups on a VM)")
    parser.add_argument("--stages", type=int, default=0, choices=range(100001), metavar="N", help="first time each stage of N round trips with both ends in this process (0-100000; 0: not)")
    parser.add_argument(
        "--wakeup-latency", type=int, default=None, metavar="US",
        help="hold Linux's PM QoS bound on the CPUs' wake-up from idle for the whole run (links.realtime.request_wakeup_latency; 0: idle CPUs poll); default: the host's idle states",
    )  # fmt: skip
    args = parser.parse_args()
    if args.wakeup_latency is not None:
        refusal = request_wakeup_latency(args.wakeup_latency)
        print(f"wake-up latency: {refusal or f'at most {args.wakeup_latency} µs, held for the run'}", flush=True)
    for name, value in (("--rate", args.rate), ("--duration", args.duration), ("--loss-rate", args.loss_rate), ("--loss-duration", args.loss_duration)):
        if not (math.isfinite(value) and value > 0):
            parser.error(f"{name} must be a finite number > 0, got {value}")
    model = HexarotorModel.load()
    stages = _stages(args.stages, args.rate) if args.stages else None
    if stages is not None:
        print("stages (CPU p50 / p99 µs): " + ", ".join(f"{name} {value['cpu_p50_us']:.0f} / {value['cpu_p99_us']:.0f}" for name, value in stages.items()))
    port = free_port()
    conditions = (0, args.stress) if args.stress else (0,)
    wall = len(conditions) * len(ARMS) * args.duration + args.loss_duration + 60.0
    results: dict = {"rate_hz": args.rate, "pinned": args.pin, "ordinary_pacing": args.pacing, "sched_fifo": args.sched_fifo}
    with vehicle_process(port, scene="open", lockstep=True, max_wall_time=wall) as process:
        cores = sorted(os.sched_getaffinity(0))
        separate = ({cores[0]}, {cores[1]}) if args.pin and len(cores) >= 2 else (set(cores), set(cores))  # one core each: no migrations between them
        placement = {"ordinary": separate, "fifo": separate, "fifo_one_core": ({cores[-1]}, {cores[-1]})}  # (controller, vehicle)
        priorities = {"ordinary": (None, None), "fifo": (args.sched_fifo, args.sched_fifo), "fifo_one_core": (args.sched_fifo + 1, args.sched_fifo)}
        results["arms"] = {arm: {"controller": {"cpus": sorted(placement[arm][0]), "sched_fifo": priorities[arm][0]}, "vehicle": {"cpus": sorted(placement[arm][1]), "sched_fifo": priorities[arm][1]}} for arm in ARMS}
        client = OffboardClient(f"udpout:127.0.0.1:{port}")
        try:
            client.connect(timeout=20.0)
            for message_id in (mavlink.MAVLINK_MSG_ID_ODOMETRY, mavlink.MAVLINK_MSG_ID_TOOL_WRENCH):
                client.set_message_interval(message_id, 0.002)
            client.next_state(after=-math.inf)
            wrench = np.zeros(6)  # disarmed: the vehicle stays on the ground; the link does the same work
            for stress in conditions:
                trips: dict[str, list[float]] = {arm: [] for arm in ARMS}
                with cpu_stress(stress):
                    load_before = os.getloadavg()[0]
                    for _ in range(args.blocks):
                        for arm in ARMS:
                            for pid, cpus, priority in zip((0, process.pid), placement[arm], priorities[arm]):
                                os.sched_setaffinity(pid, cpus)
                                _set_policy(pid, priority)
                            spin = arm == "ordinary" and args.pacing == "spin"
                            trips[arm] += _paced(client, wrench, args.rate, args.duration / args.blocks, spin, reply_spin=arm == "fifo")[0]
                    load_after = os.getloadavg()[0]
                condition = f"stress {stress}" if stress else "quiet"
                results[condition] = {"load_1min": [round(load_before, 2), round(load_after, 2)]} | {arm: _summary(trips[arm]) for arm in ARMS}
                print(f"{condition} (load {load_before:.2f} → {load_after:.2f}): " + ", ".join(f"{arm} p50 {results[condition][arm]['p50_us'] / 1e3:.2f} ms p99 {results[condition][arm]['p99_us'] / 1e3:.2f} ms" for arm in ARMS))
            for pid, cpus in zip((0, process.pid), placement["fifo"]):
                os.sched_setaffinity(pid, cpus)
                _set_policy(pid, args.sched_fifo)
            results["threads_under_fifo"] = {"vehicle": _policies(process.pid), "controller": _policies(0)}
            _, sent, received = _paced(client, wrench, args.loss_rate, args.loss_duration, False)
        finally:
            _set_policy(0, None)
            client.close()
    results["loss"] = {"rate_hz": args.loss_rate, "duration_s": args.loss_duration, "setpoints_sent": sent, "instants_received": received, "lost": sent - received}
    results["rotors"] = model.rotor_count
    if stages is not None:
        results["stages"] = stages
    print(json.dumps(results))


if __name__ == "__main__":
    main()
