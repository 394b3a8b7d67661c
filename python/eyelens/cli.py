"""The `eyelens` command line. Errors print one line and exit non-zero, without a traceback.

Exit status: 0 success, 2 bad input, 3 the coupling did not converge, 4 a solver failed.
"""
from __future__ import annotations

import argparse
import sys
import tomllib
from pathlib import Path

from .errors import EyelensError, ParameterError, SolverError

EXIT_INPUT, EXIT_NOT_CONVERGED, EXIT_SOLVER = 2, 3, 4


def parse_set(items) -> dict:
    """``key=value`` pairs; values are TOML literals (0.4, "aitken", true), else strings."""
    out = {}
    for item in items or []:
        if "=" not in item:
            raise ParameterError(f"--set {item!r}: expected key=value")
        k, v = item.split("=", 1)
        try:
            out[k.strip()] = tomllib.loads(f"v = {v.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            out[k.strip()] = v.strip()
    return out


def load_scene(path, sets, accuracy=None):
    from .scene import Scene

    base = Scene.from_toml(path) if path else Scene()
    over = parse_set(sets)
    if accuracy:
        over["accuracy"] = accuracy
    return base.replace(**over) if over else base


def _progress(quiet):
    if quiet:
        return None

    def cb(n, du, dp):
        msg = f"  iteration {n:3d}" if du != du else f"  iteration {n:3d}  du = {du:.3e}  dp = {dp:.3e}"
        print(msg, file=sys.stderr, flush=True)
    return cb


HEADLINE = [  # (summary key, label, scale, unit)
    ("converged", "converged", None, ""), ("iterations", "iterations", None, ""),
    ("Sigma", "Sigma = R'(0)", None, ""), ("p0", "p(0)", 1, "MPa"), ("p_min", "min p", 1, "MPa"),
    ("p_edge", "p at the lens edge", 1, "MPa"), ("R_lens_edge", "deformed lens edge R", 1, "cm"),
    ("un_max_inward_center", "max inward u_n, r <= 0.4", 1e4, "um"),
    ("un_max_outward_limbus", "max outward u_n, 0.4 < r < 0.65", 1e4, "um"),
    ("un_max_inward_edge", "max inward u_n, 0.65 <= r <= 0.8", 1e4, "um"),
    ("u_max", "max |u| in the eye", 1e4, "um"), ("S_abs_max", "max |S_ij|", 1, "MPa"),
    ("S_eff_max", "max effective stress", 1, "MPa"), ("n_vertices", "mesh vertices", None, ""),
    ("wall_s", "wall time", 1, "s"),
]


def headline_table(summary: dict) -> str:
    rows = []
    for key, label, scale, unit in HEADLINE:
        if key not in summary:
            continue
        v = summary[key]
        txt = f"{v * scale:.5g} {unit}" if scale is not None else str(v)
        rows.append(f"  {label:<36s} {txt}")
    return "\n".join(rows)


def cmd_run(a):
    from . import pipeline
    from .plots.results import write_run_figures

    scene = load_scene(a.scene, a.set, a.accuracy)
    print(f"eyelens run: {a.scene or 'baseline scene'} -> {a.out}", file=sys.stderr)
    result = pipeline.solve(scene, progress=_progress(a.quiet))
    folder = result.save(a.out)
    written = sorted(p.name for p in folder.iterdir())
    if scene["output.figures"]:
        written += [p.name for p in write_run_figures(result, folder)]
    print(headline_table(result.summary))
    print(f"wrote {folder}/: {', '.join(sorted(set(written)))}")
    if not result.converged:
        print(f"eyelens: coupling did not converge: {result.summary['stop_reason']}", file=sys.stderr)
        return EXIT_NOT_CONVERGED
    return 0


def cmd_geometry(a):
    from .plots import geometry as g

    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    paths = [g.eye_geometry_figure(out / "eye_geometry.png"), g.thickness_figure(out / "thickness.png")]
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0


def cmd_paper(a):
    from . import paper

    unknown = set(a.only or ()) - set(paper.SCENARIOS)
    if unknown:
        raise ParameterError(f"--only {sorted(unknown)}: allowed scenarios are {paper.SCENARIOS}")
    print(f"eyelens paper: scenarios {', '.join(a.only or paper.SCENARIOS)} -> {a.out}", file=sys.stderr)
    paper.run(a.out, only=a.only, workers=a.workers, log=lambda m: print(m, file=sys.stderr, flush=True))
    return 0


def cmd_scene(a):
    from .scene import reference_markdown

    if a.check:
        for path in a.check:
            load_scene(path, [])
            print(f"{path}: ok")
    else:
        print(reference_markdown(), end="")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="eyelens", description=(
        "Soft contact lens on the open eye: the Maki-Ross lens coupled to an axisymmetric "
        "linear-elastic eye (Carichino, Maki, Ross et al.). Lengths in cm, moduli and "
        "pressures in MPa, lens thickness in um."))
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    r = sub.add_parser("run", help="solve one scene and write its result folder and figures",
                       description="Solve one scene (the paper's baseline when none is given), print "
                                   "the headline numbers and write summary.json, profile CSVs, result.npz, "
                                   "fields.vtu and the figures standard.png and stresses.png.")
    r.add_argument("scene", nargs="?", help="scene TOML file (default: the paper's baseline)")
    r.add_argument("--out", default="out/run", help="result folder (default: %(default)s)")
    r.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override a scene key, e.g. --set lens.E=0.4 (repeatable)")
    r.add_argument("--accuracy", choices=("fast", "balanced", "accurate"), help="accuracy preset")
    r.add_argument("--quiet", action="store_true", help="no per-iteration progress")
    r.set_defaults(func=cmd_run)

    g = sub.add_parser("geometry", help="draw the eye/lens geometry and thickness figures")
    g.add_argument("--out", default="out/geometry", help="output folder (default: %(default)s)")
    g.set_defaults(func=cmd_geometry)

    pp = sub.add_parser("paper", help="reproduce every scenario of the paper and compare with its statements",
                        description="Run the paper's scenarios, write their figures (PNG) and comparison.md / "
                                    "comparison.csv: one row per quantitative statement of the paper.")
    pp.add_argument("--out", default="out/paper", help="output folder (default: %(default)s)")
    pp.add_argument("--only", nargs="+", metavar="NAME", help="run only these scenarios")
    pp.add_argument("--workers", type=int, default=2, help="parallel processes (default: %(default)s)")
    pp.set_defaults(func=cmd_paper)

    s = sub.add_parser("scene", help="print the scene-key reference, or validate scene files")
    s.add_argument("--check", nargs="+", metavar="SCENE", help="validate these scene files")
    s.set_defaults(func=cmd_scene)
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except ParameterError as e:
        print(f"eyelens: error: {e}", file=sys.stderr)
        return EXIT_INPUT
    except SolverError as e:
        print(f"eyelens: solver failed: {e}", file=sys.stderr)
        return EXIT_SOLVER
    except EyelensError as e:
        print(f"eyelens: {e}", file=sys.stderr)
        return EXIT_SOLVER
    except KeyboardInterrupt:
        print("eyelens: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
