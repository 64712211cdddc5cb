"""Exceptions raised by vrheo.

Every error that a user can provoke carries a message naming the offending
quantity, its value and what is allowed, so that a driver (the CLI) can print it
and exit with code 2.
"""

from __future__ import annotations


class VrheoError(Exception):
    """Base class of all vrheo errors."""


class ConfigError(VrheoError, ValueError):
    """A parameter or input file is invalid (bad key, value out of range, ...)."""

    def __init__(self, key: str, value: object, allowed: str) -> None:
        self.key = key
        self.value = value
        self.allowed = allowed
        super().__init__(f"{key} = {value!r} is not allowed: {allowed}")


class SimulationUnstable(VrheoError, RuntimeError):
    """The integration went wrong (NaN, too large a displacement, bad density)."""


class NeighborOverflow(VrheoError, RuntimeError):
    """A neighbour structure ran out of capacity; Python reallocates and retries."""
