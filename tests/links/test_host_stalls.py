"""The host-stall probe (links.host_stalls): it sees a CPU taken from it for as long as it was taken, its
figures are the intervals' closed forms, and the Zenoh benchmark blames the host only for late commands
inside a stall."""

from __future__ import annotations

import importlib.util
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from links.host_stalls import HostStalls, measure_host_stalls, probing_host
from links.zenoh.wire import PlantMode
from sims.cli import main

REPOSITORY = Path(__file__).resolve().parents[2]
A_CPU = min(os.sched_getaffinity(0))

TWO_CPUS = HostStalls({0: np.array([[1.000, 1.0019], [2.000, 2.0004]]), 1: np.array([[1.001, 1.004], [5.0, 5.0015]])}, seconds=10.0)


def test_the_longest_stall_in_a_window_is_the_largest_overlap_of_one_cpu() -> None:
    assert TWO_CPUS.longest_in(1.0005, 1.0035) == pytest.approx(0.0025)  # CPU 1: 1.001 … 1.0035 (CPU 0's: 1.4 ms)
    assert TWO_CPUS.longest_in(1.0, 1.0015) == pytest.approx(0.0015)  # CPU 0: 1.000 … 1.0015
    assert TWO_CPUS.longest_in(3.0, 4.0) == 0.0
    assert HostStalls({0: np.zeros((0, 2))}).longest_in(0.0, 1.0) == 0.0


def test_the_summary_counts_stalls_per_second_and_the_shared_ones() -> None:
    summary = TWO_CPUS.summary()
    assert summary["cpus"][0]["over_0.5ms_per_s"] == pytest.approx(0.1)  # the 1.9 ms one; the 0.4 ms one is under
    assert summary["cpus"][0]["over_2ms_per_s"] == 0.0  # 1.9 ms is under 2 ms
    assert summary["cpus"][1]["over_1ms_per_s"] == pytest.approx(0.2)
    assert summary["cpus"][1]["longest_ms"] == pytest.approx(3.0)
    assert summary["shared_share"] == pytest.approx(2 / 3)  # over 1 ms: CPU 0's at 1.000 and CPU 1's at 1.001 overlap; CPU 1's at 5.0 is alone


def test_a_probe_sees_its_cpu_taken_for_as_long_as_it_was_taken() -> None:
    """SIGSTOP takes the probe off its CPU as a hypervisor would: the stall it reports spans the stop."""
    child = subprocess.Popen([sys.executable, "-m", "links.host_stalls", str(A_CPU), "30.0"], stdout=subprocess.PIPE, text=True, cwd=REPOSITORY)
    try:
        assert child.stdout.readline().strip() == "probing"
        time.sleep(0.3)
        stopped = time.perf_counter()
        child.send_signal(signal.SIGSTOP)
        time.sleep(0.060)
        child.send_signal(signal.SIGCONT)
        resumed = time.perf_counter()
        time.sleep(0.1)
        child.send_signal(signal.SIGTERM)  # the probe ends and reports (its 30 s limit is the hang's bound)
        output, _ = child.communicate(timeout=20.0)
    finally:
        child.kill()
        child.wait()
    stalls = np.array(json.loads(output)["stalls"]).reshape(-1, 2)
    lengths = stalls[:, 1] - stalls[:, 0]
    longest = stalls[np.argmax(lengths)]
    assert resumed - stopped - 0.001 <= longest[1] - longest[0] <= resumed - stopped + 0.005
    assert stopped - 0.001 <= longest[0] and longest[1] <= resumed + 0.005
    overlapping = (stalls[:, 1] > stopped) & (stalls[:, 0] < resumed)
    assert overlapping.sum() == 1  # one stall, not a burst of missed ticks caught up after it


def test_probing_the_host_stops_its_probes_with_the_block() -> None:
    started = time.perf_counter()
    with probing_host(frozenset({A_CPU}), limit=600.0) as result:
        time.sleep(0.3)
    assert time.perf_counter() - started < 10.0  # the probes stopped on SIGTERM, not at their 600 s limit
    (stalls,) = result
    assert set(stalls.intervals) == {A_CPU} and stalls.intervals[A_CPU].shape[1] == 2
    assert 0.3 <= stalls.seconds < 10.0


@pytest.mark.parametrize("call", [lambda: measure_host_stalls(0.0), lambda: measure_host_stalls(float("nan")), lambda: measure_host_stalls(1.0, frozenset({10_000}))])
def test_absurd_requests_are_refused(call) -> None:
    with pytest.raises(ValueError):
        call()


def test_the_command_prints_each_cpu_and_refuses_absurd_times() -> None:
    result = CliRunner().invoke(main, ["host-stalls", "--seconds", "0.3", "--cpus", str(A_CPU), "--json"])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.output)
    assert list(summary["cpus"]) == [str(A_CPU)] and summary["cpus"][str(A_CPU)]["longest_ms"] >= 0.0
    for seconds in ("0", "nan", "1e9"):
        assert CliRunner().invoke(main, ["host-stalls", "--seconds", seconds]).exit_code == 2


