"""Zenoh link benchmarks: one-way latency between two processes, and closed-loop deadline misses.

One-way latency: a publisher process puts 100-byte payloads at 1 kHz; a subscriber process notes
when each arrives. Both read CLOCK_MONOTONIC, which is one clock for every process on a machine, so
arrival − departure is the one-way time itself, not half a round trip. Configurations: Zenoh peer
over TCP (the package's default), the same with Zenoh's low-latency transport, Zenoh over UDP
unicast, and a raw UDP socket as the floor.

Receive paths (``--receive-paths``): where a controller's control thread gets a state. 6-joint
JOINT_STATE messages (the wire format) at 500 Hz over Zenoh TCP to a subscriber process under
SCHED_FIFO 50 (ordinary scheduling where refused), stamped when the message is in the hands of
(a) Zenoh's callback thread (decoded there: the floor), (b) the control thread woken by the
package's ``Inbox`` (decoded on the callback thread, a condition variable's hand-off: what
``interact controller`` did before, and the plant does), (c) the control thread blocked in a ``queue.SimpleQueue``'s
``get(timeout)`` that the callback fills with the payload's bytes (decoded in the control thread),
(d) the control thread blocked in a bare FIFO handler channel's ``recv()`` (decoded in the control
thread: no Python on Zenoh's thread; ``recv()`` takes no timeout), (e) the package's
:class:`~links.zenoh.channel.WakeableChannel` (a ring channel and its watchdog: what ``interact
controller`` does). The five alternate in
blocks, so a busy host's load falls on each alike.

Closed loop: ``interact arm-server`` and ``interact controller --law impedance`` (torque
interface) for 10⁴ ticks; a late command is one not in by the tick it is due (the period after its
state, :mod:`sims.servers.plant_server`).
Each run's plant and controller traces say where every late command lost its time (the state's
trip, the hand-off to the control thread, the step, the command's trip; or the state went
unanswered, superseded by a newer one) and how long the garbage collector stopped either process;
:mod:`links.host_stalls` probes every CPU meanwhile, and a late command inside a stall of the host's
(a CPU that a top-priority thread doing nothing could not get for half a period) counts as the host's.
Then ``interact run arm-zenoh-admittance`` (500 Hz) and the same guidance over Zenoh at 1 kHz: the
tracking rmse over the in-process run's at the same rate, under the plant's timing contract. The
last table holds the issue's "Done when" figures, each against its target. With ``--stress N`` all run twice, quiet and with
N CPU-bound background processes (started and stopped here), so a busy host's cost is measured in one
run; with ``--ordinary`` each also runs under ordinary scheduling besides SCHED_FIFO 50 (the
children's ``--sched-fifo``, through ``$INTERACT_SCHED_FIFO``).

    python benchmarks/zenoh_link.py            # all
    python benchmarks/zenoh_link.py --skip-loop
    python benchmarks/zenoh_link.py --skip-one-way --stress 2 --ordinary
"""

from __future__ import annotations

import argparse
import json
import math
import os
import socket
import struct
import subprocess
import sys
import time

import numpy as np

from links.host_stalls import HostStalls, probing_host
from links.realtime import request_wakeup_latency
from sims.servers.arm_plant import ArmDeadlines

PAYLOAD = 100
STAMP = struct.Struct("<qI")


def _now() -> int:
    return time.clock_gettime_ns(time.CLOCK_MONOTONIC)


def _options(transport: str, port: int, role: str):
    from links.zenoh.session import SessionOptions

    if transport == "zenoh-unix":
        endpoint = (f"unixsock-stream//tmp/interaction-bench-{port}.sock",)
    else:
        endpoint = (f"{'udp' if transport == 'zenoh-udp' else 'tcp'}/127.0.0.1:{port}",)
    low_latency = transport in ("zenoh-lowlatency", "zenoh-unix")
    return SessionOptions(listen=endpoint, low_latency=low_latency) if role == "sub" else SessionOptions(connect=endpoint, low_latency=low_latency)


