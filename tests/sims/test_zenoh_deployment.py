"""Networked deployment over Zenoh: plant and controller as separate processes on loopback.

* arm-zenoh-admittance meets its figures against the in-process run;
* killing the controller makes the arm hold within the deadline, and a restarted controller
  resumes without a jump in torque (bumpless), while a hand pushes the tool with 15 N;
* garbage and a second, foreign command stream on the command key are dropped and counted;
* the ROS 2 mirror of the running server reads back with an independent CDR decoder and agrees
  with the compact state of the same instant.
"""

from __future__ import annotations

import signal
import socket
import time

import numpy as np
import pytest

from links.zenoh import wire
from links.zenoh.endpoint import LinkEndpoint
from links.zenoh.keys import RobotKeys
from links.zenoh.session import SessionOptions
from sims.rigs.link_probes import watchdog_timing
from sims.scenarios import RunOptions, get
from sims.tooling.ports import free_port
from sims.tooling.processes import child_process, interact_command, last_json_line, read

pytestmark = [pytest.mark.slow, pytest.mark.process, pytest.mark.network]

KEYS = RobotKeys("interaction", "arm")
TORQUE_DEADLINE = 0.020
PERIOD = 1 / 500


def _wait_for(condition, timeout: float) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if condition():
            return True
        time.sleep(0.02)
    return False


def test_arm_zenoh_admittance_matches_in_process(tmp_path) -> None:
    """No command lost, tracking within 10 % of in-process: arm-zenoh-admittance's targets. Its recording
    redraws the remote arm from the plant's trace: the tool frame of the links posed at the recorded joint
    positions is where the plant reported its tool tip, at every recorded tick."""
    from sims.tooling.recording import Recorder
    from tests.sims.test_scene_recording import pose, read_back, temporal

    path = tmp_path / "run.rrd"
    recorder = Recorder(path)
    report = get("arm-zenoh-admittance").run(RunOptions(recorder=recorder))
    assert report.passed, report.render()
    rows = read_back(path)  # saved by the registry
    reported = {round(row["t"], 6): row for row in temporal(rows["/arm_zenoh_admittance/tool_position"])}
    drawn = {round(row["t"], 6): pose(row)[0] for row in temporal(rows["/world/frames/tool"])}
    common = sorted(set(reported) & set(drawn))
    assert len(drawn) >= 7.5 * 50 and len(common) >= 0.9 * len(drawn) and len(temporal(rows["/world/bodies/wrist_3_link"])) == len(drawn)
    # MuJoCo's site pose after a step is the one before its last integration: the plant's reported tip lags the
    # drawn one by one physics step (1 ms) of motion, bounded here by the series' own speed over its 10 ms.
    times = sorted(reported)
    for t in common:
        i = times.index(t)
        speed = np.linalg.norm(np.subtract(reported[t]["Scalars:scalars"], reported[times[i - 1]]["Scalars:scalars"])) / (t - times[i - 1])
        assert np.linalg.norm(drawn[t] - reported[t]["Scalars:scalars"]) <= 1.5e-3 * speed + 1e-6, t  # + float32 storage


