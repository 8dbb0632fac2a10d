"""The scenario registry: every ``interact run NAME`` is a :class:`Scenario` registered here."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from sims.tooling.progress import SILENT, Progress
from sims.tooling.recording import Recorder
from sims.tooling.report import ScenarioReport


@dataclass(frozen=True)
class RunOptions:
    """How a scenario is run: simulated duration override, recording, figure, progress."""

    duration: float | None = None
    recorder: Recorder = Recorder(None)
    progress: Progress = SILENT
    plot: Path | None = None
    """Where to write the scenario's PNG figure, for the scenarios that draw one."""


@dataclass(frozen=True)
class Scenario:
    """A named, headless experiment that returns a :class:`ScenarioReport`."""

    name: str
    description: str
    run: Callable[[RunOptions], ScenarioReport]
    in_demo: bool = False


_REGISTRY: dict[str, Scenario] = {}


def make_scenario(name: str, description: str, fill: Callable[[RunOptions, ScenarioReport], None], *, in_demo: bool = False) -> Scenario:
    """The :class:`Scenario` whose run makes the report, named ``name``, lets ``fill`` add its
    metrics, tables and notes, and saves the recording afterwards, also when ``fill`` raises (a
    partial recording still helps)."""

    def run(options: RunOptions) -> ScenarioReport:
        report = ScenarioReport(name)
        try:
            fill(options, report)
        finally:
            options.recorder.save()
        return report

    return Scenario(name, description, run, in_demo)


def register(name: str, description: str, *, in_demo: bool = False) -> Callable:
    """Decorator: register ``fill(options, report)`` under ``name`` (see :func:`make_scenario`)."""

    def decorate(fill: Callable[[RunOptions, ScenarioReport], None]) -> Callable[[RunOptions, ScenarioReport], None]:
        if name in _REGISTRY:
            raise ValueError(f"scenario {name!r} registered twice")
        _REGISTRY[name] = make_scenario(name, description, fill, in_demo=in_demo)
        return fill

    return decorate


def all_scenarios() -> dict[str, Scenario]:
    """Every registered scenario, by name (imports the scenario modules on first use)."""
    from sims.scenarios import (  # noqa: F401  (registers on import)
        arm,
        arm_delayed_contact,
        arm_ft,
        arm_passivity,
        arm_redundancy,
        arm_stiff_admittance,
        arm_zenoh,
        arm_zenoh_delay,
        core,
        hex_variable_impedance,
        hexarotor,
        hexarotor_ft,
        hexarotor_mavlink,
    )

    return dict(sorted(_REGISTRY.items()))


def get(name: str) -> Scenario:
    scenarios = all_scenarios()
    if name not in scenarios:
        raise KeyError(f"unknown scenario {name!r}; known: {', '.join(scenarios)}")
    return scenarios[name]
