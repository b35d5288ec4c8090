"""Errors raised while building the FMUs."""

__all__ = ["FmuBuildError"]


class FmuBuildError(ValueError):
    """The sources cannot be packed into a self-contained FMU (e.g. a scipy import)."""
