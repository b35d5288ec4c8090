"""An ``hmcvt`` process under test: started in its own session, its output read as it comes."""

import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

__all__ = ["HmcvtProcess", "command_line"]


def command_line() -> list[str]:
    """Return the installed ``hmcvt`` script beside this Python, else ``python -m cosim``."""
    script = Path(sys.executable).with_name("hmcvt")
    return [str(script)] if script.is_file() else [sys.executable, "-m", "cosim"]


class HmcvtProcess:
    """``hmcvt argv...`` running in a new session (a terminal's Ctrl-C reaches its group)."""

    def __init__(self, argv: list[str], cwd: Path, env: dict[str, str] | None = None) -> None:
        self.proc = subprocess.Popen(
            [*command_line(), *argv],
            cwd=cwd,
            env={**os.environ, **(env or {})},
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            start_new_session=True,
        )
        self.out: list[str] = []
        self.err: list[str] = []
        self._readers = [
            threading.Thread(target=self._read, args=(stream, lines), daemon=True)
            for stream, lines in ((self.proc.stdout, self.out), (self.proc.stderr, self.err))
        ]
        for reader in self._readers:
            reader.start()

    @staticmethod
    def _read(stream, lines: list[str]) -> None:
        for line in stream:
            lines.append(line.rstrip("\n"))

    def wait_for(self, condition: Callable[[], bool], timeout_s: float = 120.0) -> bool:
        """Poll ``condition`` until it holds (True) or the process ended or time ran out."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and self.proc.poll() is None:
            if condition():
                return True
            time.sleep(0.002)
        return False

    def importing(self) -> bool:
        """Whether the process has loaded numpy: it is importing the command line."""
        try:
            return "_multiarray_umath" in Path(f"/proc/{self.proc.pid}/maps").read_text()
        except OSError:
            return False

    def children(self) -> list[int]:
        """Return the process ids of its child processes."""
        found = []
        for task in Path(f"/proc/{self.proc.pid}/task").glob("*"):
            try:
                found += [int(p) for p in (task / "children").read_text().split()]
            except OSError:
                continue
        return found

    def ctrl_c(self) -> None:
        """Send SIGINT to its whole process group, as a terminal's Ctrl-C does."""
        os.killpg(self.proc.pid, signal.SIGINT)

    def finish(self, timeout_s: float = 120.0) -> int:
        """Wait for the end; return the exit status (all output read)."""
        status = self.proc.wait(timeout=timeout_s)
        for reader in self._readers:
            reader.join(timeout=10)
        return status

    def session_left(self) -> list[int]:
        """Return the processes still in its session (its workers, if any outlived it)."""
        left = []
        for stat in Path("/proc").glob("[0-9]*/stat"):
            try:
                fields = stat.read_text().rpartition(")")[2].split()
            except OSError:
                continue
            if int(fields[3]) == self.proc.pid:  # field 6 of stat: the session id
                left.append(int(stat.parent.name))
        return left
