"""The worker processes of eyelens (a sweep's lanes, the paper's scenarios): spawned, and gone
when the process that started them is.

Spawn, not fork: a forked child inherits locks held by the parent's threads (gmsh, BLAS) and
the parent's state; a spawned one imports what it runs by qualified name, so what it runs must
be a module-level function.

BLAS threads: a worker runs beside the others, one per core, so each uses one BLAS thread
(OpenBLAS would start one per core in every worker and oversubscribe the machine); a solve in the
main process keeps OpenBLAS's default, every core.
"""
from __future__ import annotations

import multiprocessing
import os
import threading
from concurrent.futures import ProcessPoolExecutor


def spawn_pool(workers: int) -> ProcessPoolExecutor:
    """A pool of ``workers`` spawned processes that exit when this process dies."""
    return ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                               initializer=_init_worker)


def _init_worker():
    one_blas_thread()
    _watch_parent()


def one_blas_thread():
    """Limit every BLAS and OpenMP pool loaded in this process to one thread.

    Set at run time (threadpoolctl), because a spawned worker has loaded CHOLMOD's BLAS before its
    initializer runs: importing :mod:`eyelens.pool` imports the core. bench/blas.py measures that
    this limit and ``OPENBLAS_NUM_THREADS=1`` at start give the same factorization times."""
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=1)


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
