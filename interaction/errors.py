"""The package's exception tree: one root, errors that say what was expected and what came."""

from __future__ import annotations


class InteractionError(Exception):
    """Root of every error this package raises on purpose."""


class ShapeError(InteractionError, ValueError):
    """An array has the wrong shape, e.g. ``"twist_tool must have shape (6,), got (3,)"``."""


class GainError(InteractionError, ValueError):
    """A gain is not finite, not symmetric, or not (semi)definite where the law needs it."""


class ConfigurationError(InteractionError, ValueError):
    """Parameters that do not fit together (rates, dimensions, options)."""
