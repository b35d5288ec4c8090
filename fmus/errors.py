"""Errors raised while building the FMUs or preparing a host for them."""

__all__ = ["FmuBuildError", "HostEnvironmentError"]


class FmuBuildError(ValueError):
    """The sources cannot be packed into a self-contained FMU (e.g. a scipy import)."""


class HostEnvironmentError(ValueError):
    """The running Python cannot serve a C host of the FMUs (e.g. no shared libpython)."""
