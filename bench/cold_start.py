"""The cold path: one scene in a new process, against the floor of its own solve.

Interleaved in one run and repeated (``--repeat``), each measurement in a new Python process
(MPLBACKEND=Agg, the machine's load as it is), on the baseline with the default outputs, at the
balanced and the fast preset (``--presets``):

* (a) the lower bound, from the core's own timings of (b): analysis + numeric factorization,
  the triangular solves of the coupling and the lens solves;
* (b) a cold in-process solve, the mesh in the persistent mesh cache: ``eyelens.solve`` timed in
  a process that has imported eyelens (and nothing else);
* (c) the same with a geometry seen for the first time (an empty cache folder: gmsh runs);
* (d) a warm solve: a second scene (lens.E changed) in the process of (b);
* (e) the whole ``eyelens run`` process, default outputs (figures included), and with
  ``output.figures = false``;
* (f) a process that only imports eyelens and solves the same scene in-process.

The caches are temporary folders of this script, never the user's. Ratios against the
issue's targets: (b) <= 1.5 (a), (c) <= 2.5 (a), (e) <= 2 (f) with figures, <= 1.2 (f) without.

    PYTHONPATH=python python bench/cold_start.py [--repeat 5] [--out bench/results/cold_start.md]
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

BENCH = Path(__file__).resolve().parent
SRC = BENCH.parent / "python"
STAGES = ("mesh", "assembly", "factorization", "lens", "eye_solve", "spline", "stresses", "strip", "output")

CHILD = """
import json, sys, time
t0 = time.perf_counter()
import eyelens
t1 = time.perf_counter()
r = eyelens.solve({"accuracy": sys.argv[1]})
t2 = time.perf_counter()
w = eyelens.solve({"accuracy": sys.argv[1], "lens": {"E": 0.45}})
t3 = time.perf_counter()
print(json.dumps({"import_s": t1 - t0, "solve_s": t2 - t1, "warm_s": t3 - t2, "stages": r.summary["stages_s"],
                  "gmsh": "gmsh" in sys.modules, "n_dofs": r["n_dofs"]}))
"""
SOLVE_ONLY = "import sys, eyelens; eyelens.solve({'accuracy': sys.argv[1]})"


def env(cache: Path) -> dict:
    """As a user's process: bytecode cached (in a folder of this run, not beside the sources)."""
    e = {**os.environ, "PYTHONPATH": str(SRC), "EYELENS_CACHE_DIR": str(cache), "MPLBACKEND": "Agg",
         "PYTHONPYCACHEPREFIX": str(cache.parent / "pycache")}
    e.pop("PYTHONDONTWRITEBYTECODE", None)
    e.pop("EYELENS_NO_CACHE", None)
    return e


def wall(args, cache: Path) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, *args], env=env(cache), check=True, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def child(cache: Path, accuracy: str) -> dict:
    out = subprocess.run([sys.executable, "-c", CHILD, accuracy], env=env(cache), check=True, capture_output=True, text=True)
    return json.loads(out.stdout.splitlines()[-1])


def lower_bound(stages: dict) -> float:
    """(a): the core's analysis + factorization, triangular solves and lens solves of that solve."""
    return stages["factorization"] + stages["eye_solve"] + stages["lens"]


def one_round(tmp: Path, warm_cache: Path, k: int, accuracy: str) -> dict:
    """Every measurement once, in an order rotated by k (so no measurement always runs first)."""
    first = tmp / f"empty-{accuracy}-{k}"
    run = ["-m", "eyelens.cli", "run", "--quiet", "--accuracy", accuracy, "--out"]
    jobs = {
        "cached": lambda: child(warm_cache, accuracy),
        "first": lambda: child(first, accuracy),
        "run": lambda: wall([*run, str(tmp / f"run-{accuracy}-{k}")], warm_cache),
        "run_nofig": lambda: wall([*run, str(tmp / f"nofig-{accuracy}-{k}"), "--set", "output.figures=false"],
                                  warm_cache),
        "solve_process": lambda: wall(["-c", SOLVE_ONLY, accuracy], warm_cache),
    }
    names = list(jobs)
    names = names[k % len(names):] + names[:k % len(names)]
    return {n: jobs[n]() for n in names}


def measure(repeat: int, presets) -> dict[str, list[dict]]:
    """Rounds of every preset, interleaved: round k of each preset before round k + 1 of any."""
    out = {p: [] for p in presets}
    with tempfile.TemporaryDirectory(prefix="eyelens-cold-") as d:
        tmp = Path(d)
        warm_cache = tmp / "cache"
        for p in presets:
            child(warm_cache, p)  # fills the mesh cache with the preset's baseline mesh
            wall(["-m", "eyelens.cli", "run", "--quiet", "--accuracy", p, "--out", str(tmp / f"warm-{p}")],
                 warm_cache)      # and the bytecode cache with every module a run imports
        for k in range(repeat):
            for p in presets:
                out[p].append(one_round(tmp, warm_cache, k, p))
    return out


