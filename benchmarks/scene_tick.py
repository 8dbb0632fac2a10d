"""What one recorded tick of the arm's 3-D scene costs (``log_arm_scene``: 10 body poses, the
contacts, the joint torques, two frames, two forces), kept for ``--record`` (sent at the end),
streamed to a file (a server's ``--rerun FILE``) and streamed to a viewer (``--connect``; a rerun
gRPC relay, the wheel's own binary, started here on a free loopback port and stopped after).

    PYTHONPATH=. python benchmarks/scene_tick.py [--ticks 2500]

Prints per way the median, p99 and largest tick [ms] over ``--ticks`` ticks (50 s of scene at 50 Hz).
"""

from __future__ import annotations

import argparse
import socket
import tempfile
import time
from pathlib import Path

import numpy as np

from platforms.arm.model import HOME
from sims.plants.arm import ArmSim, build_arm_model
from sims.plants.scene_recording import SCENE_RATE_HZ, SceneRecording
from sims.rigs.arm import log_arm_scene
from sims.tooling.ports import free_port
from sims.tooling.processes import child_process
from sims.tooling.recording import LiveViewer, Recorder


def tick_times_ms(recorder: Recorder, ticks: int) -> np.ndarray:
    """Each tick's wall time [ms] logging the arm's scene at HOME into ``recorder`` (saved after, not timed)."""
    sim = ArmSim(build_arm_model(None), HOME)
    scene = SceneRecording(recorder, sim.model, robot="base")
    times = np.empty(ticks)
    for k in range(ticks):
        sim.data.time = k / SCENE_RATE_HZ
        start = time.perf_counter()
        log_arm_scene(scene, sim, sim.tool_tip_pose(), hand_force_world=np.ones(3))
        times[k] = (time.perf_counter() - start) * 1e3
    recorder.save()
    return times


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=2500, help="scene ticks per way (≥ 100)")
    ticks = max(100, parser.parse_args().ticks)
    import rerun_cli

    with tempfile.TemporaryDirectory(prefix="scene-tick-") as folder:
        port = free_port(socket.SOCK_STREAM)
        relay = [str(Path(rerun_cli.__file__).with_name("rerun")), "--serve-grpc", "--bind", "127.0.0.1", "--port", str(port), "--save", f"{folder}/relay.rrd"]
        with child_process(relay):
            viewer = LiveViewer(f"rerun+http://127.0.0.1:{port}/proxy")
            deadline = time.monotonic() + 20.0
            while not viewer.listening(0.2):
                if time.monotonic() > deadline:
                    raise SystemExit("the rerun relay did not start")
                time.sleep(0.05)
            ways = {
                "kept, sent at the end (--record)": Recorder(f"{folder}/kept.rrd"),
                "streamed to a file (--rerun FILE)": Recorder(f"{folder}/streamed.rrd", incremental=True),
                "streamed to a viewer (--connect)": Recorder(None, viewer=viewer),
            }
            print(f"{'arm scene tick':<36} {'median_ms':>10} {'p99_ms':>8} {'max_ms':>8}")
            for name, recorder in ways.items():
                times = tick_times_ms(recorder, ticks)
                print(f"{name:<36} {np.median(times):>10.3f} {np.percentile(times, 99):>8.3f} {times.max():>8.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
