"""Sweep throughput against its floor: cases per second, and CPU time per case against the CPU
time of the same scene solved warm in-process (a worker can do no better than one warm solve
per case).

The sweep: ``E_lens``, the baseline at the paper's resolution (accuracy "balanced", 2,848
vertices) with lens.E varied over N cases (homogeneous eye: one mesh and one unit-modulus
factorization per worker, reused by every case).

Executors: ``local-0`` (in the sweep's process), ``local-2`` (2 spawned worker processes),
``dask-2`` (a Dask LocalCluster of 2 processes returning each case to the sweep's process, which
commits it: no shared file system) and ``dask-2-shared`` (workers writing the case folders).
Wall time and CPU time include starting the local workers (spawn, imports, mesh, factorization);
the Dask cluster is started before the clock starts and its workers are counted from then on.

Outputs per case (OUTPUTS): ``summary`` (the lean scene and ``case_files = "summary"``: only
summary.json per case), ``lean`` (no strip stresses, fields or VTU), ``no-vtu`` (the scene's
defaults but the VTU: strip stresses, fields in the NPZ), ``full`` (the scene's defaults).

Every run is a fresh interpreter (``--code DIR`` ... names eyelens source trees to compare, e.g.
an older commit unpacked with ``git archive COMMIT python | tar -x -C /tmp/old`` plus the built
``_core*.so``; features it lacks are left out). Runs are interleaved: in each of ``--rounds``
rounds the floor is measured, then every (code, outputs, executor) runs once in shuffled order;
each row gives min and median over the rounds. Every run has one BLAS thread (ONE_BLAS_THREAD).

* cases/s: wall time; on a machine shared with other work the workers compete with it.
* CPU per case: the CPU time of the sweep's process and its workers, per case (much less
  disturbed by other work); ``ratio`` = CPU per case / CPU of a warm solve (1 = no overhead).
* idle estimate: W / CPU per case for W workers (what the sweep would do with W cores to itself).

    PYTHONPATH=python python bench/sweep_throughput.py [--n-E 100] [--rounds 3] [--code python /tmp/old/python]
"""
from __future__ import annotations

import argparse
import inspect
import json
import os
import random
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

LEAN = {"output": {"strip": False, "fields": False, "vtu": False}}
OUTPUTS = {  # outputs name -> (scene keys, case_files)
    "summary": (LEAN, "summary"),
    "lean": (LEAN, "result"),
    "no-vtu": ({"output": {"vtu": False}}, "result"),
    "full": ({}, "result"),
}
EXECUTORS = {"local-0": 1, "local-2": 2, "dask-2": 2, "dask-2-shared": 2}  # name -> workers
# One BLAS thread per process, as a sweep worker runs: OpenBLAS (CHOLMOD's BLAS where it is
# installed) otherwise starts a thread per core, which spins on the other worker's core.
ONE_BLAS_THREAD = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


# -- one run, in its own interpreter ------------------------------------------------------------
def sweep_of(outputs: str, n: int):
    from eyelens.scene import Scene
    from eyelens.sweep import Sweep

    keys, files = OUTPUTS[outputs]
    base = Scene({"accuracy": "balanced", **keys})
    kw = {} if files == "result" else {"case_files": files}
    return Sweep.build(base, grid={"lens.E": {"logspace": [0.1, 2.0, n]}}, **kw)


def cpu_s() -> float:
    return sum(getattr(resource.getrusage(w), f) for w in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)
               for f in ("ru_utime", "ru_stime"))


def floor(outputs: str) -> dict:
    """Median wall and CPU time of a warm in-process solve of the sweep's first 30 scenes."""
    from eyelens.pipeline import solve
    from eyelens.scene import Scene

    scenes = [Scene(c.scene) for c in sweep_of(outputs, 100).cases[:30]]
    solve(scenes[0])
    wall, cpu = [], []
    for s in scenes:
        t, c = time.perf_counter(), time.process_time()
        solve(s)
        wall.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    return {"wall": statistics.median(wall), "cpu": statistics.median(cpu)}


