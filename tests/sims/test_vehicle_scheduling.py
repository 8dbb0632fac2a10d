"""``interact vehicle --sched-fifo/--cpus`` (issue 20, the MAVLink bullet) and the benchmarks' busy host
(:func:`sims.tooling.processes.cpu_stress`) and stalled processes (:func:`sims.tooling.processes.stalled`)."""

from __future__ import annotations

import os
import subprocess
import sys
import time

import pytest
from click.testing import CliRunner

from sims.cli import main

linux_only = pytest.mark.skipif(not hasattr(os, "sched_setscheduler"), reason="SCHED_FIFO is Linux's")


class _Refusing:
    """apply_scheduling's stand-in: records each request, grants the CPUs, refuses SCHED_FIFO (as a host
    without CAP_SYS_NICE does), so that pytest's own process is never put under SCHED_FIFO."""

    def __init__(self) -> None:
        self.requests: list[tuple] = []

    def __call__(self, fifo_priority=None, cpus=None):
        from links.realtime import Scheduling

        self.requests.append((fifo_priority, cpus))
        refused = () if fifo_priority is None else (f"SCHED_FIFO {fifo_priority} refused (test); running under ordinary scheduling",)
        return Scheduling(None, cpus or frozenset({0}), refused)


class _Vehicle:
    """StandInVehicle's stand-in: no MuJoCo, no socket; ``run`` returns at once."""

    def __init__(self, *args, **kwargs) -> None:
        pass

    def run(self, **kwargs) -> None:
        pass

    def close(self) -> None:
        pass


@pytest.mark.parametrize(
    ("args", "word"),
    [
        (("--sched-fifo", "100"), "0<=x<=99"),
        (("--sched-fifo", "-1"), "0<=x<=99"),
        (("--sched-fifo", "nan"), "integer"),
        (("--cpus", str(os.cpu_count() or 1)), "CPUs"),
        (("--cpus", "0,x"), "CPUs"),
        (("--spin", "--sched-fifo", "10"), "--sched-fifo 0"),
    ],
)
def test_bad_scheduling_options_are_refused(monkeypatch, args, word) -> None:
    """A priority outside 0 … 99, a CPU the host lacks, or a busy poll under SCHED_FIFO: one line, exit 2, nothing started."""
    refusing = _Refusing()  # were a check missing, nothing real would start (nor pytest turn SCHED_FIFO)
    monkeypatch.setattr("links.realtime.apply_scheduling", refusing)
    monkeypatch.setattr("sims.vehicle.stand_in.StandInVehicle", _Vehicle)
    result = CliRunner().invoke(main, ["vehicle", "--lockstep", *args])
    assert refusing.requests == []
    assert result.exit_code == 2, (result.exit_code, result.output, result.exception)
    assert word in result.output and "Traceback" not in result.output, result.output


@pytest.mark.parametrize(
    ("args", "request_made"),
    [
        ((), (50, None)),
        (("--cpus", "0"), (50, frozenset({0}))),
        (("--sched-fifo", "7"), (7, None)),
        (("--sched-fifo", "0", "--cpus", "0"), (None, frozenset({0}))),
        (("--spin",), None),
        (("--sched-fifo", "0"), None),
    ],
)
def test_vehicle_asks_for_sched_fifo_50_by_default_and_warns_when_refused(monkeypatch, args, request_made) -> None:
    """The vehicle asks for SCHED_FIFO 50 unless told a priority, 0, or --spin; a refusal is one warning
    line and the vehicle runs on; the scheduling in effect is in its banner."""
    refusing = _Refusing()
    monkeypatch.setattr("links.realtime.apply_scheduling", refusing)
    monkeypatch.setattr("sims.vehicle.stand_in.StandInVehicle", _Vehicle)
    result = CliRunner().invoke(main, ["vehicle", "--lockstep", *args])
    assert result.exit_code == 0, (result.output, result.exception)
    assert refusing.requests == ([] if request_made is None else [request_made])
    fifo_asked = None if request_made is None else request_made[0]
    assert ("warning: SCHED_FIFO" in result.output) == (fifo_asked is not None), result.output
    assert fifo_asked is None or f"warning: SCHED_FIFO {fifo_asked} refused" in result.output, result.output
    assert "vehicle: MAV_TYPE_HEXAROTOR" in result.output and "ordinary scheduling on CPUs" in result.output, result.output


_STRESS_PROBE = """
import os, sys, time
from sims.tooling.processes import cpu_stress
os.sched_setscheduler(0, os.SCHED_BATCH, os.sched_param(0))  # not SCHED_FIFO: inherited, that would starve the host
os.sched_setaffinity(0, {0})
with cpu_stress(2):
    time.sleep(0.3)
    pids = [int(p) for p in open(f"/proc/{os.getpid()}/task/{os.getpid()}/children").read().split()]
    print(" ".join(f"{p}:{os.sched_getscheduler(p)}:{len(os.sched_getaffinity(p))}" for p in pids), flush=True)
    os.kill(os.getpid(), 9)  # dies inside the block: no clean-up runs
"""


