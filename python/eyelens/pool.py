"""The worker processes of eyelens (a sweep's lanes, the paper's scenarios): spawned, and gone
when the process that started them is.

Spawn, not fork: a forked child inherits locks held by the parent's threads (gmsh, BLAS) and
the parent's state; a spawned one imports what it runs by qualified name, so what it runs must
be a module-level function.
"""
from __future__ import annotations

import multiprocessing
import os
import threading
from concurrent.futures import ProcessPoolExecutor


def spawn_pool(workers: int) -> ProcessPoolExecutor:
    """A pool of ``workers`` spawned processes that exit when this process dies."""
    return ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                               initializer=_watch_parent)


def _watch_parent():
    """Worker initializer: exit when the parent process dies, so a killed sweep (or paper run)
    stops at once and no orphan goes on computing what the rerun will compute again."""
    parent = multiprocessing.parent_process()
    if parent is None:
        return

    def watch():
        parent.join()
        os._exit(1)

    threading.Thread(target=watch, daemon=True).start()
