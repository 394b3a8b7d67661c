"""The paper's own pipeline as a peer benchmark: FreeFem++ eye + scipy lens vs eyelens.

The peer (``bench/peer/``) is the coupled solver as the paper describes it: a FreeFem++ script
run once per coupling iteration for the eye (files in between), the lens in Python with
scipy, the staggered loop in Python. The persistent mesh cache is off (``EYELENS_NO_CACHE=1``):
a cold eyelens run meshes with gmsh. This script runs eyelens and the peer on the same scene
and the same mesh, one after the other in one process, and reports

* agreement: u_n on Gamma_out (relative to max |u_n|), p on the lens grid (relative to max |p|),
  Sigma, max |u| over the nodes;
* wall time, total and per iteration, split into FreeFem (process, start-up included), lens
  and Python overhead; and the ratio peer / eyelens.

Run (from the repository root, after ``make dev``)::

    PYTHONPATH=python python bench/peer_freefem.py                 # balanced baseline
    PYTHONPATH=python python bench/peer_freefem.py --size 0.008 --repeat 3

The table goes to stdout and to ``bench/results/peer_freefem.md``. Speed is measured here,
never asserted in tests.
"""
from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

BENCH = Path(__file__).resolve().parent
sys.path.insert(0, str(BENCH))

import eyelens  # noqa: E402
from eyelens.meshing.cache import OFF_ENV  # noqa: E402
from peer import ffmesh, shapes  # noqa: E402
from peer.coupling import run as run_peer  # noqa: E402
from peer.freefem_eye import FreeFemEye, find_freefem  # noqa: E402
from peer.lens import Lens  # noqa: E402

UM = 1e4  # cm -> um
EYELENS_RUNS_PER_PEER = 3


def make_scene(accuracy: str, size: float | None, stresses: bool, relaxation: str | None = None) -> eyelens.Scene:
    d = {"accuracy": accuracy,
         # The peer computes no stresses, strip or VTU: neither does eyelens here, so both do the
         # same work (--stresses puts them back into eyelens's time).
         "output": {"stresses": stresses, "strip": stresses, "vtu": False, "figures": False}}
    if size is not None:
        d["mesh"] = {"size": size}
    if relaxation is not None:
        d["solver"] = {"relaxation": relaxation}
    return eyelens.Scene(d)


def lens_grid(R_lens: float, step: float) -> np.ndarray:
    from eyelens.lens import default_grid  # the same grid eyelens uses

    return default_grid(R_lens, step)


def eyelens_mesh(scene):
    """The mesh eyelens solves on, as a FreeFem mesh; None if eyelens.meshing is not there yet."""
    try:
        from eyelens.meshing import mesh_eye
    except ImportError:
        return None
    eye_shape = scene.eye_shape()
    m = mesh_eye(eye_shape, size=scene["mesh.size"], interior_size=scene["mesh.interior_size"],
                 lens_zone=scene["mesh.lens_zone"])
    return ffmesh.from_triangulation(np.asarray(m.points), np.asarray(m.triangles),
                                     z_bottom=eye_shape.z_bottom, source="eyelens")


def peer_problem(scene, mesh, workdir, exact_jump=True):
    h = shapes.Surface(scene.eye_shape())
    g = shapes.Posterior(scene.lens_shape())
    tau = shapes.Thickness(scene.thickness())
    lens = Lens(h, g, tau, scene["lens.E"], scene["lens.nu"],
                lens_grid(g.R_lens, scene["solver.lens_grid_step"]),
                rtol=scene["solver.rtol"], atol=scene["solver.atol"])
    eye = FreeFemEye(mesh, workdir, scene["eye.E"], scene["eye.nu"], exact_jump=exact_jump)
    return h, lens, eye


def solve_peer(scene, mesh, workdir, exact_jump=True):
    t0 = time.perf_counter()
    h, lens, eye = peer_problem(scene, mesh, workdir, exact_jump)   # writes the mesh file
    setup_s = time.perf_counter() - t0
    res = run_peer(lens, eye, h, eps=scene["solver.eps"], max_iterations=scene["solver.max_iterations"],
                   knot_spacing=scene["solver.knot_spacing"])
    res.setup_s = setup_s
    res.exact_jump = exact_jump
    res.total_s = setup_s + res.wall_s
    return res


