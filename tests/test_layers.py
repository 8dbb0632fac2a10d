"""The layers import downward only: interaction < platforms < links < sims."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import interaction

ROOT = Path(interaction.__file__).resolve().parent.parent
ORDER = ["interaction", "platforms", "links", "sims"]


def _imported_packages(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module.split(".")[0])
    return names


@pytest.mark.parametrize("layer", ORDER)
def test_layer_imports_only_lower_layers(layer: str) -> None:
    """No module of a layer imports a layer above it."""
    forbidden = set(ORDER[ORDER.index(layer) + 1 :])
    offenders = {
        str(path.relative_to(ROOT)): sorted(_imported_packages(path) & forbidden)
        for path in (ROOT / layer).rglob("*.py")
        if _imported_packages(path) & forbidden
    }
    assert not offenders, f"{layer} imports from layers above it: {offenders}"


def test_core_does_not_import_mujoco_or_links() -> None:
    """The core uses numpy, scipy and pinocchio only: no MuJoCo, no transports."""
    banned = {"mujoco", "zenoh", "pymavlink", "rerun", "click"}
    offenders = {str(p.relative_to(ROOT)): sorted(_imported_packages(p) & banned) for p in (ROOT / "interaction").rglob("*.py") if _imported_packages(p) & banned}
    assert not offenders, offenders


def test_links_know_nothing_of_mujoco() -> None:
    """Transports and codecs move the core's types; the simulator stays in sims/."""
    offenders = {str(p.relative_to(ROOT)): sorted(_imported_packages(p) & {"mujoco", "rerun"}) for p in (ROOT / "links").rglob("*.py") if _imported_packages(p) & {"mujoco", "rerun"}}
    assert not offenders, offenders
