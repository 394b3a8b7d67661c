"""Progress bars on stderr, the same for sweeps, ``eyelens fit`` and ``eyelens paper`` (tqdm).

Where a line can be redrawn (a terminal, a Jupyter notebook) the bar is redrawn in place, at
most every 0.1 s (tqdm's default). Anywhere else (a CI log, a file) a carriage return does not
redraw, it piles up: there the bar writes one plain line at most every :data:`LOG_EVERY_S`
seconds and one at the end, nothing else. ``enabled=False`` (``--quiet``) shows nothing.
"""
from __future__ import annotations

import sys
import time
from contextlib import contextmanager

from tqdm import tqdm

LOG_EVERY_S = 10.0  # a CI log of a one-hour sweep gets ~360 lines, not 36,000 redraws


def bar(total: int, desc: str, *, unit: str = "case", enabled: bool = True, stream=None,
        initial: int = 0, delay: float = 0.0, postfix: str | None = None) -> tqdm:
    """A progress bar of ``total`` steps on ``stream`` (default: stderr); ``initial`` steps done
    before it started (a resumed sweep); shown only once ``delay`` seconds have passed."""
    stream = stream if stream is not None else sys.stderr
    redraw = redraws(stream)
    b = tqdm(total=total, desc=desc, unit=unit, initial=initial, delay=delay, disable=not enabled, postfix=postfix,
                file=stream if redraw else _Lines(stream), dynamic_ncols=redraw,
                mininterval=0.1 if redraw else LOG_EVERY_S, ascii=None if redraw else True)
    b.redraws = redraw
    return b


def tick(b: tqdm):
    """Redraw ``b`` if its interval has passed (its elapsed time moves while no step ends)."""
    now = time.time()  # tqdm's clock
    if not b.disable and now - b.last_print_t >= b.mininterval and now >= b.start_t + b.delay:
        b.refresh()


@contextmanager
def above(b: tqdm):
    """``with above(b): print(...)``: in a terminal the bar is cleared first and drawn again
    after, so the two do not mix; in a log the line simply comes next."""
    if b.disable or not b.redraws:
        yield
        return
    b.clear()
    try:
        yield
    finally:
        b.refresh()


def redraws(stream) -> bool:
    """Whether ``stream`` redraws a line on a carriage return: a terminal, or a notebook's stderr
    (ipykernel's stream, which says it is no terminal but renders ``\\r`` in place)."""
    if getattr(stream, "isatty", lambda: False)():
        return True
    return type(stream).__module__.startswith("ipykernel")


class _Lines:
    """The stream tqdm writes to where nothing can be redrawn: each status it draws becomes one
    line; the carriage returns and the blanks that would overwrite the last status are dropped,
    and so is a status equal to the last (tqdm draws the last one again when it closes)."""

    def __init__(self, stream):
        self.stream = stream
        self.last = None

    def write(self, s: str):
        text = s.replace("\r", "").rstrip()
        if text and text != self.last:
            self.stream.write(text + "\n")
            self.last = text

    def flush(self):
        self.stream.flush()
