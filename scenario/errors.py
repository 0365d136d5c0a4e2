"""The one error a scenario raises: a single line naming the key or feature at fault."""

from __future__ import annotations


class ScenarioError(ValueError):
    """A scenario file, its geometry or its plant cannot be used (message: one line)."""