def one(outputs: str, executor: str, n: int) -> dict:
    from eyelens.sweep import run_sweep

    sw = sweep_of(outputs, n)
    client = cluster = None
    kw = {"workers": int(executor.split("-")[1])} if executor.startswith("local") else {}
    if executor.startswith("dask"):
        from distributed import Client, LocalCluster
        from eyelens.sweep import dask_lanes

        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0")
        client = Client(cluster)
        client.wait_for_workers(2)
        returns = "shared_fs" in inspect.signature(dask_lanes).parameters
        if executor == "dask-2" and not returns:
            return {"skipped": "this eyelens has no returned cases"}
        kw = {"executor": dask_lanes(client, shared_fs=True) if returns and executor == "dask-2-shared"
              else dask_lanes(client)}
        worker_cpu0 = sum(client.run(cpu_s).values())
    with tempfile.TemporaryDirectory(prefix="eyelens-bench-") as d:
        t, c = time.perf_counter(), cpu_s()
        r = run_sweep(sw, Path(d) / "o", progress=False, **kw)
        wall, cpu = time.perf_counter() - t, cpu_s() - c
    if client is not None:
        cpu += sum(client.run(cpu_s).values()) - worker_cpu0
        client.close()
        cluster.close()
    return {"rate": len(r.rows) / wall, "cpu_per_case": cpu / len(r.rows),
            "failed": sum(x["status"] == "failed" for x in r.rows)}


# -- the driver ---------------------------------------------------------------------------------
def child(code: str, *args) -> dict:
    env = {**os.environ, **ONE_BLAS_THREAD, "PYTHONPATH": str(Path(code).resolve())}
    p = subprocess.run([sys.executable, __file__, "--child", *map(str, args)], env=env, capture_output=True,
                       text=True, cwd=tempfile.gettempdir())
    if p.returncode:
        raise RuntimeError(f"{code} {args}: {p.stderr[-3000:]}")
    return json.loads(p.stdout.strip().splitlines()[-1])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n-E", type=int, default=100, help="cases of the E_lens sweep (default: %(default)s)")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--code", nargs="+", default=[str(Path(__file__).resolve().parents[1] / "python")],
                    help="eyelens source trees to compare (default: this checkout's)")
    ap.add_argument("--executors", nargs="+", default=list(EXECUTORS), choices=list(EXECUTORS))
    ap.add_argument("--outputs", nargs="+", default=list(OUTPUTS), choices=list(OUTPUTS))
    ap.add_argument("--out", help="also write the Markdown here")
    ap.add_argument("--child", nargs="+", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.child:
        kind, *rest = a.child
        print(json.dumps(floor(*rest) if kind == "floor" else one(rest[0], rest[1], int(rest[2]))))
        return
    results: dict[tuple, list] = {}
    for rnd in range(a.rounds):
        floors = {o: child(a.code[0], "floor", o) for o in a.outputs}
        jobs = [(code, o, e) for code in a.code for o in a.outputs for e in a.executors]
        random.Random(rnd).shuffle(jobs)
        for code, o, e in jobs:
            if OUTPUTS[o][1] != "result" and code != a.code[0]:
                continue  # case_files is new: only the first tree has it
            r = child(code, "one", o, e, a.n_E)
            if "skipped" in r:
                continue
            results.setdefault((code, o, e), []).append({**r, "floor": floors[o]})
            print(f"round {rnd}: {code} {o} {e}: {r['rate']:.1f} cases/s, {1e3 * r['cpu_per_case']:.1f} ms CPU "
                  f"per case (warm solve {1e3 * floors[o]['cpu']:.1f})", file=sys.stderr, flush=True)
    text = report(results, a)
    print(text)
    if a.out:
        Path(a.out).write_text(text)


def report(results: dict, a) -> str:
    def mm(xs, fmt="{:.1f}"):
        return f"{fmt.format(min(xs))} / {fmt.format(statistics.median(xs))}"

    lines = [f"{a.n_E}-case E_lens sweep, {a.rounds} rounds, {os.cpu_count()} cores; min / median over the rounds.",
             "", "| code | outputs | executor | cases/s | CPU per case [ms] | warm solve CPU [ms] | ratio | "
             "idle estimate [cases/s] | failed |", "|---|---|---|---|---|---|---|---|---|"]
    order = {k: i for i, k in enumerate(OUTPUTS)} | {k: i for i, k in enumerate(EXECUTORS)}
    for (code, o, e), rs in sorted(results.items(), key=lambda kv: (order[kv[0][1]], order[kv[0][2]], kv[0][0])):
        cpu = [1e3 * r["cpu_per_case"] for r in rs]
        solve = [1e3 * r["floor"]["cpu"] for r in rs]
        ratio = [r["cpu_per_case"] / r["floor"]["cpu"] for r in rs]
        idle = [EXECUTORS[e] / r["cpu_per_case"] for r in rs]
        lines.append(f"| {Path(code).resolve().parent.name} | {o} | {e} | {mm([r['rate'] for r in rs])} | {mm(cpu)} | "
                     f"{mm(solve)} | {mm(ratio, '{:.2f}')} | {mm(idle)} | {sum(r['failed'] for r in rs)} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    main()