def solve_eyelens(scene):
    from eyelens import pipeline

    pipeline.clear_caches()  # a cold run: mesh, assembly and factorization included
    t0 = time.perf_counter()
    r = eyelens.solve(scene)
    r.summary["outer_s"] = time.perf_counter() - t0
    return r


def agreement(peer, el) -> dict:
    """Max relative differences of the profiles.

    u_n is compared at the surface points both pipelines share (the mesh vertices: same r to
    rounding), so no interpolation enters; failing those (a different mesh), the peer's u_n is
    interpolated linearly onto eyelens's points.
    """
    r_el, un_el = np.asarray(el.surface["r"]), np.asarray(el.surface["u_n"])
    r_pe, un_pe = peer.surface["r"], peer.surface["u_n"]
    j = np.clip(np.searchsorted(r_pe, r_el), 1, len(r_pe) - 1)
    near = np.where(np.abs(r_pe[j] - r_el) < np.abs(r_pe[j - 1] - r_el), j, j - 1)
    common = np.abs(r_pe[near] - r_el) < 1e-10
    if common.sum() > 10:
        r_el, un_el, un_peer = r_el[common], un_el[common], un_pe[near[common]]
    else:
        un_peer = np.interp(r_el, r_pe, un_pe)
    s_el, p_el = np.asarray(el.lens["s"]), np.asarray(el.lens["p"])
    p_peer = np.interp(s_el, peer.lens.s, peer.lens.p)
    d_un = np.abs(un_peer - un_el)
    d_p = np.abs(p_peer - p_el)
    out = {"un": d_un.max() / np.abs(un_el).max(), "r_un": r_el[np.argmax(d_un)],
           "n_un": int(len(r_el)), "interpolated": bool(common.sum() <= 10),
           "p": d_p.max() / np.abs(p_el).max(), "s_p": s_el[np.argmax(d_p)],
           "Sigma": peer.lens.Sigma - el.summary["Sigma"],
           "p0": (peer.lens.p[0] - p_el[0]) / np.abs(p_el).max()}
    if "u_max" in el.summary:
        out["u_max"] = peer.eye.u_max / el.summary["u_max"] - 1.0
    return out


def headline(r, un):
    """The paper's three u_n numbers (um): inward at the centre, outward in the limbus, inward at the edge."""
    return (-un[r <= 0.4].min() * UM, un[(r > 0.4) & (r < 0.65)].max() * UM,
            -un[(r >= 0.65) & (r <= 0.8)].min() * UM)