def test_a_stalled_controller_costs_the_admittance_little_under_a_longer_contract() -> None:
    """The controller stopped (SIGSTOP) for 15 ms every 0.25 s, as a hypervisor that takes its CPU away: at 500 Hz
    under a 4 ms contract (d = 2) each stall leaves several ticks late, and the arm-server carries the servo
    reference along its velocity over them, so over the first 5 s of hand guiding the tool stays on the in-process
    run's path under the same contract, tick by tick: 0.036 mm rms measured (0.29 mm at most); re-applying the late
    reference as it is gave 0.72 mm rms (4.7 mm at most) and fails. No hold (the servo's deadline is 100 ms),
    nothing lost. (Over the whole 8 s profile, `benchmarks/zenoh_link.py --stall-ms 15` gives the rmse ratio.)"""
    from sims.rigs.hand_guiding import guide
    from sims.rigs.networked_guidance import networked_admittance
    from sims.tooling.processes import Stalls

    duration, rate, delay_ticks = 5.0, 500.0, 2
    run = networked_admittance(duration, rate=rate, delay_ticks=delay_ticks, controller_stalls=Stalls(0.25, 0.015, 2.5))
    plant, stalls, trace = run["plant"], run["controller_stalls"], run["trace"]
    in_process = guide(duration, period=1.0 / rate, delay_ticks=delay_ticks)
    ticks = min(len(trace["time"]), len(in_process.times))
    deviation = np.linalg.norm(trace["tool_position"][:ticks] - in_process.tool_positions[:ticks], axis=1)
    assert ticks >= 0.99 * duration * rate and len(stalls) >= 8 and min(stalls) >= 0.015, (ticks, stalls)
    assert plant["late_commands"] >= 3 * len(stalls), plant  # the stalls were felt: the plant carried late references
    assert plant["held_ticks"] == 0 and plant["commands"]["lost"] == 0, plant
    assert np.sqrt(np.mean(deviation**2)) <= 0.15e-3, (np.sqrt(np.mean(deviation**2)), deviation.max())


