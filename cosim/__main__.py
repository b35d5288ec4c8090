"""The ``hmcvt`` command and ``python -m cosim``: Ctrl-C at any moment exits 130, one line.

The command line and everything it imports load inside the guard below, so a Ctrl-C while
they are imported ends like any other (:func:`cosim.cli.main.main` handles the rest).
"""

import signal
import sys

__all__ = ["main"]


def main() -> int:
    """Run ``hmcvt`` with the process's arguments; return the exit status."""
    status = 130
    try:
        try:
            # lazy: start-up time (a Ctrl-C while the command line loads ends in this guard)
            from cosim.cli.main import main as run

            status = run()
        finally:  # done: a Ctrl-C while the interpreter exits changes nothing
            signal.signal(signal.SIGINT, signal.SIG_IGN)
    except KeyboardInterrupt:
        print("hmcvt: interrupted", file=sys.stderr)
        status = 130
    return status


if __name__ == "__main__":
    sys.exit(main())