def table(scene, mesh, peers, els, warms, agree, load) -> str:
    p = min(peers, key=lambda x: x.total_s)   # best of the repeats for timing
    e = min(els, key=lambda x: x.summary["wall_s"])
    w = min(x.summary["wall_s"] for x in warms)
    n_p, n_e = p.iterations, e.summary["iterations"]
    st = e.summary.get("stages_s", {})
    ff_it = [x[0] for x in p.per_iteration]
    el_setup = {k: st.get(k, 0.0) for k in ("mesh", "assembly", "factorization")}
    el_loop = e.summary["wall_s"] - sum(el_setup.values())
    el_other = el_loop - sum(st.get(k, 0.0) for k in ("lens", "eye_solve", "spline"))
    rows = [
        ("coupling iterations", f"{n_p}", f"{n_e}"),
        ("converged", f"{p.converged}", f"{e.summary['converged']}"),
        ("**wall time total** [s]", f"**{p.total_s:.3f}**", f"**{e.summary['wall_s']:.4f}** (cold)"),
        ("  setup [s]: mesh file / gmsh mesh + assembly + factorization", f"{p.setup_s:.4f}",
         f"{sum(el_setup.values()):.4f} = {el_setup['mesh']:.4f} + {el_setup['assembly']:.4f} + "
         f"{el_setup['factorization']:.4f}"),
        ("  coupling loop [s]", f"{p.wall_s:.3f}", f"{el_loop:.4f}"),
        ("wall time total, mesh and factorization cached (a second scene) [s]", "-", f"{w:.4f}"),
        ("**per iteration** (loop / iterations) [s]", f"**{p.wall_s / n_p:.3f}**", f"**{el_loop / n_e:.5f}**"),
        ("  eye: FreeFem process incl. start-up / eyelens triangular solves [s]",
         f"{p.freefem_s / n_p:.3f} (min {min(ff_it):.3f}, max {max(ff_it):.3f})",
         f"{st.get('eye_solve', float('nan')) / n_e:.5f}"),
        ("  eye: FreeFem's clock() inside the script (CPU) [s]", f"{p.freefem_clock_s / n_p:.3f}", "-"),
        ("  lens [s]", f"{p.lens_s / n_p:.3f}", f"{st.get('lens', float('nan')) / n_e:.5f}"),
        ("  Python overhead (files, maps, spline, norms) / spline + once-off post-processing [s]",
         f"{p.python_s / n_p:.4f}", f"{st.get('spline', float('nan')) / n_e:.5f} + {el_other / n_e:.5f}"),
        ("Sigma", f"{p.lens.Sigma:.10f}", f"{e.summary['Sigma']:.10f}"),
        ("p(0) [MPa]", f"{p.lens.p[0]:.5e}", f"{e.lens['p'][0]:.5e}"),
        ("max of the norm of u over the nodes [um]", f"{p.eye.u_max * UM:.5f}",
         f"{e.summary['u_max'] * UM:.5f}" if "u_max" in e.summary else "-"),
        ("u_n inward centre / outward limbus / inward edge [um]",
         " / ".join(f"{x:.4f}" for x in headline(p.surface["r"], p.surface["u_n"])),
         " / ".join(f"{x:.4f}" for x in headline(np.asarray(e.surface["r"]), np.asarray(e.surface["u_n"])))),
    ]
    ratios = [
        ("total, eyelens cold (gmsh mesh + assembly + factorization + loop)", p.total_s / e.summary["wall_s"]),
        ("total, eyelens without mesh generation (the peer is handed the mesh)",
         p.total_s / (e.summary["wall_s"] - el_setup["mesh"])),
        ("total, eyelens warm (mesh and factorization cached)", p.total_s / w),
        ("per iteration, coupling loop only", (p.wall_s / n_p) / (el_loop / n_e)),
    ]
    lines = [
        "# Peer benchmark: the paper's pipeline (FreeFem++ + scipy) vs eyelens",
        "",
        f"Scene: baseline (average eye, average lens, tau = 100 um, E_lens = 0.1, E_eye = 0.2 MPa, "
        f"nu = 0.49), limbus `{scene['eye.limbus']}`, accuracy `{scene['accuracy']}`: mesh.size = "
        f"{scene['mesh.size']} cm, eps = {scene['solver.eps']:g}, lens grid {scene['solver.lens_grid_step']} cm, "
        f"rtol = {scene['solver.rtol']:g}, atol = {scene['solver.atol']:g}, knots {scene['solver.knot_spacing']} cm; "
        f"eyelens relaxation `{scene['solver.relaxation']}`, the peer plain fixed point; no stresses on either side.",
        f"Mesh: {mesh.n_vertices} vertices, {len(mesh.triangles)} triangles "
        f"({'eyelens.meshing.mesh_eye' if mesh.source == 'eyelens' else 'FreeFem buildmesh (dev fallback)'}); "
        f"FreeFem P2: {p.eye.nodal.shape[0]} nodes.",
        f"Load jump at the lens edge: "
        f"{'exact (Gauss factors on the jump edge)' if p.exact_jump else 'smeared by the 5-point Gauss rule'}.",
        f"Machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
        f"load average {load[0]:.1f} before / {load[1]:.1f} after; best of {len(peers)} peer and "
        f"{len(els)} eyelens runs (interleaved); persistent mesh cache off ({OFF_ENV}=1), so a cold eyelens run "
        "meshes with gmsh.",
        "",
        "| quantity | peer (FreeFem++ + scipy) | eyelens |",
        "|---|---|---|",
        *[f"| {a} | {b} | {c} |" for a, b, c in rows],
        "",
        "| agreement (peer vs eyelens) | value |",
        "|---|---|",
        f"| max abs diff u_n on Gamma_out / max abs u_n | {agree['un']:.2e} (at r = {agree['r_un']:.4f} cm; "
        f"{agree['n_un']} {'interpolated points' if agree['interpolated'] else 'shared vertices'}) |",
        f"| max abs diff p / max abs p | {agree['p']:.2e} (at s = {agree['s_p']:.4f} cm) |",
        f"| p(0) diff / max abs p | {agree['p0']:.2e} |",
        f"| Sigma diff | {agree['Sigma']:.2e} |",
        *([f"| max norm of u, relative diff | {agree['u_max']:.2e} |"] if "u_max" in agree else []),
        "",
        "| speed ratio peer / eyelens | value |",
        "|---|---|",
        *[f"| {a} | {b:.0f}x |" for a, b in ratios],
        "",
    ]
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--accuracy", default="balanced", choices=("fast", "balanced", "accurate"))
    ap.add_argument("--size", type=float, default=None, help="mesh.size [cm] (default: the preset's)")
    ap.add_argument("--repeat", type=int, default=1, help="runs of each side; the best time is shown")
    ap.add_argument("--stresses", action="store_true", help="let eyelens also recover stresses")
    ap.add_argument("--relaxation", choices=("none", "fixed", "aitken"), default=None,
                    help="eyelens's coupling relaxation (default: eyelens's own; the peer is always plain)")
    ap.add_argument("--naive-jump", action="store_true",
                    help="let FreeFem's Gauss rule smear the load jump at the lens edge")
    ap.add_argument("--out", type=Path, default=BENCH / "results" / "peer_freefem.md")
    ap.add_argument("--workdir", type=Path, default=None, help="FreeFem exchange files (default: a temp dir)")
    args = ap.parse_args(argv)
    if find_freefem() is None:
        sys.exit("FreeFem++ not found on PATH (set $FREEFEM)")

    # The cold eyelens runs mesh with gmsh, as their label says: the persistent mesh cache would
    # otherwise read the mesh of the first run from disk ("without mesh generation" shows that case).
    os.environ[OFF_ENV] = "1"
    scene = make_scene(args.accuracy, args.size, args.stresses, args.relaxation)
    mesh = eyelens_mesh(scene)
    with tempfile.TemporaryDirectory(prefix="peer_freefem_") as tmp:
        work = args.workdir or Path(tmp)
        if mesh is None:
            print("eyelens.meshing is not available: using a FreeFem-native mesh of the same geometry",
                  file=sys.stderr)
            mesh = ffmesh.dev_mesh(shapes.Surface(scene.eye_shape()), work, size=scene["mesh.size"],
                                   lens_zone=scene["mesh.lens_zone"])
        els, warms, peers = [], [], []
        load0 = os.getloadavg()[0]
        # Alternate, so that machine load hits both sides alike; eyelens's runs are short, so
        # load spikes weigh more on them: give it EYELENS_RUNS_PER_PEER runs per peer run.
        for i in range(args.repeat * EYELENS_RUNS_PER_PEER):
            try:
                els.append(solve_eyelens(scene))
                warms.append(eyelens.solve(scene))  # caches now hold the mesh and factorization
            except Exception as exc:  # the solver API may still be incomplete on this branch
                print(f"eyelens.solve failed: {type(exc).__name__}: {exc}", file=sys.stderr)
                break
            if i % EYELENS_RUNS_PER_PEER == 0:
                peers.append(solve_peer(scene, mesh, work, exact_jump=not args.naive_jump))
        while len(peers) < args.repeat:
            peers.append(solve_peer(scene, mesh, work, exact_jump=not args.naive_jump))
        load = (load0, os.getloadavg()[0])
        if not els:
            p = min(peers, key=lambda x: x.total_s)
            print(f"peer only: {p.iterations} iterations, {p.total_s:.3f} s "
                  f"(FreeFem {p.freefem_s:.3f}, lens {p.lens_s:.3f}, Python {p.python_s:.3f}), "
                  f"Sigma = {p.lens.Sigma:.10f}, u_n centre/limbus/edge = "
                  + " / ".join(f"{x:.4f}" for x in headline(p.surface["r"], p.surface["u_n"])) + " um")
            return 1
    agree = agreement(min(peers, key=lambda x: x.total_s), els[0])
    text = table(scene, mesh, peers, els, warms, agree, load)
    print(text)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
