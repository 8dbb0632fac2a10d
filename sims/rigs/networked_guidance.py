"""arm-admittance deployed over Zenoh: ``interact arm-server --hand guide`` and ``interact controller
--law admittance`` as two processes on loopback, and the hand-guiding figures of the plant's trace
(what arm-zenoh-admittance and ``benchmarks/zenoh_link.py`` compare with the in-process runs)."""

from __future__ import annotations

import contextlib
import socket
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from platforms.arm.model import HOME
from sims.plants.arm import ArmSim, build_arm_model
from sims.rigs.hand_guiding import AdmittanceGuidance, admittance_figures
from sims.tooling.ports import free_port
from sims.tooling.processes import Stalls, child_process, interact_command, last_json_line, read, stalled

ZENOH_RATE = 500.0  # [Hz]


def networked_admittance(
    duration: float = 8.0, progress=None, *, rate: float = ZENOH_RATE, delay_ticks: int = 1, scheduling: tuple[str, ...] = (), controller_stalls: Stalls | None = None
) -> dict:
    """Run plant and controller as two processes at ``rate`` [Hz] under a contract of ``delay_ticks`` periods
    (both with the options ``scheduling``, e.g. ``("--sched-fifo", "0")`` for ordinary scheduling), the
    controller stopped as ``controller_stalls`` says (None: never); the plant's trace, both summaries and
    the stalls' lengths [s]."""
    endpoint = f"tcp/127.0.0.1:{free_port(socket.SOCK_STREAM)}"
    wall_limit = 4 * duration + 30.0
    with tempfile.TemporaryDirectory() as folder:
        trace_path = Path(folder) / "trace.npz"
        server_arguments = ["arm-server", *scheduling, "--listen", endpoint, "--rate", str(rate), "--delay-ticks", str(delay_ticks), "--hand", "guide", "--duration", str(duration)]
        server_arguments += ["--wait-for-controller", "30", "--max-wall-time", str(wall_limit), "--trace", str(trace_path)]
        controller_arguments = ["controller", *scheduling, "--connect", endpoint, "--law", "admittance", "--max-wall-time", str(wall_limit + 30)]
        with child_process(interact_command(*server_arguments)) as server, child_process(interact_command(*controller_arguments)) as controller, stalled(controller, controller_stalls) as stall_lengths:
            started = time.monotonic()
            while server.poll() is None and time.monotonic() - started < wall_limit + 30:
                if progress is not None:
                    progress.update(min(time.monotonic() - started, duration), duration)
                time.sleep(0.1)
            with contextlib.suppress(subprocess.TimeoutExpired):  # it ends by itself once the plant is gone
                controller.wait(timeout=10.0)
            if server.returncode != 0 or not trace_path.exists():
                raise RuntimeError(f"arm-server failed ({server.returncode}): {read(server.log)[-2000:]}")
            plant = last_json_line(read(server.out))
            remote = last_json_line(read(controller.out))
        trace = dict(np.load(trace_path))
    return {"plant": plant, "controller": remote, "trace": trace, "controller_stalls": stall_lengths}


def tracking_figures(trace: dict) -> AdmittanceGuidance:
    """arm-admittance's figures from a plant trace: the tool against the exact admittance response
    to the hand force the plant applied."""
    T_desired = ArmSim(build_arm_model(None), HOME).tool_tip_pose()
    return admittance_figures(trace["time"], trace["hand_force"], trace["tool_position"], T_desired, 25.0)