@pytest.mark.slow
@linux_only
def test_stress_children_run_ordinary_and_never_outlive_their_parent() -> None:
    """cpu_stress's children run under SCHED_OTHER on every CPU whatever their parent's policy and CPUs
    (a parent under SCHED_BATCH on one CPU here; under SCHED_FIFO, inherited, they would starve the loop
    they load), and end by themselves when the parent is killed."""
    probe = subprocess.run([sys.executable, "-c", _STRESS_PROBE], capture_output=True, text=True, timeout=30, check=False, env=os.environ | {"PYTHONPATH": os.pathsep.join(sys.path)})
    children = [tuple(int(x) for x in entry.split(":")) for entry in probe.stdout.split()]
    assert len(children) == 2, (probe.stdout, probe.stderr)
    assert all(policy == os.SCHED_OTHER and cpus == (os.cpu_count() or 1) for _, policy, cpus in children), children
    deadline = time.monotonic() + 5.0
    alive = [pid for pid, _, _ in children]
    while alive and time.monotonic() < deadline:
        alive = [pid for pid in alive if _running(pid)]
        time.sleep(0.05)
    for pid in alive:  # a failure must not leave them spinning
        os.kill(pid, 9)
    assert not alive, f"stress children {alive} outlived their parent"


def _running(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as stat:
            return stat.read().split()[2] != "Z"
    except FileNotFoundError:
        return False


def test_the_wakeup_latency_request_is_the_kernel_s_32_bit_integer_held_open(tmp_path) -> None:
    """PM QoS takes the bound as a binary 32-bit integer and keeps it while the file is open: the request writes exactly
    those 4 bytes and keeps the descriptor (a text "7" or a closed file would be no request, or a spent one)."""
    import struct

    from links import realtime

    target = tmp_path / "cpu_dma_latency"
    target.write_bytes(b"")
    held = len(realtime._held_requests)
    assert realtime.request_wakeup_latency(7, str(target)) is None
    assert target.read_bytes() == struct.pack("=i", 7)
    assert len(realtime._held_requests) == held + 1
    descriptor = realtime._held_requests.pop()
    assert os.fstat(descriptor).st_ino == target.stat().st_ino  # still open, on that file
    os.close(descriptor)


def test_a_refused_wakeup_latency_request_is_a_reason_not_an_error(tmp_path) -> None:
    from links.realtime import request_wakeup_latency

    reason = request_wakeup_latency(0, str(tmp_path / "absent"))
    assert reason is not None and "refused" in reason and "\n" not in reason
    for bad in (-1, 2_000_000_001, 1.5, True, "0"):
        with pytest.raises(ValueError):
            request_wakeup_latency(bad, str(tmp_path / "absent"))


_CPUIDLE_POLL = "/sys/devices/system/cpu/cpu0/cpuidle/state0"


def _cpuidle_poll(field: str) -> str:
    with open(f"{_CPUIDLE_POLL}/{field}") as file:
        return file.read().strip()


def _poll_state_usage() -> int:
    return int(_cpuidle_poll("usage"))


@pytest.mark.skipif(
    not (os.access("/dev/cpu_dma_latency", os.W_OK) and os.path.exists(f"{_CPUIDLE_POLL}/name") and _cpuidle_poll("name") == "POLL"),
    reason="needs a writable /dev/cpu_dma_latency and cpuidle's POLL state (Linux, root)",
)
def test_a_held_zero_wakeup_latency_makes_idle_cpus_poll_until_its_process_ends() -> None:
    """The real file: while a child holds 0 µs, the idle CPU 0 enters the POLL state (whose usage counter rises far
    above what it does without the request); once the child has exited, the request is gone."""
    child = subprocess.Popen(
        [sys.executable, "-c", "import time; from links.realtime import request_wakeup_latency; print(request_wakeup_latency(0), flush=True); time.sleep(60)"],
        stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        assert child.stdout.readline().strip() == "None"
        before = _poll_state_usage()
        time.sleep(0.3)
        during = _poll_state_usage() - before
    finally:
        child.kill()
        child.wait(timeout=10)
    time.sleep(0.1)
    before = _poll_state_usage()
    time.sleep(0.3)
    after = _poll_state_usage() - before
    assert during > 50 and during > 10 * max(after, 1), (during, after)


def _process_state(pid: int) -> str:
    """The one-letter state /proc gives a process (T: stopped)."""
    with open(f"/proc/{pid}/stat") as stat:
        return stat.read().rsplit(")", 1)[1].split()[0]


@linux_only
def test_a_stalled_process_is_stopped_for_each_stall_and_continued_after() -> None:
    """Stalls of 30 ms every 0.1 s: stopped (state T) inside a stall, each stall at least its length, and the process
    running again after the block; a stall as long as its interval is refused."""
    from sims.tooling.processes import Stalls, child_process, stalled

    with pytest.raises(ValueError, match="length < every"):
        Stalls(0.1, 0.1)
    with child_process([sys.executable, "-c", "import time\nwhile True: time.sleep(0.001)"]) as child:
        with stalled(child, Stalls(0.1, 0.03)) as lengths:
            time.sleep(0.01)
            assert _process_state(child.pid) == "T"
            time.sleep(0.33)
        assert len(lengths) >= 3 and min(lengths) >= 0.03, lengths
        time.sleep(0.01)
        assert _process_state(child.pid) != "T"
