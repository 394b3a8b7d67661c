"""Time of the figures of one `eyelens run`: before (a git revision's plots) and now, interleaved.

Run:  PYTHONPATH=python python bench/figure_speed.py [--before REF] [--repeat 7] [--accuracy balanced]

The scene (the baseline at ``--accuracy``) is solved and saved once; then each repetition starts
one fresh process per version, in turn (before, now, before, now, ...), so both see the same
machine load. A process loads the result, imports matplotlib and the figure module (timed
apart: `eyelens run` pays it once), and times each figure twice: "cold" is the first drawing
in the process (fonts and caches loaded then), as `eyelens run` meets it; "warm" the second.
"before" is the revision's ``plots`` package copied into a temporary package. Prints a Markdown
table of min and median over the repetitions, then (with ``--profile``) where the time of the
figures of each version goes, by matplotlib stage.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = textwrap.dedent("""
    import json, sys, time
    t0 = time.perf_counter()
    import matplotlib
    from eyelens.result import Result
    mod = __import__(sys.argv[2], fromlist=["x"])
    t_import = time.perf_counter() - t0
    r = Result.load(sys.argv[1])
    out, names = {"import": t_import}, sys.argv[4].split(",")
    for phase in ("cold", "warm"):
        raster = None
        if hasattr(mod, "Raster"):  # now: the mesh located once, shared by the figures
            t = time.perf_counter()
            raster = mod.Raster.of(r.fields)
            out[f"{phase} raster"] = time.perf_counter() - t
        for name in names:
            if name == "deformed":  # the version's own deformed module, if it has one
                try:
                    fn = __import__(mod.__name__.rsplit(".", 1)[0] + ".deformed", fromlist=["x"]).deformed_figure
                except ImportError:
                    continue
            else:
                fn = getattr(mod, name + "_figure")
            t = time.perf_counter()
            if raster is not None and name != "deformed":
                fn(r, f"{sys.argv[3]}/{name}.png", raster)
            else:
                fn(r, f"{sys.argv[3]}/{name}.png")
            out[f"{phase} {name}"] = time.perf_counter() - t
    print(json.dumps(out))
