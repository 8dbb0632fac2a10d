"""The rooms inside ``sims`` import downward only, and nothing but the CLI imports a scenario.

Rank (see :mod:`sims`): tooling < plants < rigs < {vehicle, bridges, servers} < {scenarios,
benchmarks, viewer} < cli. The three rooms of rank 3 do not import each other.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import sims

SIMS = Path(sims.__file__).resolve().parent
RANK = {"tooling": 0, "plants": 1, "rigs": 2, "vehicle": 3, "bridges": 3, "servers": 3, "scenarios": 4, "benchmarks": 4, "viewer": 4, "cli": 5}


def room_of(module: str) -> str | None:
    """The room of a dotted module name inside ``sims`` (``sims.rigs.arm`` → ``rigs``), None outside."""
    parts = module.split(".")
    if parts[0] != "sims" or len(parts) < 2:
        return None
    return parts[1]


def imported_modules(source: str, module: str) -> set[str]:
    """Every absolute module name ``source`` (the text of ``module``) imports, relative imports resolved."""
    names: set[str] = set()
    package = module.rsplit(".", 1)[0]
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package.split(".")[: len(package.split(".")) - node.level + 1] + ([base] if base else []))
            names.add(base)
            names.update(f"{base}.{alias.name}" for alias in node.names)  # `from sims import scenarios`
    return names


def violations(module: str, source: str) -> list[str]:
    """The imports of ``module`` that break the rank: upward, sideways at rank 3, or of a scenario."""
    own = room_of(module)
    if own is None or own not in RANK:
        return []
    found = []
    for name in sorted(imported_modules(source, module)):
        other = room_of(name)
        if other is None or other == own or other not in RANK:
            continue
        if RANK[other] > RANK[own]:
            found.append(f"{module} imports {name} (rank {RANK[other]} > {RANK[own]})")
        elif RANK[other] == RANK[own]:
            found.append(f"{module} imports {name} (sideways: {own} and {other} share rank {RANK[own]})")
        elif other == "scenarios" and own != "cli":
            found.append(f"{module} imports the scenario module {name}")
    return found


def sims_modules() -> list[tuple[str, str]]:
    modules = []
    for path in sorted(SIMS.rglob("*.py")):
        relative = path.relative_to(SIMS.parent).with_suffix("")
        parts = relative.parts[:-1] if relative.name == "__init__" else relative.parts
        modules.append((".".join(parts), path.read_text()))
    return modules


def test_every_module_lives_in_a_room() -> None:
    """No loose module: everything in sims/ but its __init__ is in one of the ranked rooms."""
    loose = [module for module, _ in sims_modules() if module != "sims" and room_of(module) not in RANK]
    assert not loose, f"modules outside the rooms {sorted(RANK)}: {loose}"


@pytest.mark.parametrize("room", sorted(RANK))
def test_room_imports_only_lower_rooms(room: str) -> None:
    """No module imports a room of its own rank or above (but its own room), nor a scenario."""
    found = [v for module, source in sims_modules() if room_of(module) == room for v in violations(module, source)]
    assert not found, "\n".join(found)


@pytest.mark.parametrize(
    ("module", "source", "expected"),
    [
        ("sims.plants.arm", "from sims.rigs.tunings import ARM_PERIOD", "rank 2 > 1"),
        ("sims.servers.hex_plant", "from sims.scenarios.hexarotor import FlightLoop", "rank 4 > 3"),
        ("sims.vehicle.stand_in", "from sims.bridges import px4", "sideways"),
        ("sims.bridges.px4", "import sims.servers.plant_server", "sideways"),
        ("sims.tooling.report", "from ..plants import arm", "rank 1 > 0"),
        ("sims.rigs.arm", "from sims import scenarios", "rank 4 > 2"),
        ("sims.viewer", "from sims.scenarios.arm import impedance_pulse", "sideways"),
    ],
)
def test_planted_bad_imports_are_caught(module: str, source: str, expected: str) -> None:
    """The checker itself fails on an upward, a sideways and a relative upward import."""
    found = violations(module, source)
    assert found and expected in found[0], found


def test_allowed_imports_pass() -> None:
    """Downward imports, own-room imports and the CLI's scenario registry are allowed."""
    assert violations("sims.scenarios.arm", "from sims.rigs.arm import TorqueLoop\nfrom sims.scenarios import register") == []
    assert violations("sims.cli", "from sims import scenarios as registry") == []
    assert violations("sims.servers.hex_plant", "from sims.rigs.hexarotor import FlightLoop\nfrom sims.tooling.ports import free_port") == []