def subscriber(transport: str, port: int, count: int) -> None:
    """Child process: receive ``count`` messages, print the one-way latencies (µs) as JSON."""
    latencies: list[float] = []
    if transport == "udp":
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            sock.bind(("127.0.0.1", port))
            sock.settimeout(10.0)
            print("ready", flush=True)
            while len(latencies) < count:
                data = sock.recv(2048)
                latencies.append((_now() - STAMP.unpack_from(data)[0]) / 1e3)
    else:
        import zenoh

        session = _options(transport, port, "sub").open()
        done = []

        def on_sample(sample: zenoh.Sample) -> None:
            latencies.append((_now() - STAMP.unpack_from(sample.payload.to_bytes())[0]) / 1e3)
            if len(latencies) >= count:
                done.append(True)

        subscriber_ = session.declare_subscriber("bench/oneway", on_sample)
        print("ready", flush=True)
        end = time.monotonic() + 60
        while not done and time.monotonic() < end:
            time.sleep(0.05)
        subscriber_.undeclare()
        session.close()
    print(json.dumps(latencies[:count]), flush=True)


RECEIVE_PATHS = ("callback", "inbox", "queue", "channel", "wakeable")


def receive_subscriber(path: str, port: int, count: int) -> None:
    """Child process: ``count`` JOINT_STATE messages received by ``path``; their latencies (µs) as JSON."""
    import threading

    import zenoh

    from links.realtime import apply_scheduling
    from links.zenoh import wire
    from links.zenoh.endpoint import Inbox

    threading.Timer(60.0, os._exit, (3,)).start()  # a lost message must not leave recv() blocked for ever
    apply_scheduling(50)  # before the session: its threads inherit it
    session = _options("zenoh-tcp", port, "sub").open()
    latencies: list[float] = []

    def note(message) -> None:
        latencies.append(_now() / 1e3 - message.header.time * 1e6)

    if path == "callback":
        subscriber_ = session.declare_subscriber("bench/state", lambda sample: note(wire.decode(sample.payload.to_bytes())))
        print("ready", flush=True)
        while len(latencies) < count:
            time.sleep(0.05)
    elif path == "inbox":
        inbox = Inbox(frozenset((wire.Kind.JOINT_STATE,)), backlog=64, joints=6)
        subscriber_ = session.declare_subscriber("bench/state", inbox.on_sample)
        print("ready", flush=True)
        seen = 0
        while len(latencies) < count:
            seen, _ = inbox.wait(seen, time.perf_counter() + 1.0)
            for message in inbox.take():
                note(message)
    elif path == "queue":
        import queue

        payloads: queue.SimpleQueue[bytes] = queue.SimpleQueue()
        subscriber_ = session.declare_subscriber("bench/state", lambda sample: payloads.put(sample.payload.to_bytes()))
        print("ready", flush=True)
        while len(latencies) < count:
            try:
                note(wire.decode(payloads.get(timeout=0.1)))
            except queue.Empty:  # where a controller checks that its plant is alive
                continue
    elif path == "channel":
        subscriber_ = session.declare_subscriber("bench/state", zenoh.handlers.FifoChannel(64))
        print("ready", flush=True)
        while len(latencies) < count:
            note(wire.decode(subscriber_.recv().payload.to_bytes()))
    else:
        from links.zenoh.channel import WakeableChannel

        subscriber_ = WakeableChannel(session, "bench/state", frozenset((wire.Kind.JOINT_STATE,)), joints=6)
        print("ready", flush=True)
        while len(latencies) < count:
            for _, message in subscriber_.receive():
                note(message)
    subscriber_.undeclare()
    session.close()
    print(json.dumps(latencies[:count]), flush=True)
    os._exit(0)


