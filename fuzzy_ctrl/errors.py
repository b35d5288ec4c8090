"""Errors raised by the fuzzy start controller library."""

__all__ = ["ControllerError", "FisFormatError", "ParameterError"]


class ControllerError(ValueError):
    """A bad controller input or a bad fuzzy-system definition."""


class ParameterError(ControllerError):
    """A controller parameter outside its allowed range."""


class FisFormatError(ControllerError):
    """A ``.fis`` or FCL text that cannot be read."""