""")


def before_package(ref: str, tmp: Path) -> str:
    """The plots of revision ``ref`` (every module of the package) as package ``before_plots``,
    its imports of the rest of eyelens made absolute."""
    pkg = tmp / "before_plots"
    pkg.mkdir()
    names = subprocess.run(["git", "-C", str(ROOT), "ls-tree", "--name-only", ref, "python/eyelens/plots/"],
                           check=True, capture_output=True, text=True).stdout.split()
    for name in (Path(n).name for n in names if n.endswith(".py")):
        src = subprocess.run(["git", "-C", str(ROOT), "show", f"{ref}:python/eyelens/plots/{name}"],
                             check=True, capture_output=True, text=True).stdout
        src = re.sub(r"^(\s*)from \.\.(?= import)", r"\1from eyelens", src, flags=re.M)  # from .. import units
        src = re.sub(r"^(\s*)from \.\.", r"\1from eyelens.", src, flags=re.M)  # from ..scene import Scene
        (pkg / name).write_text(src)
    return "before_plots.results"


def run_child(folder, module, out, names, pythonpath) -> dict:
    env = {**os.environ, "PYTHONPATH": pythonpath, "MPLBACKEND": "Agg"}
    p = subprocess.run([sys.executable, "-c", CHILD, str(folder), module, str(out), ",".join(names)],
                       check=True, capture_output=True, text=True, env=env)
    return json.loads(p.stdout.splitlines()[-1])


def table(rows: dict[str, list[dict]]) -> str:
    keys = []
    for runs in rows.values():
        for k in runs[0]:
            if k not in keys:
                keys.append(k)
    lines = ["| step | " + " | ".join(f"{v} min | {v} median" for v in rows) + " |",
             "|---|" + "---:|---:|" * len(rows)]
    for k in keys:
        cells = []
        for runs in rows.values():
            xs = [r[k] for r in runs if k in r]
            cells += [f"{min(xs):.3f}", f"{statistics.median(xs):.3f}"] if xs else ["", ""]
        lines.append(f"| {k} | " + " | ".join(cells) + " |")
    for phase in ("cold", "warm"):
        sums = {v: [sum(r.get(f"{phase} {n}", 0.0) for n in ("raster", "standard", "stresses")) for r in runs]
                for v, runs in rows.items()}
        lines.append(f"| **{phase} standard + stresses** | " + " | ".join(
            f"**{min(s):.3f}** | **{statistics.median(s):.3f}**" for s in sums.values()) + " |")
    return "\n".join(lines)


# (label, file the function is in, function name) of the stages of the before figures
STAGES = (("creating the axes", "_base.py", "__init__"),
          ("creating ticks", "axis.py", "_get_tick"),
          ("tight_layout", "figure.py", "tight_layout"),
          ("tricontourf (41 levels)", "_tricontour.py", "tricontourf"),
          ("tricontour (zero lines)", "_tricontour.py", "tricontour"),
          ("pcolormesh (strip)", "_axes.py", "pcolormesh"),
          ("colorbar", "figure.py", "colorbar"),
          ("savefig: drawing", "figure.py", "draw"),
          ("drawing texts", "text.py", "draw"),
          ("drawing images", "image.py", "draw"),
          ("savefig: PNG encoding", "~", "<method 'encode' of 'ImagingEncoder' objects>"))


def profile(folder, module, out, pythonpath, version) -> str:
    """Cumulative time of matplotlib's stages in one warm drawing of the figures of ``module``."""
    code = textwrap.dedent(f"""
        import cProfile, pstats, io, json, sys
        from eyelens.result import Result
        mod = __import__({module!r}, fromlist=["x"])
        r = Result.load({str(folder)!r})
        mod.standard_figure(r, {str(out)!r} + "/s.png"); mod.stresses_figure(r, {str(out)!r} + "/t.png")
        pr = cProfile.Profile(); pr.enable()
        mod.standard_figure(r, {str(out)!r} + "/s.png"); mod.stresses_figure(r, {str(out)!r} + "/t.png")
        pr.disable()
        st = pstats.Stats(pr).stats
        tot = max(v[3] for v in st.values())
        res = {{"total": tot}}
        for label, where, fn in {STAGES!r}:
            res[label] = sum(v[3] for (f, l, n), v in st.items() if n == fn and f.endswith(where))
        print(json.dumps(res))
    """)
    env = {**os.environ, "PYTHONPATH": pythonpath, "MPLBACKEND": "Agg"}
    p = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True, env=env)
    res = json.loads(p.stdout.splitlines()[-1])
    tot = res.pop("total")
    lines = [f"Profile of one warm drawing of the {version} figures (cProfile, which roughly doubles the "
             f"times; total {tot:.2f} s; the stages overlap: drawing includes the texts and images, creating the "
             "axes their first ticks):", "",
             "| stage | cumulative [s] | share |", "|---|---:|---:|"]
    lines += [f"| {k} | {v:.3f} | {v / tot:.0%} |" for k, v in res.items() if v > 0]
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", default="c996f35", help="git revision of the figures to compare with")
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--accuracy", default="balanced")
    ap.add_argument("--profile", action="store_true", help="also profile the figures of both versions by stage")
    a = ap.parse_args()
    import eyelens

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        folder = eyelens.solve({"accuracy": a.accuracy, "output": {"figures": False}}).save(tmp / "result")
        old = before_package(a.before, tmp)
        pythonpath = os.pathsep.join([str(tmp), str(ROOT / "python")])
        (tmp / "b").mkdir()
        (tmp / "n").mkdir()
        rows = {"before": [], "now": []}
        for _ in range(a.repeat):
            rows["before"].append(run_child(folder, old, tmp / "b", ["standard", "stresses", "deformed"], pythonpath))
            rows["now"].append(run_child(folder, "eyelens.plots.results", tmp / "n",
                                         ["standard", "stresses", "deformed"], pythonpath))
        print(f"{a.accuracy} baseline, {a.repeat} interleaved repetitions, one fresh process each; "
              f"times in s (before = {a.before})\n")
        print(table(rows))
        if a.profile:
            for version, module, out in (("before", old, tmp / "b"), ("now", "eyelens.plots.results", tmp / "n")):
                print()
                print(profile(folder, module, out, pythonpath, version))


if __name__ == "__main__":
    main()
