"""Progress on a terminal: a bar for work that can be counted, the seconds elapsed for work that cannot.

Owns: `ProgressBar` and `Elapsed`, both silent unless their stream is a terminal. Kept apart from
the experiment (crl/planning/experiment.py, which re-exports them) so that `crl plan`, which shows
`Elapsed` while it searches, does not import the experiment and its Q-learning.
"""

from __future__ import annotations

import sys
import threading
import time

TYPE_CHECKING = False  # typing.TYPE_CHECKING, without importing typing (~5 ms a run)
if TYPE_CHECKING:
    from typing import TextIO


class ProgressBar:
    """A one-line progress bar for `progress(done, total)` hooks; silent unless a terminal.

    >>> import io
    >>> bar = ProgressBar(io.StringIO(), "q-learning")
    >>> bar(5, 10); bar.close(); bar.stream.getvalue()
    ''
    """

    def __init__(self, stream: TextIO | None = None, label: str = "", width: int = 30):
        self.stream = sys.stdout if stream is None else stream
        self.label = label
        self.width = width
        self.enabled = bool(getattr(self.stream, "isatty", lambda: False)())
        self._shown = -1

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled or total <= 0:
            return
        percent = 100 * done // total
        if percent == self._shown:
            return
        self._shown = percent
        filled = self.width * done // total
        bar = "#" * filled + "." * (self.width - filled)
        prefix = f"{self.label} " if self.label else ""
        self.stream.write(f"\r{prefix}[{bar}] {percent:3d}% {done}/{total}")
        self.stream.flush()

    def close(self) -> None:
        if self.enabled and self._shown >= 0:
            self.stream.write("\n")
            self.stream.flush()
        self._shown = -1

    def __enter__(self) -> ProgressBar:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class Elapsed(ProgressBar):
    """`label: 12 s` on a terminal, redrawn every second from `after` seconds on, while a block runs
    whose progress cannot be counted (the search for a plan); silent unless a terminal, and the line
    is cleared when the block ends.

    >>> import io
    >>> with Elapsed(io.StringIO(), "planning") as shown:
    ...     pass
    >>> shown.stream.getvalue()
    ''
    """

    def __init__(self, stream: TextIO | None = None, label: str = "", after: float = 3.0):
        super().__init__(stream, label)
        self.after = after
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def __enter__(self) -> Elapsed:
        if self.enabled:
            self._thread = threading.Thread(target=self._show, daemon=True)
            self._thread.start()
        return self

    def _show(self) -> None:
        start = time.monotonic()
        wait = self.after
        while not self._stop.wait(wait):
            self._line = f"\r{self.label}: {time.monotonic() - start:.0f} s"
            self.stream.write(self._line)
            self.stream.flush()
            wait = 1.0

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
            self._thread = None
            if line := getattr(self, "_line", ""):
                self.stream.write("\r" + " " * len(line) + "\r")
                self.stream.flush()
