"""The progress bars of a sweep on stderr (:func:`eyelens.progress.bar`): the cases, and the
check of the case folders of a resumed sweep."""
from __future__ import annotations

from ..progress import bar, tick


class Progress:
    """Cases done (of all, those done earlier included), failed, rate and time left."""

    def __init__(self, total: int, skipped: int, stream=None, enabled: bool = True, desc: str = "sweep"):
        self.total, self.skipped = total, skipped
        self.done = self.failed = 0
        self.bar = bar(total, desc, initial=skipped, enabled=enabled, stream=stream, postfix=self._postfix_text())

    def update(self, ok: bool):
        self.done += 1
        self.failed += 0 if ok else 1
        if not ok:
            self.bar.set_postfix_str(self._postfix_text(), refresh=False)
        self.bar.update(1)

    def draw(self):
        """Redraw (the elapsed time moves while no case finishes); tqdm keeps to its interval."""
        tick(self.bar)

    def close(self):
        self.bar.close()

    def _postfix_text(self) -> str:
        return f"{self.skipped} earlier, {self.failed} failed"


class CheckProgress(Progress):
    """Reading the case folders of a resumed sweep, shown once it takes longer than ``QUIET_S``:
    every file's checksum is verified, about 4 ms per case of 2.7 MB (scene defaults) and 0.3 ms
    per rigid-eye case (measured: docs/sweeps.md)."""

    QUIET_S = 2.0

    def __init__(self, total: int, enabled: bool = True, stream=None):
        self.total, self.skipped, self.done, self.failed = total, 0, 0, 0
        self.bar = bar(total, "sweep: checking case folders", enabled=enabled, stream=stream, delay=self.QUIET_S)
