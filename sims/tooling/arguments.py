"""Command-line argument types that check values, not only types: every bad argument is one line and
exit 2 before anything starts (no traceback, no run whose results are then lost).

* :class:`FiniteFloat`: a float in a range that is also finite (click's ``FloatRange`` lets
  ``nan`` and ``inf`` through: every comparison with NaN is false).
* :class:`MavlinkAddress`: a pymavlink network connection string, ``udpin|udpout|udp|tcp|tcpin:HOST:PORT``.
* :class:`ZenohLocator`: a Zenoh endpoint locator, ``PROTOCOL/HOST:PORT`` (PROTOCOL one of Zenoh's
  network transports), with Zenoh's optional ``?metadata`` and ``#config`` suffixes.
* :class:`OutputFile`: a file to write at the end of a run, with a required suffix, in a folder that
  exists and can be written now.
* :class:`RerunViewerAddress`: a rerun viewer's gRPC proxy, ``PORT``, ``HOST:PORT`` or
  ``rerun+http://HOST:PORT/proxy``, given back as the URL.
* :class:`RerunTarget`: where a server's recording goes: an ``.rrd`` file (:class:`OutputFile`) or a
  viewer (:class:`RerunViewerAddress`).
"""

from __future__ import annotations

import ipaddress
import math
import os
import re
from pathlib import Path
from urllib.parse import urlsplit

import click

_HOST = re.compile(r"^(?=.{1,253}$)[A-Za-z0-9_]([A-Za-z0-9_.-]*[A-Za-z0-9_])?$")


def _host_port(text: str) -> tuple[str, int] | None:
    """(host, port) of ``HOST:PORT`` (``[v6]:PORT`` for IPv6 literals), or None if it is not one."""
    host, separator, port = text.rpartition(":")
    if not separator or not port.isdigit() or not 0 <= int(port) <= 65535:
        return None
    if host.startswith("[") and host.endswith("]"):
        try:
            ipaddress.IPv6Address(host[1:-1])
        except ValueError:
            return None
        return host, int(port)
    return (host, int(port)) if _HOST.match(host) else None


class FiniteFloat(click.FloatRange):
    """A finite float within ``[min, max]`` (``min_open``/``max_open`` as click's ``FloatRange``)."""

    name = "finite float"

    def convert(self, value, param, ctx):
        number = super().convert(value, param, ctx)
        if not math.isfinite(number):
            self.fail(f"{value!r} is not a finite number.", param, ctx)
        return number


class MavlinkAddress(click.ParamType):
    """A pymavlink network connection string: ``udpin:HOST:PORT`` (listen), ``udpout:HOST:PORT``,
    ``udp:HOST:PORT`` (= udpin), ``tcp:HOST:PORT`` (connect), ``tcpin:HOST:PORT`` (listen).

    A simulated vehicle has no serial port: device paths are refused here rather than by pyserial.
    """

    name = "mavlink address"
    SCHEMES = ("udpin", "udpout", "udp", "tcp", "tcpin")

    def convert(self, value, param, ctx):
        scheme, _, rest = str(value).partition(":")
        if scheme not in self.SCHEMES or _host_port(rest) is None:
            self.fail(f"{value!r} is not a MAVLink network address; expected SCHEME:HOST:PORT with SCHEME one of {', '.join(self.SCHEMES)} (e.g. udpin:127.0.0.1:14540)", param, ctx)
        return str(value)


class ZenohLocator(click.ParamType):
    """A Zenoh endpoint ``PROTOCOL/HOST:PORT[?metadata][#config]``, PROTOCOL a network transport
    (``unixsock-stream/PATH`` names a socket file instead)."""

    name = "zenoh locator"
    PROTOCOLS = ("tcp", "udp", "tls", "quic", "ws")

    def convert(self, value, param, ctx):
        text = str(value)
        protocol, separator, address = text.partition("/")
        address = re.split(r"[?#]", address, maxsplit=1)[0]
        if protocol == "unixsock-stream" and address:
            return text
        if not separator or protocol not in self.PROTOCOLS or _host_port(address) is None:
            self.fail(f"{text!r} is not a Zenoh locator; expected PROTOCOL/HOST:PORT with PROTOCOL one of {', '.join(self.PROTOCOLS)} (e.g. tcp/127.0.0.1:7450)", param, ctx)
        return text


class CpuList(click.ParamType):
    """Comma-separated CPU numbers of this host (``0,1``), as a frozenset."""

    name = "cpu list"

    def convert(self, value, param, ctx):
        if isinstance(value, frozenset):
            return value
        available = os.cpu_count() or 1
        try:
            cpus = frozenset(int(part) for part in str(value).split(","))
        except ValueError:
            cpus = frozenset((-1,))
        if not cpus or min(cpus) < 0 or max(cpus) >= available:
            self.fail(f"{value!r} is not a list of this host's CPUs (0 … {available - 1}, comma-separated)", param, ctx)
        return cpus


class OutputFile(click.ParamType):
    """A path to write at the end of a run: ``suffix`` required, its folder existing and writable now."""

    name = "output file"

    def __init__(self, suffix: str) -> None:
        self.suffix = suffix

    def convert(self, value, param, ctx):
        path = Path(value)
        if path.suffix != self.suffix:
            self.fail(f"expects a {self.suffix} file, got {str(value)!r}", param, ctx)
        folder = path.parent if str(path.parent) else Path(".")
        if not folder.is_dir():
            self.fail(f"folder {str(folder)!r} does not exist", param, ctx)
        if not os.access(folder, os.W_OK) or (path.exists() and not os.access(path, os.W_OK)):
            self.fail(f"{str(path)!r} cannot be written", param, ctx)
        return str(value)


class RerunViewerAddress(click.ParamType):
    """A rerun viewer's gRPC proxy: ``PORT`` (on 127.0.0.1), ``HOST:PORT`` or
    ``rerun+http://HOST:PORT/proxy`` (``rerun+https://``, ``rerun://`` likewise), converted to its URL."""

    name = "rerun viewer address"
    SCHEMES = ("rerun", "rerun+http", "rerun+https")

    def convert(self, value, param, ctx):
        text = str(value)
        if "://" in text:
            try:
                parts = urlsplit(text)
                port = parts.port
            except ValueError:
                port = None
            if parts.scheme in self.SCHEMES and parts.path in ("/proxy", "/proxy/") and parts.hostname and port and _host_port(parts.netloc) is not None:
                return text
        elif text.isdigit() and 1 <= int(text) <= 65535:
            return f"rerun+http://127.0.0.1:{int(text)}/proxy"
        elif (address := _host_port(text)) is not None and address[1] > 0:
            return f"rerun+http://{text}/proxy"
        self.fail(f"{text!r} is not a rerun viewer address; expected PORT, HOST:PORT or rerun+http://HOST:PORT/proxy (e.g. 127.0.0.1:9876)", param, ctx)


class RerunTarget(click.ParamType):
    """Where a recording goes: ``FILE.rrd`` (checked as :class:`OutputFile`) or a viewer
    (:class:`RerunViewerAddress`, given back as its URL)."""

    name = "rerun file or viewer"

    def convert(self, value, param, ctx):
        if str(value).endswith(".rrd"):
            return OutputFile(".rrd").convert(value, param, ctx)
        return RerunViewerAddress().convert(value, param, ctx)
