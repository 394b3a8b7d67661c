"""Sweep throughput against its floor: cases per second of a sweep, and of the same scenes solved
warm in this process (a worker can do no better than one warm solve per case).

The sweep: ``E_lens``, the baseline at the paper's resolution (accuracy "balanced", 2,848
vertices) with lens.E varied over N cases (homogeneous eye: one mesh and one unit-modulus
factorization per worker, reused by every case). Optionally ``shapes``, 4 eyes x 3 lenses.

Executors: ``local-0`` (this process), ``local-2`` (2 spawned worker processes; their start,
meshing and factorization are in the wall time), ``dask-2`` (a Dask LocalCluster of 2 processes
that return each case to this process, which commits it) and ``dask-2-shared`` (the same
cluster, workers writing the case folders: a shared file system). The cluster starts once; it
is restarted before each run (cold caches, as a new cluster), outside the wall time.

Outputs per case (OUTPUTS): ``summary`` (the lean scene, and ``case_files = "summary"``: only
summary.json per case), ``lean`` (no strip stresses, fields or VTU), ``no-vtu`` (the scene's
defaults but the VTU: strip stresses, fields in the NPZ), ``full`` (the scene's defaults).

Measured in rounds: in each round the floor (the median of 30 warm solves of the sweep's first
scenes, per outputs) is taken, then every (outputs, executor) runs once in a shuffled order.
Each row gives min and median over the rounds of cases/s and of the ratio to the floor taken in
the same round, W / t_warm for W workers (1 in-process). On a machine shared with other work
the workers compete with it, so the ratios are lower bounds of what the sweep would do alone.

    PYTHONPATH=python python bench/sweep_throughput.py [--n-E 100] [--rounds 3] [--out FILE.md]
"""
from __future__ import annotations

import argparse
import os
import random
import statistics
import sys
import tempfile
import time
from pathlib import Path

from eyelens.scene import Scene
from eyelens.sweep import Sweep, dask_lanes, run_sweep

LEAN = {"output": {"strip": False, "fields": False, "vtu": False}}
OUTPUTS = {  # outputs name -> (scene keys, case_files)
    "summary": (LEAN, "summary"),
    "lean": (LEAN, "result"),
    "no-vtu": ({"output": {"vtu": False}}, "result"),
    "full": ({}, "result"),
}
EXECUTORS = {"local-0": 1, "local-2": 2, "dask-2": 2, "dask-2-shared": 2}  # name -> workers


def sweeps(n_E: int, outputs: str, shapes: bool) -> dict[str, Sweep]:
    keys, files = OUTPUTS[outputs]
    base = Scene({"accuracy": "balanced", **keys})
    out = {"E_lens": Sweep.build(base, grid={"lens.E": {"logspace": [0.1, 2.0, n_E]}}, case_files=files)}
    if shapes:
        out["shapes"] = Sweep.build(base, grid={"eye.shape": ["flat_cornea", "average", "steep_cornea", "flat_sclera"],
                                                "lens.shape": ["flat", "average", "steep"]}, case_files=files)
    return out


def warm_solve_s(sweep: Sweep, n: int = 30) -> float:
    """Median time of a warm in-process solve of the sweep's first scenes (mesh and factorization cached)."""
    from eyelens.pipeline import solve

    scenes = [Scene(c.scene) for c in sweep.cases[:n]]
    solve(scenes[0])
    times = []
    for s in scenes:
        t = time.perf_counter()
        solve(s)
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def run(sweep: Sweep, executor: str, client) -> tuple[float, list[dict]]:
    with tempfile.TemporaryDirectory(prefix="eyelens-bench-") as d:
        if executor.startswith("dask"):
            client.restart()  # cold caches, as a new cluster; not timed
            lanes = dask_lanes(client, shared_fs=executor == "dask-2-shared")
            t0 = time.perf_counter()
            r = run_sweep(sweep, Path(d) / "o", executor=lanes, progress=False)
        else:
            from eyelens.pipeline import clear_caches

            clear_caches()  # in this process: start cold, like a new worker
            t0 = time.perf_counter()
            r = run_sweep(sweep, Path(d) / "o", workers=int(executor.split("-")[1]), progress=False)
        return time.perf_counter() - t0, r.rows


def breakdown(rows, wall: float, workers: int) -> dict:
    """Mean per case, ms: the solve, the case in its worker (solve, files, commit), and the rest
    (the worker's wall time per case not spent in a case: process hops, the sweep's process)."""
    ok = [r for r in rows if r["status"] != "failed"]
    solve = statistics.fmean(r["wall_s"] for r in ok)
    case = statistics.fmean(r["time_s"] for r in ok)
    return {"solve": 1e3 * solve, "files+commit": 1e3 * (case - solve),
            "rest": 1e3 * (wall * workers / len(rows) - case)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n-E", type=int, default=100, help="cases of the E_lens sweep (default: %(default)s)")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--executors", nargs="+", default=list(EXECUTORS), choices=list(EXECUTORS))
    ap.add_argument("--outputs", nargs="+", default=list(OUTPUTS), choices=list(OUTPUTS))
    ap.add_argument("--shapes", action="store_true", help="also the 12-case shapes sweep")
    ap.add_argument("--out", help="also write the Markdown here")
    a = ap.parse_args(argv)
    client = cluster = None
    if any(e.startswith("dask") for e in a.executors):
        from distributed import Client, LocalCluster

        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)
    results: dict[tuple, list] = {}
    try:
        for rnd in range(a.rounds):
            floors = {o: warm_solve_s(sweeps(a.n_E, o, False)["E_lens"]) for o in a.outputs}
            jobs = [(o, name, e) for o in a.outputs for name in sweeps(a.n_E, o, a.shapes) for e in a.executors]
            random.Random(rnd).shuffle(jobs)
            for o, name, e in jobs:
                wall, rows = run(sweeps(a.n_E, o, a.shapes)[name], e, client)
                w = EXECUTORS[e]
                rate = len(rows) / wall
                results.setdefault((name, o, e), []).append(
                    (rate, rate / (w / floors[o]), floors[o], breakdown(rows, wall, w),
                     sum(r["status"] == "failed" for r in rows)))
                print(f"round {rnd}: {name} {o} {e}: {rate:.1f} cases/s, floor {w / floors[o]:.1f}",
                      file=sys.stderr, flush=True)
    finally:
        if client is not None:
            client.close()
            cluster.close()
    text = report(results, a)
    print(text)
    if a.out:
        Path(a.out).write_text(text)


def report(results: dict, a) -> str:
    def mm(xs, fmt):
        return f"{fmt.format(min(xs))} / {fmt.format(statistics.median(xs))}"

    lines = [f"{a.rounds} rounds, {os.cpu_count()} cores; min / median over the rounds.", "",
             "| sweep | outputs | executor | cases/s | ratio to the floor | warm solve [ms] | "
             "solve / files+commit / rest per case [ms] (medians) | failed |",
             "|---|---|---|---|---|---|---|---|"]
    for (name, o, e), rs in sorted(results.items(), key=lambda kv: (kv[0][0], list(OUTPUTS).index(kv[0][1]),
                                                                   list(EXECUTORS).index(kv[0][2]))):
        rate, ratio, floor, bd, failed = zip(*rs)
        parts = " / ".join(f"{statistics.median(b[k] for b in bd):.1f}" for k in bd[0])
        lines.append(f"| {name} | {o} | {e} | {mm(rate, '{:.1f}')} | {mm(ratio, '{:.2f}')} | "
                     f"{mm([1e3 * f for f in floor], '{:.1f}')} | {parts} | {sum(failed)} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    main()
