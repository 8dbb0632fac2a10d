"""Every bad command-line argument is one line and exit 2, before anything starts (issue 14, the CLI row)."""

from __future__ import annotations

import os

import pytest
from click.testing import CliRunner

from sims.cli import main


def invoke(*args: str):
    return CliRunner().invoke(main, list(args))


def assert_refused(result, *words: str) -> None:
    """Exit 2 with a usage message naming the problem; no traceback, no report."""
    assert result.exit_code == 2, (result.exit_code, result.output, result.exception)
    assert "Traceback" not in result.output and "metric" not in result.output
    for word in words:
        assert word in result.output, result.output


@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "NaN", "1e999"])
@pytest.mark.parametrize("command", [("run", "core-point-mass", "--duration"), ("vehicle", "--max-wall-time"), ("arm-server", "--torque-deadline"), ("controller", "--law", "impedance", "--plant-timeout")])
def test_non_finite_numbers_are_refused(command, value) -> None:
    """``nan``, ``inf`` and overflowing numbers are refused where a finite one is needed (click's FloatRange lets them through)."""
    result = invoke(*command, value)
    assert_refused(result)
    assert "finite" in result.output or "range" in result.output, result.output  # -inf fails the range first


@pytest.mark.parametrize("address", ["garbage", "udpin:127.0.0.1", "udpin:127.0.0.1:99999", "/dev/ttyUSB0", "serial:COM3:57600", "udpin::14540", "tcp:bad host:5760"])
def test_malformed_mavlink_addresses_are_refused(address) -> None:
    """A vehicle address that is not SCHEME:HOST:PORT is refused (before: a traceback from pymavlink's serial import)."""
    assert_refused(invoke("vehicle", "--mavlink", address), "MAVLink network address")


@pytest.mark.parametrize("option", ["--connect", "--listen"])
@pytest.mark.parametrize("locator", ["garbage", "tcp/127.0.0.1", "tcp:127.0.0.1:7450", "carrier-pigeon/127.0.0.1:7450", "tcp/127.0.0.1:70000"])
def test_malformed_zenoh_locators_are_refused(option, locator) -> None:
    """A Zenoh locator that is not PROTOCOL/HOST:PORT is refused at once (before: the controller waited 15 s for a plant)."""
    assert_refused(invoke("controller", "--law", "impedance", option, locator), "Zenoh locator")


@pytest.mark.parametrize(
    ("option", "path", "word"),
    [
        ("--record", "{missing}/run.rrd", "does not exist"),
        ("--plot", "{missing}/figure.png", "does not exist"),
        ("--record", "{readonly}/run.rrd", "cannot be written"),
        ("--record", "{tmp}/run.txt", ".rrd"),
    ],
)
def test_output_paths_are_checked_before_the_run(tmp_path, monkeypatch, option, path, word) -> None:
    """A recording or figure that could not be written is refused before the run, not after it (results lost)."""
    readonly = tmp_path / "readonly"
    readonly.mkdir()
    real_access = os.access  # as root every folder is writable: the permission check is asked, not the file system
    monkeypatch.setattr("sims.tooling.arguments.os.access", lambda p, mode: False if str(p).startswith(str(readonly)) else real_access(p, mode))
    target = path.format(missing=tmp_path / "missing", readonly=readonly, tmp=tmp_path)
    assert_refused(invoke("run", "core-point-mass", option, target), word)
    assert not (tmp_path / "missing").exists()


@pytest.mark.parametrize("locator", ["tcp/127.0.0.1:7450", "tcp/[::1]:7450", "tls/plant.local:7447", "udp/10.0.0.2:0", "tcp/127.0.0.1:7450#iface=lo", "unixsock-stream//tmp/zenoh.sock"])
def test_well_formed_locators_pass(locator) -> None:
    """The locator check accepts what Zenoh accepts for its network transports."""
    from sims.tooling.arguments import ZenohLocator

    assert ZenohLocator().convert(locator, None, None) == locator


@pytest.mark.parametrize("address", ["udpin:127.0.0.1:14540", "udpout:localhost:14550", "tcp:127.0.0.1:5760", "tcpin:0.0.0.0:5760", "udp:[::1]:14540"])
def test_well_formed_mavlink_addresses_pass(address) -> None:
    """The address check accepts pymavlink's network connection strings."""
    from sims.tooling.arguments import MavlinkAddress

    assert MavlinkAddress().convert(address, None, None) == address


@pytest.mark.parametrize(
    ("address", "url"),
    [
        ("9876", "rerun+http://127.0.0.1:9876/proxy"),
        ("127.0.0.1:9000", "rerun+http://127.0.0.1:9000/proxy"),
        ("viewer.local:9876", "rerun+http://viewer.local:9876/proxy"),
        ("[::1]:9876", "rerun+http://[::1]:9876/proxy"),
        ("rerun+http://127.0.0.1:9876/proxy", "rerun+http://127.0.0.1:9876/proxy"),
        ("rerun+https://viewer.example:443/proxy", "rerun+https://viewer.example:443/proxy"),
    ],
)
def test_rerun_viewer_addresses_become_their_grpc_url(address, url) -> None:
    """A port, HOST:PORT or a rerun URL all name the viewer's gRPC proxy URL."""
    from sims.tooling.arguments import RerunViewerAddress

    assert RerunViewerAddress().convert(address, None, None) == url


@pytest.mark.parametrize("address", ["0", "70000", "65536", "nan", "localhost:0", "http://127.0.0.1:9876/proxy", "rerun+http://127.0.0.1/proxy", "rerun+http://127.0.0.1:9876/other", "a b:9876", "rerun+http://u:p@h:1/proxy"])
@pytest.mark.parametrize("command", [("run", "core-point-mass", "--connect"), ("arm-server", "--rerun"), ("vehicle", "--rerun")])
def test_malformed_rerun_viewer_addresses_are_refused(command, address) -> None:
    """A viewer address that is not PORT, HOST:PORT or rerun+http://HOST:PORT/proxy (port 1-65535) is refused before anything starts."""
    assert_refused(invoke(*command, address), "rerun viewer address")


def test_a_server_takes_one_rerun_file_and_one_viewer_at_most(tmp_path) -> None:
    """``--rerun`` twice with two files is one line and exit 2, and nothing is written."""
    result = invoke("hex-server", "--rerun", str(tmp_path / "a.rrd"), "--rerun", str(tmp_path / "b.rrd"))
    assert result.exit_code == 2 and "at most one .rrd file and one viewer" in result.output, result.output
    assert not list(tmp_path.iterdir())
