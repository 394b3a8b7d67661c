"""Sweep throughput: cases per second, and where the time of a case goes.

Two sweeps at the paper's resolution (accuracy "balanced"):

* ``E_lens``: the baseline with lens.E varied (homogeneous eye: one mesh and one unit-modulus
  factorization per worker, reused by every case);
* ``shapes``: 4 eyes x 3 lenses (four meshes and factorizations).

each run in-process (0 workers), on 1 and 2 local worker processes and on a Dask LocalCluster
of 2 processes, into a fresh folder (nothing skipped). Wall time includes starting the workers.
Outputs per case (see OUTPUTS): the scene defaults (surface-strip stresses, fields, VTU), no
strip, or lean (no strip, fields or VTU).

    PYTHONPATH=python python bench/sweep_throughput.py [--n-E 40] [--out bench/sweep_throughput.md]
"""
from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

from eyelens.scene import Scene
from eyelens.sweep import Sweep, executor_for, run_sweep

STAGES = ("mesh", "assembly", "factorization", "lens", "eye_solve", "spline", "stresses", "strip")


OUTPUTS = {  # what each case writes besides summary.json and the profiles
    "full": {},                                                      # scene defaults: strip, fields, VTU
    "no-strip": {"output": {"strip": False}},                        # fields and VTU, no strip stresses
    "lean": {"output": {"strip": False, "fields": False, "vtu": False}},
}


def sweeps(n_E: int, outputs: str):
    base = Scene({"accuracy": "balanced", **OUTPUTS[outputs]})
    E = Sweep.build(base, grid={"lens.E": {"logspace": [0.1, 2.0, n_E]}})
    shapes = Sweep.build(base, grid={"eye.shape": ["flat_cornea", "average", "steep_cornea", "flat_sclera"],
                                     "lens.shape": ["flat", "average", "steep"]})
    return {"E_lens": E, "shapes": shapes}


def run(sweep: Sweep, config: str):
    with tempfile.TemporaryDirectory(prefix="eyelens-bench-") as d:
        t0 = time.perf_counter()
        if config == "dask-2":
            with executor_for("local", 2) as lanes:
                t_start = time.perf_counter() - t0
                r = run_sweep(sweep, d, executor=lanes, progress=False)
        else:
            t_start = 0.0
            if config == "local-0":  # in this process: start cold, like a new worker
                from eyelens.pipeline import clear_caches

                clear_caches()
            r = run_sweep(sweep, d, workers=int(config.split("-")[1]), progress=False)
        wall = time.perf_counter() - t0
    return wall, t_start, r.rows


def breakdown(rows) -> dict:
    ok = [r for r in rows if r["status"] != "failed"]
    mean = {s: statistics.fmean(r.get(f"stages_s.{s}", 0.0) or 0.0 for r in ok) for s in STAGES}
    mean["solve (wall_s)"] = statistics.fmean(r["wall_s"] for r in ok)
    mean["case (time_s)"] = statistics.fmean(r["time_s"] for r in ok)
    mean["save etc. (time_s - wall_s)"] = mean["case (time_s)"] - mean["solve (wall_s)"]
    mean["iterations"] = statistics.fmean(r.get("iterations", 0) for r in ok)
    return mean


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n-E", type=int, default=40, help="cases of the E_lens sweep (default: %(default)s)")
    ap.add_argument("--configs", nargs="+", default=["local-0", "local-1", "local-2", "dask-2"])
    ap.add_argument("--outputs", nargs="+", default=list(OUTPUTS), choices=list(OUTPUTS))
    ap.add_argument("--out", help="also write the Markdown here")
    a = ap.parse_args(argv)
    lines = ["| sweep | outputs | executor | cases | failed | wall [s] | of which cluster start [s] | cases/s |",
             "|---|---|---|---|---|---|---|---|"]
    details = []
    for outputs in a.outputs:
        for name, sw in sweeps(a.n_E, outputs).items():
            for config in a.configs:
                wall, t_start, rows = run(sw, config)
                failed = sum(r["status"] == "failed" for r in rows)
                lines.append(f"| {name} | {outputs} | {config} | {len(rows)} | {failed} | {wall:.2f} | "
                             f"{t_start:.2f} | {len(rows) / wall:.2f} |")
                print(lines[-1], file=sys.stderr, flush=True)
                if config == "local-0":
                    details.append((name, outputs, breakdown(rows)))
    if not details:
        details.append(("-", "-", {}))
    lines += ["", "Mean time per case in-process (local-0), seconds:", "",
              "| sweep | outputs | " + " | ".join(details[0][2]) + " |", "|---" * (2 + len(details[0][2])) + "|"]
    for name, outputs, m in details:
        lines.append(f"| {name} | {outputs} | " + " | ".join(f"{v:.4f}" for v in m.values()) + " |")
    text = "\n".join(lines) + "\n"
    print(text)
    if a.out:
        Path(a.out).write_text(text)


if __name__ == "__main__":
    main()