def summarize(rounds: list[dict]) -> dict:
    rows = {
        "(a) lower bound: analysis + factorization + triangular solves + lens": [lower_bound(r["cached"]["stages"]) for r in rounds],
        "(b) cold in-process solve, cached mesh": [r["cached"]["solve_s"] for r in rounds],
        "(c) cold in-process solve, geometry seen for the first time": [r["first"]["solve_s"] for r in rounds],
        "(d) warm solve (a second lens.E on the same eye)": [r["cached"]["warm_s"] for r in rounds],
        "(e) `eyelens run` process, default outputs (figures included)": [r["run"] for r in rounds],
        "(e') `eyelens run` process, `output.figures = false`": [r["run_nofig"] for r in rounds],
        "(f) process: import eyelens + solve": [r["solve_process"] for r in rounds],
    }
    rows["(b) minus its stages: imports and set-up inside the first solve"] = [
        r["cached"]["solve_s"] - sum(r["cached"]["stages"].values()) for r in rounds]
    a = rows["(a) lower bound: analysis + factorization + triangular solves + lens"]
    ratios = {  # (per-round ratios, numerator, denominator, target)
        "(b) / (a)": ([r["cached"]["solve_s"] / lower_bound(r["cached"]["stages"]) for r in rounds],
                      rows["(b) cold in-process solve, cached mesh"], a, 1.5),
        "(c) / (a)": ([r["first"]["solve_s"] / lower_bound(r["first"]["stages"]) for r in rounds],
                      rows["(c) cold in-process solve, geometry seen for the first time"], a, 2.5),
        "(e) / (f)": ([r["run"] / r["solve_process"] for r in rounds], [r["run"] for r in rounds],
                      [r["solve_process"] for r in rounds], 2.0),
        "(e') / (f)": ([r["run_nofig"] / r["solve_process"] for r in rounds], [r["run_nofig"] for r in rounds],
                       [r["solve_process"] for r in rounds], 1.2),
    }
    stages = {s: [r["cached"]["stages"][s] for r in rounds] for s in STAGES}
    stages_first = {s: [r["first"]["stages"][s] for r in rounds] for s in STAGES}
    return {"rows": rows, "ratios": ratios, "stages": stages, "stages_first": stages_first,
            "gmsh_on_hit": any(r["cached"]["gmsh"] for r in rounds), "n_dofs": rounds[0]["cached"]["n_dofs"]}


def fmt(xs, digits=3) -> tuple[str, str]:
    return f"{min(xs):.{digits}f}", f"{statistics.median(xs):.{digits}f}"


def table(s: dict, preset: str) -> str:
    out = [f"## {preset} preset, baseline ({s['n_dofs']:,} dofs)", "",
           "| measurement | min [s] | median [s] |", "|---|---:|---:|"]
    out += [f"| {name} | {' | '.join(fmt(xs))} |" for name, xs in s["rows"].items()]
    out += ["", "| ratio | min / min | per round: min | per round: median | target |", "|---|---:|---:|---:|---:|"]
    for name, (xs, num, den, target) in s["ratios"].items():
        mn, md = fmt(xs, 2)
        out.append(f"| {name} | {min(num) / min(den):.2f} | {mn} | {md} | <= {target:g} |")
    out += ["", "Stages of (b) and (c) (`summary.stages_s`, median [s]):", "",
            "| stage | " + " | ".join(STAGES) + " |", "|---|" + "---:|" * len(STAGES)]
    for label, st in (("(b) cached mesh", s["stages"]), ("(c) first geometry", s["stages_first"])):
        out.append(f"| {label} | " + " | ".join(f"{statistics.median(st[k]):.4f}" for k in STAGES) + " |")
    out += ["", f"gmsh imported on a cache hit: {'yes' if s['gmsh_on_hit'] else 'no'}.", ""]
    return "\n".join(out) + "\n"


def document(results: dict, repeat: int) -> str:
    load = os.getloadavg()[0]
    head = [f"# Cold start: {repeat} interleaved rounds, each measurement in a new process", "",
            f"Default outputs of each preset; {os.cpu_count()} cores shared with other work (load average "
            f"{load:.1f} at the end; the medians carry the load, the minima are the nearest to an idle machine, "
            "and a ratio of two minima is steadier than the ratio within a round, whose two processes may meet "
            f"different loads); Python {platform.python_version()}; `PYTHONPATH=python python bench/cold_start.py`.", ""]
    return "\n".join(head) + "\n" + "\n".join(table(summarize(r), p) for p, r in results.items())


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--presets", nargs="+", default=["balanced", "fast"])
    ap.add_argument("--out", default=str(BENCH / "results" / "cold_start.md"))
    a = ap.parse_args()
    text = document(measure(a.repeat, a.presets), a.repeat)
    print(text)
    Path(a.out).write_text(text)


if __name__ == "__main__":
    main()