def _zenoh_benchmark():
    spec = importlib.util.spec_from_file_location("zenoh_link_benchmark", REPOSITORY / "benchmarks" / "zenoh_link.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _traces(sent: np.ndarray, fresh: np.ndarray, mode: np.ndarray, answered: np.ndarray) -> tuple[dict, dict]:
    """A plant's and a controller's benchmark traces: states put at ``sent``, the ``answered`` ones each taken
    0.1 ms after, answered 0.3 ms after and in 0.4 ms after; no garbage collection."""
    none = {"gc_seconds": np.zeros(0), "gc_started": np.zeros(0)}
    plant = {"state_sent": sent, "fresh": fresh, "mode": mode, "command_answers": answered, "command_arrived": sent[answered] + 0.4e-3, **none}
    controller = {"seq": answered, "arrived": sent[answered] + 0.1e-3, "woke": sent[answered] + 0.11e-3, "sent": sent[answered] + 0.3e-3, **none}
    return plant, controller


@pytest.mark.parametrize(("stall_ms", "blamed"), [(1.4, 1), (0.6, 0)])
def test_the_benchmark_blames_the_host_only_for_a_late_command_inside_a_long_stall(stall_ms: float, blamed: int) -> None:
    """Ten ticks at 500 Hz; the command answering state 4 is late (tick 5 not fresh). A stall of 1.4 ms inside
    [state 4, tick 5] is over half the period: the host's; one of 0.6 ms is not."""
    period, ticks = 2e-3, 10
    sent = 100.0 + period * np.arange(ticks)
    fresh = np.ones(ticks, dtype=bool)
    fresh[5] = False
    plant, controller = _traces(sent, fresh, np.full(ticks, int(PlantMode.TORQUE)), np.array([seq for seq in range(ticks - 1) if seq != 4]))
    stalls = HostStalls({0: np.array([[sent[4] + 0.2e-3, sent[4] + 0.2e-3 + stall_ms * 1e-3]])}, seconds=1.0)
    anatomy = _zenoh_benchmark().late_anatomy(plant, controller, stalls, period)
    assert anatomy["late_by_segment"]["unanswered"] == 1
    assert anatomy["late_in_host_stall"] == blamed
    assert anatomy["holds"] == 0


@pytest.mark.parametrize(("stall_ms", "blamed"), [(2.4, 1), (1.6, 0)])
def test_under_a_two_period_contract_the_window_is_two_periods_and_the_share_is_of_both(stall_ms: float, blamed: int) -> None:
    """The same ten ticks under d = 2: tick 6 is due the answer to state 4 and it is late. A stall that starts
    0.2 ms after state 4 and lasts 2.4 ms covers more than half the 4 ms of slack, the host's. It ends inside
    [state 5, tick 6] too, so a one-period window would see it as well; 1.6 ms is under half the slack, not the host's."""
    period, ticks = 2e-3, 10
    sent = 100.0 + period * np.arange(ticks)
    fresh = np.ones(ticks, dtype=bool)
    fresh[:2] = False
    fresh[6] = False
    mode = np.full(ticks, int(PlantMode.TORQUE))
    mode[:2] = int(PlantMode.WAITING)
    plant, controller = _traces(sent, fresh, mode, np.array([seq for seq in range(ticks - 2) if seq != 4]))
    stalls = HostStalls({0: np.array([[sent[4] + 0.2e-3, sent[4] + 0.2e-3 + stall_ms * 1e-3]])}, seconds=1.0)
    anatomy = _zenoh_benchmark().late_anatomy(plant, controller, stalls, period, delay_ticks=2)
    assert anatomy["late_by_segment"]["unanswered"] == 1
    assert sum(anatomy["late_by_segment"].values()) == 1
    assert anatomy["late_in_host_stall"] == blamed


def test_a_contract_in_milliseconds_is_whole_periods_at_each_rate() -> None:
    """4 ms is 2 periods at 500 Hz and 4 at 1 kHz; 3 ms rounds up to 2 at 500 Hz; 0 ms, NaN or 50 ms at 1 kHz are refused."""
    contract_ticks = _zenoh_benchmark().contract_ticks
    assert (contract_ticks(4.0, 500.0), contract_ticks(4.0, 1000.0), contract_ticks(3.0, 500.0), contract_ticks(2.0, 500.0)) == (2, 4, 2, 1)
    for milliseconds in (0.0, math.nan, 50.0):
        with pytest.raises(ValueError, match="periods"):
            contract_ticks(milliseconds, 1000.0)


@pytest.mark.parametrize(("stall_ms", "blamed"), [(12.0, 1), (8.0, 0)])
def test_the_benchmark_blames_the_host_only_for_a_hold_after_a_long_stall(stall_ms: float, blamed: int) -> None:
    """40 ticks at 500 Hz, the plant in hold from tick 30 (20 ms deadline): a 12 ms stall in the 20 ms before
    it is over half the deadline, the host's; an 8 ms one is not."""
    period, ticks = 2e-3, 40
    sent = 100.0 + period * np.arange(ticks)
    mode = np.full(ticks, int(PlantMode.TORQUE))
    mode[30:] = int(PlantMode.HOLD)
    plant, controller = _traces(sent, np.arange(ticks) <= 20, mode, np.arange(20))
    stalls = HostStalls({1: np.array([[sent[22], sent[22] + stall_ms * 1e-3]])}, seconds=1.0)
    anatomy = _zenoh_benchmark().late_anatomy(plant, controller, stalls, period, deadline=0.020)
    assert anatomy["holds"] == 1
    assert anatomy["holds_in_host_stall"] == blamed
    assert sum(anatomy["late_by_segment"].values()) == 9  # ticks 21-29 applied a stale command; the hold's ten are not late