def test_controller_killed_holds_within_deadline_and_restart_is_bumpless(cdr_reader, tmp_path) -> None:
    endpoint = f"tcp/127.0.0.1:{free_port(socket.SOCK_STREAM)}"
    trace_path = tmp_path / "trace.npz"
    server_command = interact_command(
        "arm-server", "--listen", endpoint, "--rate", "500", "--duration", "5", "--wait-for-controller", "30",
        "--max-wall-time", "60", "--trace", str(trace_path), "--ros2-domain", "7", "--hand", "push",
    )  # fmt: skip
    controller_command = interact_command("controller", "--connect", endpoint, "--law", "impedance", "--max-wall-time", "60")
    observer = LinkEndpoint(SessionOptions(connect=(endpoint,)), KEYS)
    compact = observer.inbox(KEYS.state, frozenset((wire.Kind.JOINT_STATE,)), backlog=4096)
    ros2_samples: list[bytes] = []
    observer.session.declare_subscriber("7/interaction/arm/joint_states/**", lambda sample: ros2_samples.append(sample.payload.to_bytes()))
    try:
        with child_process(server_command) as server:
            with child_process(controller_command) as first:
                assert _wait_for(lambda: (observer.query_json(KEYS.status, 0.2) or {}).get("time", 0.0) > 1.5, 30.0), read(server.log)
                intruder = observer.publisher(KEYS.command)
                for k in range(5):  # a second controller with a full-scale torque, and junk
                    intruder.put(wire.encode_torque_command(observer.stream, k, 0.0, 0, np.full(6, 100.0)))
                    intruder.put(b"not a command")
                time.sleep(0.1)
                first.send_signal(signal.SIGKILL)  # no goodbye: the token vanishes, the commands stop
                assert _wait_for(lambda: (observer.query_json(KEYS.status, 0.2) or {}).get("mode") == "hold", 5.0)
            time.sleep(0.3)
            with child_process(controller_command) as second:
                server.wait(timeout=60.0)
                second.wait(timeout=30.0)  # it ends by itself once the plant is gone (a loaded host needs more than 10 s)
            assert server.returncode == 0, read(server.log)
            status = last_json_line(read(server.out))
        states = compact.take()
    finally:
        observer.close()

    trace = np.load(trace_path)
    mode, fresh, torque, tool = trace["mode"], trace["fresh"], trace["torque"], trace["tool_position"]
    hold = np.flatnonzero(mode == wire.PlantMode.HOLD)
    assert len(hold) > 0 and status["watchdog_trips"] >= 1
    # The kill's hold is the longest run of held ticks (a heavily loaded host can also stall the
    # young controller for a deadline at the start: that is a genuine, shorter, hold).
    runs = np.split(hold, np.flatnonzero(np.diff(hold) > 1) + 1)
    killed = max(runs, key=len)
    trip, resume = killed[0], killed[-1] + 1
    last_fresh = np.flatnonzero(fresh[:trip])[-1]
    held_after, ran_until = watchdog_timing(trace["wall_time"], trace["arrived"], trip)  # wall time: the watchdog's clock
    # Held at the first tick past the deadline (a stalled server delays that tick, never skips it), not before
    # it (the watchdog counts from the command's arrival, which a stalled tick can leave periods behind).
    assert held_after >= TORQUE_DEADLINE - 3 * PERIOD and ran_until <= TORQUE_DEADLINE + PERIOD, (held_after, ran_until)
    assert np.all(mode[trip:resume] == wire.PlantMode.HOLD) and mode[resume] == wire.PlantMode.TORQUE
    # The push matters: the torque that holds the pushed arm is far from the unpushed one (t < 0.5 s) …
    assert np.max(np.abs(torque[resume] - torque[100])) > 2.0
    # … yet the restarted controller's first torque is the held one within 0.5 N·m on every joint:
    # it starts with its spring balancing the measured wrench (a restart that re-centred the spring
    # would drop the push's torque and be clipped by the 2 N·m-per-period rate limit instead). At the
    # trip itself the servo brakes whatever motion is left, which is a real, not a modelling, jump.
    resume_jump = np.max(np.abs(torque[resume] - torque[resume - 1]))
    assert resume_jump < 0.5, resume_jump
    assert np.max(np.linalg.norm(tool[trip:] - tool[trip], axis=1)) < 1e-3  # held, and still after the restart
    assert status["commands"]["streams"] == 2 and status["commands"]["lost"] == 0
    assert status["commands"]["foreign"] == 5 and status["commands"]["malformed"] == 5
    assert np.max(np.abs(torque[last_fresh - 100 : last_fresh])) < 60.0  # the intruder's 100 N·m never reached a joint

    # The ROS 2 mirror, decoded independently, is the compact state of the same instant.
    by_time = {round(message.header.time, 6): message for message in states}
    matched = 0
    for payload in ros2_samples[:: max(1, len(ros2_samples) // 50)]:
        decoded = cdr_reader(payload).joint_state()
        seconds, nanoseconds, _ = decoded["header"]
        message = by_time.get(round(seconds + nanoseconds * 1e-9, 6))
        if message is None:
            continue
        matched += 1
        assert decoded["name"][0] == "shoulder_pan" and len(decoded["position"]) == 6
        assert np.allclose(decoded["position"], message.position, atol=0, rtol=0)
        assert np.allclose(decoded["effort"], message.effort, atol=0, rtol=0)
    assert matched >= 20



def test_controller_without_a_plant_says_so_and_exits() -> None:
    endpoint = f"tcp/127.0.0.1:{free_port(socket.SOCK_STREAM)}"
    with child_process(interact_command("controller", "--connect", endpoint, "--law", "impedance", "--plant-timeout", "1")) as controller:
        controller.wait(timeout=20.0)
        assert controller.returncode == 1
        assert "no plant on interaction/arm/alive/plant within 1.0 s" in read(controller.log)


def test_sigterm_ends_a_server_cleanly_even_where_sigint_is_ignored(tmp_path) -> None:
    """A server started as a script's background job inherits SIGINT ignored; SIGTERM (``kill``, systemd's stop)
    still ends it through its clean path: exit 0, its trace written."""
    trace = tmp_path / "trace.npz"
    command = interact_command("arm-server", "--listen", f"tcp/127.0.0.1:{free_port(socket.SOCK_STREAM)}", "--max-wall-time", "120", "--trace", str(trace))
    with child_process(["sh", "-c", 'trap "" INT; exec "$@"', "sh", *command]) as server:
        assert _wait_for(lambda: "listening on" in read(server.log), 60.0), read(server.log)
        time.sleep(0.5)
        server.send_signal(signal.SIGTERM)
        assert server.wait(timeout=20.0) == 0, read(server.log)[-2000:]
    assert len(np.load(trace)["time"]) > 10
