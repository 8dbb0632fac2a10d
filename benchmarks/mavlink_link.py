"""MAVLink link benchmarks against the stand-in vehicle in its own process, UDP loopback.

    python benchmarks/mavlink_link.py [--rate 250] [--duration 10] [--blocks 5] [--stress 2] [--sched-fifo 50] [--loss-rate 500] [--loss-duration 60]

Round trip: the controller sends a BODY_WRENCH_SETPOINT (hover wrench); the vehicle, in lockstep,
applies it for one 2 ms step and sends the ODOMETRY and TOOL_WRENCH of the new instant; the
time from send to the arrival of both is one setpoint → actuation → telemetry round trip.
Setpoints are paced at ``--rate`` Hz of wall time.

Scheduling, A/B in one run: "ordinary" (both processes under SCHED_OTHER, the controller pacing as
``--pacing`` says; what the link ran under before ``interact vehicle --sched-fifo``) against
"fifo" (both under SCHED_FIFO ``--sched-fifo``, the controller sleeping between setpoints: a
busy wait under SCHED_FIFO would hold its core against every other process). The two alternate
in ``--blocks`` blocks of ``--duration / --blocks`` s each, so a change of the host's load
between them falls on both; quiet first, then with ``--stress N`` CPU-bound background processes
(:func:`sims.tooling.processes.cpu_stress`). The load average is printed with each condition.

Loss: setpoints paced at ``--loss-rate`` Hz for ``--loss-duration`` s under the fifo scheduling
(quiet); every setpoint must produce its own new instant (a lost setpoint or a lost reply shows as
a setpoint without its instant). Prints medians and percentiles as JSON.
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
from platforms.hexarotor import HexarotorModel
from sims.rigs.offboard import vehicle_process
from sims.tooling.ports import free_port
from sims.tooling.processes import cpu_stress

ARMS = ("ordinary", "fifo")
"""The scheduling compared: SCHED_OTHER (before) and SCHED_FIFO (after)."""


def _paced(client: OffboardClient, wrench: np.ndarray, rate: float, duration: float, spin: bool) -> tuple[list[float], int, int]:
    """Send at ``rate`` Hz for ``duration`` s; returns round trips [s], setpoints sent, instants received."""
    round_trips, sent, received = [], 0, 0
    period = 1.0 / rate
    start = time.perf_counter()
    after = client.telemetry.time
    while (now := time.perf_counter()) - start < duration:
        client.send_body_wrench(wrench)
        sent += 1
        try:
            state = client.next_state(after=after, timeout=0.5, spin=spin)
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


def _set_policy(pid: int, fifo_priority: int | None) -> None:
    """Put process ``pid`` (0: this one; its main thread) under SCHED_FIFO at ``fifo_priority``, or
    back under SCHED_OTHER for None."""
    policy, priority = (os.SCHED_OTHER, 0) if fifo_priority is None else (os.SCHED_FIFO, fifo_priority)
    os.sched_setscheduler(pid, policy, os.sched_param(priority))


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
    parser.add_argument("--sched-fifo", type=int, default=50, choices=range(1, 100), metavar="PRIORITY", help="the fifo arm's SCHED_FIFO priority (1-99)")
    parser.add_argument("--loss-rate", type=float, default=500.0)
    parser.add_argument("--loss-duration", type=float, default=60.0)
    parser.add_argument("--pin", action=argparse.BooleanOptionalAction, default=True, help="pin controller and vehicle to separate cores")
    parser.add_argument("--pacing", choices=("spin", "sleep"), default="spin", help="how the controller waits in the ordinary arm, between setpoints and for the reply (sleep lets the cores idle: slower wake-ups on a VM)")
    args = parser.parse_args()
    for name, value in (("--rate", args.rate), ("--duration", args.duration), ("--loss-rate", args.loss_rate), ("--loss-duration", args.loss_duration)):
        if not (math.isfinite(value) and value > 0):
            parser.error(f"{name} must be a finite number > 0, got {value}")
    model = HexarotorModel.load()
    port = free_port()
    conditions = (0, args.stress) if args.stress else (0,)
    wall = len(conditions) * len(ARMS) * args.duration + args.loss_duration + 60.0
    results: dict = {"rate_hz": args.rate, "pinned": args.pin, "ordinary_pacing": args.pacing, "sched_fifo": args.sched_fifo}
    with vehicle_process(port, scene="open", lockstep=True, max_wall_time=wall) as process:
        if args.pin and len(os.sched_getaffinity(0)) >= 2:  # one core each: no migrations between them
            cores = sorted(os.sched_getaffinity(0))
            os.sched_setaffinity(0, {cores[0]})
            os.sched_setaffinity(process.pid, {cores[1]})
        client = OffboardClient(f"udpout:127.0.0.1:{port}")
        try:
            client.connect(timeout=20.0)
            for message_id in (mavlink.MAVLINK_MSG_ID_ODOMETRY, mavlink.MAVLINK_MSG_ID_TOOL_WRENCH):
                client.set_message_interval(message_id, 0.002)
            client.next_state(after=-math.inf)
            wrench = np.zeros(6)  # disarmed: the vehicle stays on the ground; the link does the same work
            fifo = {"ordinary": None, "fifo": args.sched_fifo}
            for stress in conditions:
                trips: dict[str, list[float]] = {arm: [] for arm in ARMS}
                with cpu_stress(stress):
                    load_before = os.getloadavg()[0]
                    for _ in range(args.blocks):
                        for arm in ARMS:
                            for pid in (0, process.pid):
                                _set_policy(pid, fifo[arm])
                            spin = arm == "ordinary" and args.pacing == "spin"
                            trips[arm] += _paced(client, wrench, args.rate, args.duration / args.blocks, spin)[0]
                    load_after = os.getloadavg()[0]
                condition = f"stress {stress}" if stress else "quiet"
                results[condition] = {"load_1min": [round(load_before, 2), round(load_after, 2)]} | {arm: _summary(trips[arm]) for arm in ARMS}
                print(f"{condition} (load {load_before:.2f} → {load_after:.2f}): " + ", ".join(f"{arm} p50 {results[condition][arm]['p50_us'] / 1e3:.2f} ms p99 {results[condition][arm]['p99_us'] / 1e3:.2f} ms" for arm in ARMS))
            for pid in (0, process.pid):
                _set_policy(pid, args.sched_fifo)
            _, sent, received = _paced(client, wrench, args.loss_rate, args.loss_duration, False)
        finally:
            _set_policy(0, None)
            client.close()
    results["loss"] = {"rate_hz": args.loss_rate, "duration_s": args.loss_duration, "setpoints_sent": sent, "instants_received": received, "lost": sent - received}
    results["rotors"] = model.rotor_count
    print(json.dumps(results))


if __name__ == "__main__":
    main()
