"""The progress line of a sweep on stderr (cases, and the check of the case folders of a resumed
sweep): redrawn in a terminal, every 5 s otherwise."""
from __future__ import annotations

import sys
import time


class Progress:
    """A one-line progress report on stderr: done, failed, rate and time left."""

    def __init__(self, total: int, skipped: int, stream=None, enabled: bool = True):
        self.total, self.skipped = total, skipped
        self.done = self.failed = 0
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.tty = getattr(self.stream, "isatty", lambda: False)()
        self.t0 = time.perf_counter()
        self._last = -1e9

    def line(self) -> str:
        el = time.perf_counter() - self.t0
        n = self.skipped + self.done
        rate = self.done / el if el > 0 else 0.0
        left = self.total - n
        eta = "nothing" if left == 0 else (_hms(left / rate) if rate > 0 else "?")
        return (f"sweep: {n}/{self.total} done ({self.skipped} earlier), {self.failed} failed, "
                f"{rate:.2f} cases/s, {_hms(el)} elapsed, {eta} left")

    def update(self, ok: bool, force: bool = False):
        self.done += 1
        self.failed += 0 if ok else 1
        self.draw(force)

    def draw(self, force: bool = False):
        if not self.enabled:
            return
        now = time.perf_counter()
        every = 0.2 if self.tty else 5.0
        if not force and now - self._last < every:
            return
        self._last = now
        end = "\r" if self.tty else "\n"
        self.stream.write(self.line().ljust(100 if self.tty else 0) + end)
        self.stream.flush()

    def close(self):
        if self.enabled:
            self._last = -1e9
            self.draw(force=True)
            if self.tty:
                self.stream.write("\n")


class CheckProgress(Progress):
    """Progress of reading the case folders of a resumed sweep, shown once it takes longer than
    ``QUIET_S``: every file's checksum is verified, about 4 ms per case of 2.7 MB (scene defaults)
    and 0.3 ms per rigid-eye case (measured: docs/sweeps.md)."""

    QUIET_S = 2.0

    def __init__(self, total: int, enabled: bool = True):
        super().__init__(total, 0, enabled=enabled)
        self._shown = False

    def line(self) -> str:
        return f"sweep: checking case folders: {self.done}/{self.total}, {_hms(time.perf_counter() - self.t0)} elapsed"

    def draw(self, force: bool = False):
        if self._shown or time.perf_counter() - self.t0 >= self.QUIET_S:
            self._shown = True
            super().draw(force)


def _hms(s: float) -> str:
    s = int(round(s))
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}"