def receive_path_block(path: str, count: int, rate: float = 500.0) -> np.ndarray:
    """One block: ``count`` states at ``rate`` to a child receiving by ``path``; the latencies [µs]."""
    import zenoh

    from links.zenoh import wire
    from sims.tooling.ports import free_port

    port = free_port(socket.SOCK_STREAM)
    child = subprocess.Popen([sys.executable, __file__, "--receive-child", path, str(port), str(count + 100)], stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline().strip() == "ready"
        session = _options("zenoh-tcp", port, "pub").open()
        publisher = session.declare_publisher("bench/state", congestion_control=zenoh.CongestionControl.BLOCK, express=True, priority=zenoh.Priority.REAL_TIME)
        time.sleep(1.0)
        zero = np.zeros(6)
        start = time.perf_counter()
        for k in range(count + 100):
            while time.perf_counter() < start + k / rate:
                time.sleep(max(0.0, start + k / rate - time.perf_counter() - 50e-6))
            publisher.put(wire.encode_joint_state(1, k, _now() / 1e9, wire.PlantMode.TORQUE, zero, zero, zero, zero))
        latencies = np.array(json.loads(child.stdout.readline()))[100:]  # the first 100: warm-up
        session.close()
    finally:
        child.kill()
        child.wait()
    return latencies


def receive_paths(count: int, blocks: int) -> dict[str, dict[str, float]]:
    """Each path's latencies over ``blocks`` alternating blocks of ``count`` states: p50, p99, and per 10⁴ over 1 ms."""
    latencies: dict[str, list[np.ndarray]] = {path: [] for path in RECEIVE_PATHS}
    for _ in range(blocks):
        for path in RECEIVE_PATHS:
            latencies[path].append(receive_path_block(path, count))
    summary = {}
    for path, parts in latencies.items():
        values = np.concatenate(parts)
        summary[path] = {"p50_us": float(np.median(values)), "p99_us": float(np.percentile(values, 99)), "over_1ms_per_1e4": 1e4 * float(np.mean(values > 1000.0)), "n": len(values)}
    return summary


def one_way(transport: str, count: int = 5000, rate: float = 1000.0) -> dict[str, float]:
    from sims.tooling.ports import free_port

    port = free_port(socket.SOCK_DGRAM if transport in ("udp", "zenoh-udp") else socket.SOCK_STREAM)
    child = subprocess.Popen([sys.executable, __file__, "--child", transport, str(port), str(count + 200)], stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline().strip() == "ready"
        if transport == "udp":
            sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            send = lambda data: sender.sendto(data, ("127.0.0.1", port))
        else:
            import zenoh

            session = _options(transport, port, "pub").open()
            publisher = session.declare_publisher("bench/oneway", congestion_control=zenoh.CongestionControl.BLOCK, express=True, priority=zenoh.Priority.REAL_TIME)
            send = publisher.put
            time.sleep(1.0)
        padding = bytes(PAYLOAD - STAMP.size)
        start = time.perf_counter()
        for k in range(count + 200):
            while time.perf_counter() < start + k / rate:
                time.sleep(max(0.0, start + k / rate - time.perf_counter() - 50e-6))
            send(STAMP.pack(_now(), k) + padding)
        latencies = np.array(json.loads(child.stdout.readline()))[200:]  # the first 200: warm-up
        if transport != "udp":
            session.close()
    finally:
        child.kill()
        child.wait()
    return {"p50_us": float(np.median(latencies)), "p99_us": float(np.percentile(latencies, 99)), "max_us": float(latencies.max()), "n": len(latencies)}


SEGMENTS = ("out", "hand_off", "compute", "back")
"""A round trip's parts: the state's trip (put on the plant → in the controller's inbox), Zenoh's
thread → the control thread, the step (taken → command put), the command's trip (put → in the
plant's inbox). Their sum must fit in the time from the state's tick to the next (one period)."""


HOST_STALL_SHARE = 0.5
"""A late command is the host's when a CPU was stalled (:mod:`links.host_stalls`) for at least this share of
the period between its state's tick and the tick it was due: longer than the slack a median round trip leaves."""


def late_anatomy(
    plant: dict, controller: dict, stalls: HostStalls | None = None, period: float = math.nan, deadline: float = ArmDeadlines.torque, delay_ticks: int = 1
) -> dict:
    """Where each late command's time went: per late tick, the segment of :data:`SEGMENTS` that
    overran its median the most, counted; each segment's p50 and p99 over all answered states
    [µs]; the controller's longest silence (between two commands put) [ms]; how many late commands
    coincided with a garbage collection in either process (one that overlapped the state's round
    trip); and each process's longest collection once serving [ms] (the controller's after its first
    answer: before it, its warm-up's). A late tick is one that applied a command not fresh, under the
    plant's contract of ``delay_ticks`` periods (tick k is due the answer to state k − d); waiting and
    hold ticks are not late. With the probes' ``stalls``: how many late commands had a CPU stalled for
    :data:`HOST_STALL_SHARE` of the contract's d periods in their window, from their state's tick to the tick
    they were due (``late_in_host_stall``), and how many holds began after a CPU was stalled for that share of
    the ``deadline`` before them (``holds_in_host_stall``, of ``holds``)."""
    ticks = len(plant["state_sent"])
    sent_at = np.asarray(plant["state_sent"])
    arrived_at = np.full(ticks, np.nan)
    for answers, arrival in zip(plant["command_answers"].astype(int), plant["command_arrived"], strict=True):
        if answers < ticks and np.isnan(arrived_at[answers]):
            arrived_at[answers] = arrival
    seq = controller["seq"].astype(int)
    keep = seq < ticks - delay_ticks  # states whose due tick the run reached
    seq = seq[keep]
    parts = {
        "out": controller["arrived"][keep] - sent_at[seq],
        "hand_off": controller["woke"][keep] - controller["arrived"][keep],
        "compute": controller["sent"][keep] - controller["woke"][keep],
        "back": arrived_at[seq] - controller["sent"][keep],
    }
    from links.zenoh.wire import PlantMode

    late_ticks = np.flatnonzero(~plant["fresh"].astype(bool) & ~np.isin(plant["mode"], (int(PlantMode.WAITING), int(PlantMode.HOLD))))
    late_states = set((late_ticks - delay_ticks).tolist())
    rows = np.flatnonzero(np.isin(seq, list(late_states)))
    medians = {name: float(np.nanmedian(values)) for name, values in parts.items()}
    blame = dict.fromkeys(SEGMENTS, 0)
    blame["unanswered"] = len(late_states) - len(rows)
    for row in rows:
        overrun = {name: np.nan_to_num(parts[name][row] - medians[name], nan=np.inf) for name in SEGMENTS}
        blame[max(overrun, key=overrun.get)] += 1
    serving = controller["sent"][0] if len(seq) else np.inf  # the controller's own collections before its first answer are its warm-up (the freeze's)
    pauses = {
        "plant": plant["gc_seconds"],
        "controller": controller["gc_seconds"][controller["gc_started"] > serving],
    }
    collections = [(start, start + seconds) for source in (plant, controller) for start, seconds in zip(source["gc_started"], source["gc_seconds"], strict=True) if start > serving]
    during_gc = sum(any(start < (arrived_at[seq[row]] if np.isfinite(arrived_at[seq[row]]) else np.inf) and end > sent_at[seq[row]] for start, end in collections) for row in rows)
    gaps = np.diff(controller["sent"]) * 1e3
    windows = [(sent_at[tick - delay_ticks], sent_at[tick]) for tick in late_ticks if delay_ticks <= tick < ticks]
    in_stall = None if stalls is None else sum(stalls.longest_in(*window) >= HOST_STALL_SHARE * delay_ticks * period for window in windows)
    held = plant["mode"] == int(PlantMode.HOLD)
    hold_starts = np.flatnonzero(held & ~np.r_[False, held[:-1]])
    holds_in_stall = None if stalls is None else sum(stalls.longest_in(sent_at[tick] - deadline, sent_at[tick]) >= HOST_STALL_SHARE * deadline for tick in hold_starts)
    return {
        "late_by_segment": blame,
        "late_in_host_stall": in_stall,
        "holds": len(hold_starts),
        "holds_in_host_stall": holds_in_stall,
        "late_during_gc": during_gc,
        "segments_us": {name: {"p50": 1e6 * medians[name], "p99": 1e6 * float(np.nanpercentile(values, 99))} for name, values in parts.items()},
        "controller_silence_ms_max": float(gaps.max()) if len(gaps) else None,
        "gc_ms_max": {side: 1e3 * float(max(seconds, default=0.0)) for side, seconds in pauses.items()},
    }


def closed_loop(rate: float, seconds: float, anatomy: bool = True, delay_ticks: int = 1) -> dict[str, float]:
    import tempfile

    from sims.tooling.ports import free_port
    from sims.tooling.processes import child_process, interact_command, last_json_line, read

    endpoint = f"tcp/127.0.0.1:{free_port(socket.SOCK_STREAM)}"
    with tempfile.TemporaryDirectory() as folder:
        traces = (f"{folder}/plant.npz", f"{folder}/controller.npz")
        server = interact_command("arm-server", "--listen", endpoint, "--rate", str(rate), "--delay-ticks", str(delay_ticks), "--duration", str(seconds), "--wait-for-controller", "30", "--max-wall-time", str(4 * seconds + 30), "--trace", traces[0])
        controller_command = interact_command("controller", "--connect", endpoint, "--law", "impedance", "--trace", traces[1])
        with probing_host(limit=4 * seconds + 120) as probed, child_process(server) as plant, child_process(controller_command) as controller:
            plant.wait(timeout=4 * seconds + 60)
            status = last_json_line(read(plant.out))
            controller.wait(timeout=30)
            summary = last_json_line(read(controller.out))
        stalls = probed[0]
        parts = late_anatomy(dict(np.load(traces[0])), dict(np.load(traces[1])), stalls, 1.0 / rate, delay_ticks=delay_ticks) if anatomy else {}
    ticks = status["tick"]
    return {
        "rate_hz": rate,
        "ticks": ticks,
        "late_per_1e4": 1e4 * status["late_commands"] / ticks,
        "held_per_1e4": 1e4 * status["held_ticks"] / ticks,
        "round_trip_ms_p50": status["round_trip_ms_p50"],
        "round_trip_ms_p99": status["round_trip_ms_p99"],
        "commands_lost": status["commands"]["lost"],
        "slips_per_1e4": 1e4 * status["slips"] / ticks,
        "sched_fifo": status["scheduling"]["sched_fifo"],
        "controller_compute_us_p50": summary["compute_us_p50"],
        "host_stalls_over_1ms_per_s": {cpu: round(figures["over_1ms_per_s"], 2) for cpu, figures in stalls.summary()["cpus"].items()},
        "host_probes_fifo": stalls.fifo,
        **parts,
    }


def admittance_ratios() -> dict[str, float]:
    """``interact run arm-zenoh-admittance``'s rmse ratios against the in-process runs, and its late ticks."""
    from sims.tooling.processes import interact_command

    result = subprocess.run(interact_command("run", "arm-zenoh-admittance", "--json"), capture_output=True, text=True, timeout=300, check=False)
    metrics = json.loads(result.stdout)["metrics"]
    names = ("rmse_ratio_vs_inprocess", "late_commands_per_1e4_ticks", "held_ticks", "commands_lost", "deviation_while_kept_m", "contract_kept_ticks", "plant_sched_fifo")
    return {name: metrics[name]["value"] for name in names}


def networked_admittance_ratio(rate: float, delay_ticks: int = 1, duration: float = 8.0, controller_stalls=None) -> dict[str, float]:
    """arm-admittance over Zenoh at ``rate`` under a contract of ``delay_ticks`` periods (the controller stopped as
    ``controller_stalls``, a :class:`~sims.tooling.processes.Stalls`, says), against the in-process run at the same
    rate under the same contract: the rmse ratio, late and held ticks, commands lost, the stalls and the longest."""
    from sims.rigs.hand_guiding import guide
    from sims.rigs.networked_guidance import networked_admittance, tracking_figures

    run = networked_admittance(duration, rate=rate, delay_ticks=delay_ticks, controller_stalls=controller_stalls)
    plant, stalls = run["plant"], run["controller_stalls"]
    in_process = guide(duration, period=1.0 / rate, delay_ticks=delay_ticks).figures()
    return {
        "rmse_ratio_vs_inprocess": tracking_figures(run["trace"]).tracking_rmse_m / in_process.tracking_rmse_m,
        "late_per_1e4": 1e4 * plant["late_commands"] / plant["tick"],
        "held_ticks": plant["held_ticks"],
        "commands_lost": plant["commands"]["lost"],
        "controller_stalls": len(stalls),
        "controller_stall_ms_max": 1e3 * max(stalls, default=0.0),
    }


def contract_ticks(milliseconds: float, rate: float) -> int:
    """The plant's ``--delay-ticks`` for a contract of ``milliseconds`` at ``rate`` [Hz]: ⌈ms × rate⌉ periods.

    Raises:
        ValueError: not 1 to 10 periods (what this benchmark runs).
    """
    ticks = math.ceil(milliseconds * 1e-3 * rate - 1e-9) if math.isfinite(milliseconds) else 0
    if not 1 <= ticks <= 10:
        raise ValueError(f"a contract of {milliseconds!r} ms is {ticks} periods at {rate:g} Hz; this benchmark runs 1 to 10")
    return ticks


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--child", nargs=3, metavar=("TRANSPORT", "PORT", "COUNT"), help=argparse.SUPPRESS)
    parser.add_argument("--receive-child", nargs=3, metavar=("PATH", "PORT", "COUNT"), help=argparse.SUPPRESS)
    parser.add_argument("--count", type=int, default=5000)
    parser.add_argument("--receive-paths", type=int, default=0, metavar="BLOCKS", help="only the receive-path comparison, BLOCKS alternating blocks of --count states per path")
    parser.add_argument("--skip-loop", action="store_true")
    parser.add_argument("--skip-one-way", action="store_true")
    parser.add_argument("--stress", type=int, default=0, choices=range(33), metavar="N", help="also run the loops with N (0-32) CPU-bound background processes")
    parser.add_argument("--ordinary", action="store_true", help="also run the loops under ordinary scheduling (--sched-fifo 0), not only SCHED_FIFO 50")
    parser.add_argument(
        "--wakeup-latency", type=int, default=None, metavar="US",
        help="hold Linux's PM QoS bound on the CPUs' wake-up from idle for the whole run (links.realtime.request_wakeup_latency; 0: idle CPUs poll); default: the host's idle states",
    )  # fmt: skip
    parser.add_argument(
        "--stall-ms", type=float, default=None, metavar="MS",
        help="also run the admittance, quiet, under each contract with the controller stopped (SIGSTOP) for MS ms every 0.25 s",
    )  # fmt: skip
    parser.add_argument(
        "--contract-ms", type=float, default=None, metavar="MS",
        help="also run the loops under a contract of MS milliseconds: the plant's --delay-ticks d = ⌈MS × rate⌉ periods at each rate (1 to 10)",
    )  # fmt: skip
    args = parser.parse_args()
    if args.wakeup_latency is not None:
        refusal = request_wakeup_latency(args.wakeup_latency)
        print(f"wake-up latency: {refusal or f'at most {args.wakeup_latency} µs, held for the run'}", flush=True)
    if args.child:
        subscriber(args.child[0], int(args.child[1]), int(args.child[2]))
        return
    if args.receive_child:
        receive_subscriber(args.receive_child[0], int(args.receive_child[1]), int(args.receive_child[2]))
        return
    if args.receive_paths:
        print(f"receive paths, JOINT_STATE at 500 Hz over Zenoh TCP, {args.receive_paths} blocks of {args.count} per path (µs)")
        for path, result in receive_paths(args.count, args.receive_paths).items():
            print(f"  {path:<9} p50 {result['p50_us']:7.1f}  p99 {result['p99_us']:7.1f}  over 1 ms per 10⁴ {result['over_1ms_per_1e4']:6.1f}  (n {result['n']})")
        return
    if not args.skip_one_way:
        print(f"one-way latency, {PAYLOAD}-byte payloads at 1 kHz, {args.count} messages (µs)")
        for transport in ("zenoh-tcp", "zenoh-lowlatency", "zenoh-unix", "zenoh-udp", "udp"):
            result = one_way(transport, args.count)
            print(f"  {transport:<18} p50 {result['p50_us']:7.1f}  p99 {result['p99_us']:7.1f}  max {result['max_us']:8.1f}")
    if args.skip_loop:
        return
    from sims.tooling.processes import cpu_stress

    schedulings = {"SCHED_FIFO 50": "50", "ordinary": "0"} if args.ordinary else {"SCHED_FIFO 50": "50"}
    contracts = [{500.0: 1, 1000.0: 1}]
    if args.contract_ms is not None and (longer := {rate: contract_ticks(args.contract_ms, rate) for rate in (500.0, 1000.0)}) not in contracts:
        contracts.append(longer)
    rows = []
    for stress in (0, args.stress) if args.stress else (0,):
        with cpu_stress(stress):
            condition = f"{stress} CPU-bound" if stress else "quiet"
            for scheduling, priority in schedulings.items():
                os.environ["INTERACT_SCHED_FIFO"] = priority  # the children's --sched-fifo
                print(f"closed loop, {condition}, {scheduling}: arm-server + controller --law impedance, 10⁴ ticks (load {os.getloadavg()[0]:.1f})")
                for delays in contracts:
                    contract = f"{scheduling}, d = {delays[500.0]} / {delays[1000.0]}"
                    loops = {}
                    for rate in (500.0, 1000.0):
                        loops[rate] = closed_loop(rate, 1e4 / rate, delay_ticks=delays[rate])
                        print(f"  {contract}: " + json.dumps(loops[rate]))
                    ratios = admittance_ratios() if delays[500.0] == 1 else networked_admittance_ratio(500.0, delays[500.0])
                    print(f"arm-admittance over Zenoh at 500 Hz, {condition}, {contract}: " + json.dumps(ratios))
                    ratios_1khz = networked_admittance_ratio(1000.0, delays[1000.0])
                    print(f"arm-admittance over Zenoh at 1 kHz, {condition}, {contract}: " + json.dumps(ratios_1khz))
                    ratios = {**ratios, "rmse_ratio_vs_inprocess_1khz": ratios_1khz["rmse_ratio_vs_inprocess"], "commands_lost": ratios["commands_lost"] + ratios_1khz["commands_lost"]}
                    rows.append((condition, contract, stress, loops, ratios))
    print(done_when_table(rows))
    if args.stall_ms is not None:
        print(stalled_controller_table(contracts, args.stall_ms))


def stalled_controller_table(contracts: list[dict[float, int]], stall_ms: float) -> str:
    """arm-admittance over Zenoh, quiet, with the controller stopped ``stall_ms`` every 0.25 s from 3 s on (a
    host that takes its CPU away), under each contract at both rates: late and held, lost, the rmse ratio (≤ 1.10)."""
    from sims.tooling.processes import Stalls

    stalls = Stalls(0.25, 1e-3 * stall_ms, 3.0)
    os.environ["INTERACT_SCHED_FIFO"] = "50"
    lines = [
        f"arm-admittance with the controller stopped {stall_ms:g} ms every 0.25 s:",
        "| contract, d at 500 Hz / 1 kHz | stalls (longest ms), 500 Hz / 1 kHz | late per 10⁴ | held | lost | admittance rmse ratio, 500 Hz / 1 kHz |",
        "|---|---|---|---|---|---|",
    ]
    for delays in contracts:
        runs = [networked_admittance_ratio(rate, delays[rate], controller_stalls=stalls) for rate in (500.0, 1000.0)]
        print(f"  d = {delays[500.0]} / {delays[1000.0]}: " + json.dumps(runs), flush=True)
        ratios = [run["rmse_ratio_vs_inprocess"] for run in runs]
        stall_cells = " / ".join(f"{run['controller_stalls']} ({run['controller_stall_ms_max']:.1f})" for run in runs)
        late, held = " / ".join(f"{run['late_per_1e4']:.0f}" for run in runs), " / ".join(str(run["held_ticks"]) for run in runs)
        lost = sum(run["commands_lost"] for run in runs)
        lines.append(f"| {delays[500.0]} / {delays[1000.0]} | {stall_cells} | {late} | {held} | {lost} | {' / '.join(f'{ratio:.3f}' for ratio in ratios)} {'✓' if max(ratios) <= 1.10 else '✗'} |")
    return "\n".join(lines)


def holds_note(*loops: dict) -> str:
    """" (holds in a host stall: k of n)" when any loop held, else nothing."""
    holds = sum(loop["holds"] for loop in loops)
    return f" (in a host stall: {sum(loop['holds_in_host_stall'] for loop in loops)} of {holds})" if holds else ""


def done_when_table(rows: list) -> str:
    """The issue's "Done when" figures, one row per condition, each against its target (✓ / ✗): quiet, late
    ≤ 1 per 10⁴ at 500 Hz and ≤ 10 at 1 kHz; loaded, ≤ 100 (1 %) at 500 Hz, 0 lost and 0 held (a hold is
    spurious: the controller never stopped); the admittance's rmse ratio ≤ 1.10 at both rates."""
    mark = lambda ok: "✓" if ok else "✗"
    lines = [
        "| condition | late per 10⁴, 500 Hz | 1 kHz | held per 10⁴, 500 Hz / 1 kHz | lost | round trip p99 ms, 500 Hz / 1 kHz | admittance rmse ratio, 500 Hz | 1 kHz | late by segment (out, hand-off, compute, back, unanswered), 500 Hz + 1 kHz | late in a host stall, 500 Hz / 1 kHz | host stalls over 1 ms per s, each CPU | longest GC ms, plant / controller |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for condition, scheduling, stress, loops, ratios in rows:
        slow, fast = loops[500.0], loops[1000.0]
        late_target = (100.0, math.inf) if stress else (1.0, 10.0)
        lost = slow["commands_lost"] + fast["commands_lost"] + ratios["commands_lost"]
        held = (slow["held_per_1e4"], fast["held_per_1e4"])
        blame = [slow["late_by_segment"][name] + fast["late_by_segment"][name] for name in (*SEGMENTS, "unanswered")]
        gc_ms = (max(slow["gc_ms_max"]["plant"], fast["gc_ms_max"]["plant"]), max(slow["gc_ms_max"]["controller"], fast["gc_ms_max"]["controller"]))
        lines.append(
            f"| {condition}, {scheduling} | {slow['late_per_1e4']:.0f} {mark(slow['late_per_1e4'] <= late_target[0])} | {fast['late_per_1e4']:.0f} {mark(fast['late_per_1e4'] <= late_target[1]) if not stress else ''} "
            f"| {held[0]:.0f} / {held[1]:.0f} {mark(max(held) == 0)}{holds_note(slow, fast)} | {lost} {mark(lost == 0)} | {slow['round_trip_ms_p99']:.2f} / {fast['round_trip_ms_p99']:.2f} "
            f"| {ratios['rmse_ratio_vs_inprocess']:.3f} {mark(ratios['rmse_ratio_vs_inprocess'] <= 1.10)} | {ratios['rmse_ratio_vs_inprocess_1khz']:.3f} {mark(ratios['rmse_ratio_vs_inprocess_1khz'] <= 1.10)} "
            f"| {', '.join(map(str, blame))} | {slow['late_in_host_stall']} / {fast['late_in_host_stall']} "
            f"| {', '.join(f'{rate:.1f}' for rate in slow['host_stalls_over_1ms_per_s'].values())} | {gc_ms[0]:.1f} / {gc_ms[1]:.1f} |"
        )
    return "\n".join(lines)


if __name__ == "__main__":
    sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parents[1]))
    main()
