"""Flights on real PX4 / ArduPilot SITL (issue 15, item 5): the opt-in ``sitl`` lane.

``PX4_SITL_BUILD=… ARDUPILOT_SITL_BIN=… pytest -m sitl tests/sims/test_sitl_flights.py`` (sitl/BUILD.md
builds both). The default ``addopts`` carry ``-m "not sitl"``, so the plain ``pytest`` of ``.ci/run``
deselects these even where the variables are set; a test whose build is missing is skipped. Each
flight is one ``interact sitl-flight`` child with a wall-clock bound; the children it starts (bridge,
autopilot) stop with it.
"""

from __future__ import annotations

import os
import subprocess
import time
from pathlib import Path

import pytest

from sims.tooling.processes import interact_command, last_json_line

FLIGHT_BOUND = 360.0  # [s] of wall time per flight (a PX4 hover takes ~50 s, the twist task ~25 s, the PX4 wall task 30–246 s, an ArduPilot hover ~100 s)


def _fly(autopilot: str, *arguments: str) -> dict:
    """``interact sitl-flight AUTOPILOT … --json``: its report. Whatever way it fails (a figure off target, an error
    before the report, the wall-clock bound), the message keeps what the flight said: the metric table with each
    figure, target and verdict, the autopilot's warnings (the child's stderr notes) and the tail of its output; and
    with ``$SITL_REPORTS`` set, every flight's report and output are also written there (one file per flight)."""
    command = interact_command("sitl-flight", autopilot, *arguments, "--json")
    try:
        result = subprocess.run(command, check=False, capture_output=True, text=True, timeout=FLIGHT_BOUND)
        stdout, stderr, code = result.stdout, result.stderr, result.returncode
    except subprocess.TimeoutExpired as expired:
        stdout, stderr, code = _text(expired.stdout), _text(expired.stderr), None
    _keep(autopilot, arguments, stdout, stderr, code)
    try:
        report = last_json_line(stdout)
    except RuntimeError:
        pytest.fail(f"no report (exit {code}, None: past the {FLIGHT_BOUND} s bound):\nstdout: {stdout[-3000:]}\nstderr: {stderr[-3000:]}")
    assert report["passed"] and code == 0, f"exit {code}\n{_table(report)}\nstderr: {stderr[-3000:]}"
    return report


def _text(output: bytes | str | None) -> str:
    return output.decode(errors="replace") if isinstance(output, bytes) else output or ""


def _table(report: dict) -> str:
    """The report's metrics as ``name value unit (target) verdict`` lines."""
    rows = [f"{name}: {m['value']} {m['unit']} (target {m['target']}) {'ok' if m['ok'] else 'FAIL'}" for name, m in report["metrics"].items()]
    return f"{report['scenario']}: {'PASSED' if report['passed'] else 'FAILED'}\n" + "\n".join(rows)


def _keep(autopilot: str, arguments: tuple[str, ...], stdout: str, stderr: str, code: int | None) -> None:
    """With ``$SITL_REPORTS`` set: the flight's output into a new file there."""
    folder = os.environ.get("SITL_REPORTS")
    if folder:
        Path(folder).mkdir(parents=True, exist_ok=True)
        name = f"{autopilot}{''.join('-' + a.lstrip('-') for a in arguments)}-{time.strftime('%Y%m%dT%H%M%S')}.txt"
        (Path(folder) / name).write_text(f"exit {code}\n--- stdout\n{stdout}\n--- stderr\n{stderr}\n")


def _needs(variable: str):
    return pytest.mark.skipif(not os.environ.get(variable), reason=f"{variable} does not point at a SITL build (sitl/BUILD.md)")


@pytest.mark.sitl
@pytest.mark.slow
@pytest.mark.process
@_needs("PX4_SITL_BUILD")
def test_px4_hover_holds_position_and_yaw() -> None:
    """Real PX4 on the shipped airframe: take off, hold 2 m for 30 s within 2 cm rms and 1° of yaw, no rotor saturated, no warning, land."""
    _fly("px4")


@pytest.mark.sitl
@pytest.mark.slow
@pytest.mark.process
@_needs("PX4_SITL_BUILD")
def test_px4_wall_task_holds_the_force() -> None:
    """Real PX4, the hybrid law offboard (attitude + thrust_body in contact), the bridge's realistic F/T:
    touch with 5 N, hold 10 s, slide 0.3 m, retreat, land: steady error ≤ 0.5 N, rms ≤ 0.8 N, no contact
    lost, impact ≤ 2× the set force."""
    report = _fly("px4", "--scene", "wall")
    assert report["scenario"] == "hex-px4-wall"


@pytest.mark.sitl
@pytest.mark.slow
@pytest.mark.process
@_needs("PX4_SITL_BUILD")
def test_px4_twist_is_px4_s_estimate_in_the_body_frame() -> None:
    """Real PX4 at 60° of yaw, moving 1.4 m out and back at up to 0.3 m/s: the client's body twist turned into the world
    with its own attitude is PX4's LOCAL_POSITION_NED velocity (≤ 1 mm/s rms, where a frame slip gives ~0.18 m/s), and
    against the bridge's truth it is off by at most 2 mm/s more than PX4's own estimate; what PX4's estimator is given,
    its accelerometer (HIGHRES_IMU), is the truth's specific force to ≤ 0.05 m/s² rms (sims.rigs.sitl_twist)."""
    metrics = _fly("px4", "--task", "twist")["metrics"]
    assert metrics["frame_slip_rms_m_s"]["value"] > 100 * metrics["client_vs_estimate_rms_m_s"]["value"]


@pytest.mark.sitl
@pytest.mark.slow
@pytest.mark.process
@_needs("ARDUPILOT_SITL_BIN")
def test_ardupilot_hover_holds_position_and_yaw() -> None:
    """Real ArduCopter on the shipped defaults and 6DoF mixer: the same hover and targets."""
    _fly("ardupilot")


@pytest.mark.sitl
@pytest.mark.slow
@pytest.mark.process
@_needs("ARDUPILOT_SITL_BIN")
def test_ardupilot_wall_task_holds_the_force() -> None:
    """Real ArduCopter, the hybrid law offboard (an open-loop acceleration target in contact), the bridge's realistic F/T:
    the same mission and targets as PX4's."""
    report = _fly("ardupilot", "--scene", "wall")
    assert report["scenario"] == "hex-ardupilot-wall"


@pytest.mark.parametrize("autopilot, variable", [("px4", "PX4_SITL_BUILD"), ("ardupilot", "ARDUPILOT_SITL_BIN")])
def test_a_missing_build_is_a_usage_error(autopilot: str, variable: str, tmp_path) -> None:
    """No build where the variable points: exit 2 with a one-line message naming the variable."""
    env = dict(os.environ, **{variable: str(tmp_path / "absent")})
    result = subprocess.run(interact_command("sitl-flight", autopilot), check=False, capture_output=True, text=True, timeout=60.0, env=env)
    assert result.returncode == 2
    assert variable in result.stderr.strip().splitlines()[-1]


def test_the_twist_task_is_px4_s_in_the_open_scene() -> None:
    """ArduPilot sends no ODOMETRY, and the move needs open air: both are usage errors (exit 2), before any build is looked for."""
    for arguments in (("ardupilot", "--task", "twist"), ("px4", "--task", "twist", "--scene", "wall")):
        result = subprocess.run(interact_command("sitl-flight", *arguments), check=False, capture_output=True, text=True, timeout=60.0)
        assert result.returncode == 2
        assert "twist task" in result.stderr
