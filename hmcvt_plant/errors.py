"""Errors raised by the HM0 start-up plant library."""

__all__ = ["ParameterError", "PlantError"]


class PlantError(ValueError):
    """A bad plant input, a bad state or a failed plant step (e.g. engine stall)."""


class ParameterError(PlantError):
    """A plant parameter outside its allowed range (also a ``ValueError``)."""
