"""The `interact` command-line contract: listing, --json reports, exit codes, recordings, bench."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = [pytest.mark.slow, pytest.mark.process]

INTERACT = [sys.executable, "-m", "sims.cli"]


def interact(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([*INTERACT, *args], capture_output=True, text=True, timeout=timeout)


def test_scenarios_lists_each_with_a_description() -> None:
    """`interact scenarios` prints one line per scenario, name then description."""
    result = interact("scenarios")
    assert result.returncode == 0
    lines = {line.split()[1] if line.startswith("*") else line.split()[0]: line for line in result.stdout.splitlines()}
    assert {"core-point-mass", "core-rigid-body"} <= set(lines)
    assert all(len(line.split()) > 3 for line in lines.values())


@pytest.fixture(scope="module")
def rigid_body_json(tmp_path_factory) -> tuple[subprocess.CompletedProcess, Path]:
    record = tmp_path_factory.mktemp("rec") / "body.rrd"
    return interact("run", "core-rigid-body", "--json", "--record", str(record)), record


def test_run_json_prints_exactly_one_contract_object(rigid_body_json) -> None:
    """--json: stdout is one JSON object with scenario, passed and typed metrics; exit 0 iff passed."""
    result, _ = rigid_body_json
    report = json.loads(result.stdout)
    assert set(report) == {"scenario", "passed", "incomplete", "metrics"}
    assert report["scenario"] == "core-rigid-body" and report["incomplete"] is False
    for metric in report["metrics"].values():
        assert set(metric) == {"value", "target", "unit", "ok", "incomplete"}
        assert isinstance(metric["value"], float) and isinstance(metric["ok"], bool) and metric["incomplete"] is False
    assert report["passed"] is True and result.returncode == 0
    assert result.stderr == ""  # no progress bar when not a TTY


def test_record_writes_a_rerun_file_with_the_series(rigid_body_json) -> None:
    """--record FILE.rrd writes a recording readable by rerun's own reader."""
    from rerun.chunk import RrdReader

    _, record = rigid_body_json
    summary = RrdReader(record).store().summary()
    assert "rigid_body/task-dynamics/error" in summary and "sim_time" in summary


def test_table_output_and_failure_exit_code() -> None:
    """A too-short run cannot settle: the table shows FAIL and the exit code is 1."""
    result = interact("run", "core-rigid-body", "--duration", "0.4")
    assert result.returncode == 1
    assert "metric" in result.stdout and "FAIL" in result.stdout


@pytest.mark.parametrize("args", [("run", "no-such-scenario"), ("run", "core-point-mass", "--duration", "-1"), ("run", "core-point-mass", "--record", "x.txt"), ("run", "core-point-mass", "--plot", "x.txt"), ("bench", "nope")])
def test_usage_errors_exit_2(args) -> None:
    """Unknown names and bad options are usage errors (exit 2) with a message."""
    result = interact(*args)
    assert result.returncode == 2
    assert "Error" in result.stderr


def test_bench_json_contract() -> None:
    """`interact bench --json` prints {"benchmarks": {NAME: {median_us, p99_us, n}}, "ratios_to_baseline": {NAME: ratio}},
    the controller ticks' medians over baseline.osc_step's of the same run."""
    result = interact("bench", "--json", "-n", "200")
    assert result.returncode == 0
    printed = json.loads(result.stdout)
    benchmarks, ratios = printed["benchmarks"], printed["ratios_to_baseline"]
    assert "core.impedance6d" in benchmarks and "core.admittance6d" in benchmarks and "baseline.osc_step" in benchmarks
    for entry in benchmarks.values():
        assert set(entry) == {"median_us", "p99_us", "n"} and entry["n"] == 200 and 0 < entry["median_us"] <= entry["p99_us"]
    assert set(ratios) == {"arm.step", "arm.nullspace_step", "hex.step"}
    for name, ratio in ratios.items():
        assert ratio == pytest.approx(benchmarks[name]["median_us"] / benchmarks["baseline.osc_step"]["median_us"])


def test_registry_names_the_report_and_saves_a_partial_recording(tmp_path) -> None:
    """A registered run gets a report named as registered, and its recording is saved even when it raises."""
    from rerun.chunk import RrdReader

    from sims import scenarios as registry
    from sims.tooling.recording import Recorder

    def fails_midway(options: registry.RunOptions, report) -> None:
        assert report.scenario == "fails-midway" and report.metrics == []
        options.recorder.log("partial/sample", 0.0, 1.0)
        raise RuntimeError("midway")

    record = tmp_path / "partial.rrd"
    with pytest.raises(RuntimeError, match="midway"):
        registry.make_scenario("fails-midway", "logs one sample, then raises", fails_midway).run(registry.RunOptions(recorder=Recorder(record)))
    assert "partial/sample" in RrdReader(record).store().summary()


CUT_SHORT = [("hex-hover-tilted", "2"), ("hex-saturation", "0.9"), ("hex-admittance", "0.3"), ("arm-computed-torque", "0.05")] + [
    (scenario, "0.3")
    for scenario in (
        "arm-wipe", "arm-force", "arm-compliance", "arm-impedance", "core-rigid-body", "core-point-mass", "hex-rotor-failure",
        "hex-pose-tracking", "hex-impedance", "hex-wall-contact", "arm-nullspace-track", "arm-impedance-learning", "arm-nullspace-push",
        "arm-admittance", "arm-fast-tracking", "arm-stiff-contact", "hex-gust", "arm-variable-stiffness", "arm-stiff-admittance",
        "arm-delayed-contact", "hex-variable-impedance", "arm-zenoh-admittance",
        "hex-mavlink-wall",
    )
]  # fmt: skip


CUT_SHORT_IN_PROCESS = {
    "arm-admittance-payload", "arm-ft-calibration", "arm-ft-inertial", "arm-ft-rebias", "arm-payload-pickup",  # test_arm_ft_scenarios
    "hex-probe-ft",  # test_hexarotor_ft_scenarios
    "arm-zenoh-delay",  # test_zenoh_delay_scenario: its figures from runs cut short (six process pairs are too slow here)
}  # fmt: skip
"""Scenarios whose cut-short run is tested in their own test module, in-process."""


def test_every_registered_scenario_is_tried_cut_short() -> None:
    from sims.scenarios import all_scenarios

    assert set(all_scenarios()) == {scenario for scenario, _ in CUT_SHORT} | CUT_SHORT_IN_PROCESS


@pytest.mark.parametrize(("scenario", "duration"), CUT_SHORT)
def test_a_run_cut_short_before_its_events_is_incomplete_not_passed(scenario: str, duration: str) -> None:
    """A duration shorter than the scenario's events: not passed, incomplete, the empty windows' metrics
    without a value (in-process: the JSON form of the same report is the next test's)."""
    from sims.scenarios import RunOptions, get

    report = get(scenario).run(RunOptions(duration=float(duration)))
    assert not report.passed and report.incomplete
    assert any(metric.incomplete and not math.isfinite(metric.value) and not metric.ok for metric in report.metrics)


def test_a_run_cut_short_says_so_in_its_json() -> None:
    """`interact run --duration` too short: "passed" false, "incomplete" true, the empty windows' metrics null and incomplete."""
    report = json.loads(interact("run", "hex-saturation", "--duration", "0.9", "--json").stdout)
    assert report["passed"] is False and report["incomplete"] is True
    assert any(metric["incomplete"] and metric["value"] is None and not metric["ok"] for metric in report["metrics"].values())
