"""Allow ``python -m cosim``."""

from cosim.cli import run

run()
