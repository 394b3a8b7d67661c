"""Reproduce every scenario of the paper and compare its quantitative statements with ours.

``eyelens paper`` runs the scenarios below, writes their figures, and writes
``comparison.md`` / ``comparison.csv``: one row per quantitative statement of the paper (the
checklist of docs/derivations.md D16 (reference numbers for the paper's quantitative statements)) with the paper's value, ours, the relative difference and a
verdict. Rows that differ link to ``docs/paper-comparison.md``.

The paper's results were most likely computed on the printed limbus table, so the scenarios run
with ``eye.limbus = "paper"`` (scenes/paper/*.toml); the baseline also runs in C2 mode.
"""
from __future__ import annotations

import math
import time
from concurrent.futures import FIRST_COMPLETED, wait
from dataclasses import asdict
from pathlib import Path

import numpy as np

from . import folders
from .pool import spawn_pool
from .progress import above, bar, tick
from .post import strip_average
from .paper_rows import Row, _bool_row, _bound_row, _num_row, write_comparison
from .scene import Scene, scenes_dir

SCENARIOS = ("geometry", "baseline", "material", "thickness", "shapes", "heterogeneous", "mesh")
E_LENS_SWEEP = (0.1, 0.2, 0.4, 0.8, 1.6, 2.0, 5.0, 10.0)  # Table "E_exploration", E_eye = 0.2
EYES = ("flat_cornea", "average", "steep_cornea", "flat_sclera")
LENSES = ("flat", "average", "steep")
UM = 1e4


# -- scenes --------------------------------------------------------------------------------
def scene(name: str, **flat) -> Scene:
    """A paper scene from scenes/paper/<name>.toml, with overrides."""
    s = Scene.from_toml(scenes_dir() / "paper" / f"{name}.toml")
    return s.replace(**flat) if flat else s


def _solve(s: Scene):
    from .pipeline import solve

    r = solve(s)
    if not r.converged:
        raise RuntimeError(f"paper scenario did not converge: {r.summary['stop_reason']} ({s!r})")
    return r


def axis_sign_change(result) -> float:
    """Depth z on the axis where u_z changes sign (the zero contour of Fig "standard" E)."""
    p, u = result.fields["points"], result.fields["u"]
    on_axis = np.flatnonzero(p[:, 0] == 0.0)
    order = on_axis[np.argsort(-p[on_axis, 1])]
    z, uz = p[order, 1], u[order, 1]
    k = np.flatnonzero(np.sign(uz[1:]) != np.sign(uz[:-1]))
    if not k.size:
        return float("nan")
    i = k[0]
    return float(z[i] - uz[i] * (z[i + 1] - z[i]) / (uz[i + 1] - uz[i]))


# -- scenarios: each returns (rows, figure paths) ------------------------------------------
def run_geometry(out: Path):
    from .geometry import Thickness
    from .plots import geometry as g

    figs = [g.eye_geometry_figure(out / "eye_geometry.png"), g.thickness_figure(out / "thickness_profile.png")]
    t = Thickness.paper_varying()
    r = np.linspace(0, 0.7, 70001)
    tau = t.eval(r)[0]
    lim = (r >= 0.5) & (r <= 0.7)
    rows = [
        _num_row("tau_centre", "geometry", "varying thickness at the centre", 35, tau[0], digits=0, unit="um"),
        _num_row("tau_edge", "geometry", "varying thickness at the lens edge", 35, tau[-1], digits=0, unit="um",
                 note="tau-edge"),
        _num_row("tau_max", "geometry", "maximum varying thickness", 269, tau.max(), digits=0, unit="um"),
        _num_row("tau_r_max", "geometry", "where the thickness is maximal", 0.623, r[np.argmax(tau)], digits=3,
                 unit="cm", note="tau-max-location"),
        _num_row("tau_limbus_min", "geometry", "limbal thickness range, lower end", 37, tau[lim].min(), digits=0,
                 unit="um"),
        _num_row("tau_limbus_max", "geometry", "limbal thickness range, upper end", 291, tau[lim].max(), digits=0,
                 unit="um", note="tau-291"),
    ]
    mmHg = 101325.0 / 760.0 * 1e-6  # MPa
    for v, paper_val in ((16, 2.1e-3), (5, 6.6e-4), (30, 4.0e-3), (10, 1.3e-3), (20, 2.6e-3)):
        rows.append(_num_row(f"mmHg_{v}", "discussion", f"{v} mmHg in MPa", paper_val, v * mmHg, sig=2, rel_tol=0,
                             unit="MPa", note="units"))
    rows.append(_num_row("film_ratio", "discussion", "largest tear-film / lens thickness ratio 3/35", 0.08, 3 / 35,
                         sig=1, rel_tol=0, note="units"))
    return rows, figs


def run_baseline(out: Path):
    from .plots.results import standard_figure, stresses_figure

    res = {mode: _solve(scene("baseline", **{"eye.limbus": mode})) for mode in ("paper", "c2")}
    figs = [standard_figure(res["paper"], out / "standard.png"), stresses_figure(res["paper"], out / "stresses.png"),
            standard_figure(res["c2"], out / "standard_c2.png")]
    rows = []
    for mode, r in res.items():
        s, tag = r.summary, f" ({mode} limbus)"
        rows += [
            _num_row(f"un_center_{mode}", "baseline", "max inward u_n for r <= 0.4" + tag, 0.53,
                     s["un_max_inward_center"] * UM, rel_tol=0.05, unit="um"),
            _num_row(f"un_edge_{mode}", "baseline", "max inward u_n near the lens edge" + tag, 0.048,
                     s["un_max_inward_edge"] * UM, digits=3, unit="um", note="edge-dip"),
            _num_row(f"un_limbus_{mode}", "baseline", "max outward u_n in the limbus" + tag, 0.26,
                     s["un_max_outward_limbus"] * UM, rel_tol=0.05, unit="um"),
        ]
    s = res["paper"].summary
    L = res["paper"].lens
    p = L["p"]
    lim = (L["s"] > 0.45) & (L["s"] < 0.65)
    pattern = s["p0"] > 0 and s["p_edge"] > 0 and p[lim].min() < 0
    rows += [
        _bound_row("u_max", "baseline", "|u| in the eye", 0.6, s["u_max"] * UM, "um"),
        _bound_row("S_max", "baseline", "stress magnitudes", 4e-5, s["S_abs_max"], "MPa", note="stress-max"),
        _bool_row("p_signs", "baseline", "p > 0 at the centre and the edge, < 0 in the limbus", pattern,
                  f"p(0) = {s['p0']:.3g}, min {s['p_min']:.3g}, edge {s['p_edge']:.3g} MPa"),
        _bound_row("p_abs_max", "baseline", "max |p|", 4e-5 * (1 + 1e-9), float(np.abs(p).max()), "MPa"),
        _num_row("p_jump_R", "baseline", "p is discontinuous 'around r = 0.7' (deformed lens edge R)", 0.7,
                 s["R_lens_edge"], rel_tol=0.05, unit="cm"),
        _bool_row("iterations", "baseline", "converges in 4-10 iterations", 4 <= s["iterations"] <= 10,
                  str(s["iterations"]), note="iterations"),
    ]
    return rows, figs


def run_material(out: Path):
    from .plots.paper import material_figure

    res = {E: _solve(scene("baseline", **{"lens.E": E})) for E in E_LENS_SWEEP}
    ratio = {E: E / 0.2 for E in E_LENS_SWEEP}
    un_max = np.array([np.abs(res[E].surface["u_n"]).max() for E in E_LENS_SWEEP])
    base = res[0.1]
    p_base = base.lens["p"]
    rel_p = {E: (res[E].lens["p"] - p_base) / np.abs(p_base).max() for E in E_LENS_SWEEP}
    r_s, s0 = strip_average(base)
    rel_s = {E: (strip_average(res[E])[1] - s0) / np.abs(s0).max() for E in E_LENS_SWEEP}
    figs = [material_figure(res, ratio, rel_p, rel_s, r_s, out / "material_props.png")]
    doubling = [un_max[i + 1] / un_max[i] for i in range(len(E_LENS_SWEEP) - 1)
                if math.isclose(E_LENS_SWEEP[i + 1], 2 * E_LENS_SWEEP[i])]
    s_max = {E: float(np.max(np.abs(rel_s[E]))) for E in E_LENS_SWEEP}
    E50, soft = 10.0, [E for E in E_LENS_SWEEP if ratio[E] <= 10]
    s50 = res[E50].lens["s"]
    rows = [
        _num_row("doubling_small", "material", "doubling E raises max u_n by 1.98 (small E)", 1.98, doubling[0],
                 note="doubling"),
        _num_row("doubling_25_50", "material", "doubling E raises max u_n by 1.78 (E 25 -> 50)", 1.78,
                 un_max[-1] / un_max[-2], note="doubling"),
        Row("un_microns", "material", "largest normal displacements 'of the order of microns'", "~1 um",
            f"{un_max.max() * UM:.3g} um (E = 50)", "", "differs", "un-microns"),
        _num_row("relp_centre_50", "material", "rel_p at the centre for E = 50", 86, rel_p[E50][0], digits=0,
                 note="rel-p"),
        _num_row("relp_limbus_50", "material", "max |rel_p| in the limbus for E = 50", 109,
                 float(np.abs(rel_p[E50][(s50 > 0.45) & (s50 < 0.65)]).max()), digits=0, note="rel-p"),
        _num_row("relp_soft", "material", "max |rel_p| for E <= 10", 17,
                 max(float(np.abs(rel_p[E]).max()) for E in soft), digits=0, note="rel-p-soft"),
        _num_row("relS_50", "material", "max rel_S_eff (0.02 cm strip) for E = 50", 81, s_max[E50], note="rel-s"),
        _num_row("relS_soft", "material", "max rel_S_eff for E <= 10", 18, max(s_max[E] for E in soft),
                 digits=0, note="rel-s"),
        _num_row("relS_doubling_25_50", "material", "doubling E raises max rel_S_eff by 1.8 (E 25 -> 50)", 1.8,
                 s_max[10.0] / s_max[5.0], digits=1, note="rel-s"),
        _num_row("relS_doubling_small", "material", "doubling E raises max rel_S_eff by 3 (E 1/2 -> 1... smaller E)",
                 3, s_max[0.4] / s_max[0.2], digits=0, note="rel-s"),
        _num_row("relS_r", "material", "largest S_eff change at the beginning of the limbus (r)", 0.5,
                 float(r_s[np.argmax(np.abs(rel_s[E50]))]), rel_tol=0.1, unit="cm"),
        _num_row("Seff_50", "material", "max effective stress for E = 50", 2e-3, res[E50].summary["S_eff_max"],
                 rel_tol=0.25, unit="MPa", note="s-eff-max"),
        _num_row("pmax_50", "material", "max suction pressure for E = 50", 4e-3,
                 float(np.abs(res[E50].lens["p"]).max()), rel_tol=0.1, unit="MPa", note="p-max-50"),
        _num_row("pmax_half", "material", "max suction pressure for E = 1/2", 4e-5,
                 float(np.abs(p_base).max()), rel_tol=0.1, unit="MPa"),
        _bool_row("iter_range", "material", "converges in 4-10 iterations over E = 1/2..50",
                  all(4 <= res[E].summary["iterations"] <= 10 for E in E_LENS_SWEEP),
                  ", ".join(str(res[E].summary["iterations"]) for E in E_LENS_SWEEP), note="iterations"),
        _bool_row("Seff_range", "material", "max effective stress in [0.02, 2]e-3 MPa over E = 1/2..50",
                  0.02e-3 <= min(r.summary["S_eff_max"] for r in res.values())
                  and max(r.summary["S_eff_max"] for r in res.values()) <= 2e-3,
                  f"[{min(r.summary['S_eff_max'] for r in res.values()):.3g}, "
                  f"{max(r.summary['S_eff_max'] for r in res.values()):.3g}] MPa", note="s-eff-max"),
        _num_row("pmax_ratio", "material", "max suction pressure at E = 50 is ~100x that at E = 1/2", 100,
                 float(np.abs(res[E50].lens["p"]).max() / np.abs(p_base).max()), rel_tol=0.1, note="p-max-50"),
    ]
    return rows, figs


def run_thickness(out: Path):
    from .plots.paper import thickness_figure

    const = _solve(scene("baseline"))
    vary = _solve(scene("varying_thickness"))
    figs = [thickness_figure(const, vary, out / "thickness.png")]
    sc, sv = const.summary, vary.summary
    rows = [
        _bool_row("thick_p_centre", "thickness", "the varying lens has a smaller p at the centre",
                  sv["p0"] < sc["p0"], f"{sv['p0']:.3g} vs {sc['p0']:.3g} MPa"),
        _bool_row("thick_p_edge", "thickness", "the varying lens has a smaller p at the edge",
                  sv["p_edge"] < sc["p_edge"], f"{sv['p_edge']:.3g} vs {sc['p_edge']:.3g} MPa"),
        _bool_row("thick_un_centre", "thickness", "the varying lens deforms the centre less",
                  sv["un_max_inward_center"] < sc["un_max_inward_center"],
                  f"{sv['un_max_inward_center'] * UM:.3g} vs {sc['un_max_inward_center'] * UM:.3g} um"),
    ]
    return rows, figs


def run_shapes(out: Path):
    from .plots.paper import shapes_figure

    res = {(e, l): _solve(scene("baseline", **{"eye.shape": e, "lens.shape": l})) for e in EYES for l in LENSES}
    figs = [shapes_figure(res, EYES, LENSES, out / "shapes.png")]
    p_all = np.concatenate([r.lens["p"] for r in res.values()])
    rows = [_bool_row("shapes_p_range", "shapes", "p lies in [-8, 6]e-5 MPa for all shapes and lenses",
                      -8e-5 <= p_all.min() and p_all.max() <= 6e-5,
                      f"[{p_all.min():.3g}, {p_all.max():.3g}] MPa")]
    cornea_trend = all(res[("flat_cornea", l)].summary["p0"] > res[("average", l)].summary["p0"]
                       > res[("steep_cornea", l)].summary["p0"] for l in LENSES)
    sclera_edge = all(abs(res[("average", l)].summary["p_edge"]) > abs(res[("flat_sclera", l)].summary["p_edge"])
                      for l in LENSES)
    # strip averages, as the paper's figures use, so the lens-edge jump does not decide the ranking
    s_eff = {k: float(np.nanmax(strip_average(r)[1])) for k, r in res.items()}
    rows += [
        _bool_row("cornea_trend", "shapes", "p(0) falls from flat to steep cornea (every lens)", cornea_trend,
                  "for every lens" if cornea_trend else "not for every lens"),
        _bool_row("sclera_edge", "shapes", "|p| at the lens edge is larger on the average than on the flat sclera",
                  sclera_edge, "for every lens" if sclera_edge else "not for every lens"),
        _bool_row("seff_largest", "shapes", "flat cornea + flat lens give the largest effective stress (0.02 cm strip average)",
                  max(s_eff, key=s_eff.get) == ("flat_cornea", "flat"), "+".join(max(s_eff, key=s_eff.get)),
                  note="seff-largest"),
    ]
    exception = ("flat_sclera", "flat")
    stretched = [k for k, r in res.items() if r.lens["eta_r"][-1] > 0]
    rows.append(_bool_row("edge_stretch", "shapes",
                          "lens stretched at the edge except average cornea + flat sclera + flat lens",
                          set(res) - set(stretched) == {exception},
                          "compressed at the edge: " + (", ".join("+".join(k) for k in set(res) - set(stretched)) or "none")))
    r_min = {k: r.summary["r_p_min"] for k, r in res.items()}
    inside = all(0.5 < v < 0.6 for v in r_min.values())
    rows.append(_bool_row("p_min_location", "shapes", "global min of p lies in 0.5 < r < 0.6 for every shape", inside,
                          f"r(min p) in [{min(r_min.values()):.3f}, {max(r_min.values()):.3f}] cm", note="p-min-location"))
    trend = all(res[(e, "flat")].summary["p0"] > res[(e, "average")].summary["p0"] > res[(e, "steep")].summary["p0"]
                and res[(e, "flat")].summary["p_edge"] < res[(e, "steep")].summary["p_edge"] for e in EYES)
    rows.append(_bool_row("lens_trend", "shapes", "p(0) falls and p_edge rises from flat to steep lens", trend,
                          "for every eye" if trend else "not for every eye"))
    return rows, figs


def run_heterogeneous(out: Path):
    from .plots.geometry import modulus_figure
    from .plots.results import standard_figure, stresses_figure

    hom = _solve(scene("baseline"))
    het = _solve(scene("heterogeneous"))
    figs = [modulus_figure(Scene().eye_shape(), out / "modulus.png"),
            standard_figure(het, out / "standard_YM.png"), stresses_figure(het, out / "stresses_YM.png")]
    sh, se = hom.summary, het.summary
    p_rel = float(np.max(np.abs(het.lens["p"] - hom.lens["p"])) / np.abs(hom.lens["p"]).max())
    peak = {name: float(het.surface["u_abs"][m(het)].max() / hom.surface["u_abs"][m(hom)].max())
            for name, m in (("cornea", lambda r: r.surface["r"] <= 0.4),
                            ("limbus", lambda r: (r.surface["r"] > 0.4) & (r.surface["r"] < 0.65)))}
    dH = {k: float(np.max(np.abs(het.lens[k] - hom.lens[k]))) for k in ("H_1", "H_2")}
    z_hom, z_het = axis_sign_change(hom), axis_sign_change(het)
    rows = [
        _num_row("het_p_rel", "heterogeneous", "max relative difference of p hom vs het (at r = 0), %", 0.02,
                 100 * abs(se["p0"] - sh["p0"]) / abs(sh["p0"]), digits=2, note="het-p"),
        _num_row("het_peak_cornea", "heterogeneous", "peak |u| on the cornea 6x the homogeneous one", 6,
                 peak["cornea"], rel_tol=0.1),
        _num_row("het_peak_limbus", "heterogeneous", "peak |u| in the limbus 6x the homogeneous one", 6,
                 peak["limbus"], rel_tol=0.1),
        _num_row("het_dH1", "heterogeneous", "max difference of H' hom vs het", 2e-4, dH["H_1"], rel_tol=0.5,
                 note="het-H"),
        _num_row("het_dH2", "heterogeneous", "max difference of H'' hom vs het", 1e-2, dH["H_2"], rel_tol=0.5,
                 unit="1/cm", note="het-H"),
        _num_row("zero_contour_hom", "heterogeneous", "zero contour of u_z on the axis, homogeneous", -0.8, z_hom,
                 rel_tol=0.1, unit="cm"),
        _num_row("zero_contour_het", "heterogeneous", "zero contour of u_z on the axis, heterogeneous", -0.6, z_het,
                 rel_tol=0.15, unit="cm"),
        _num_row("het_u_ratio", "heterogeneous", "displacement in the eye up to 7x", 7, se["u_max"] / sh["u_max"],
                 rel_tol=0.1),
        _num_row("het_S_ratio", "heterogeneous", "stresses up to 4x", 4, se["S_abs_max"] / sh["S_abs_max"],
                 rel_tol=0.1),
        _num_row("het_u_centre", "heterogeneous", "about 4 um in the cornea", 4,
                 float(np.abs(het.surface["u_abs"][het.surface["r"] <= 0.4]).max()) * UM, rel_tol=0.25, unit="um"),
        _num_row("het_u_limbus", "heterogeneous", "about 2 um in the limbus", 2,
                 float(np.abs(het.surface["u_abs"][(het.surface["r"] > 0.4) & (het.surface["r"] < 0.65)]).max()) * UM,
                 rel_tol=0.25, unit="um"),
        Row("het_p_rel_max", "heterogeneous", "(ours) max |p_het - p_hom| / max |p_hom|", "-", f"{p_rel:.2%}", "",
            "ours", "het-p"),
    ]
    return rows, figs


def run_mesh(out: Path):
    from .plots.paper import mesh_study_figure

    sizes = (0.02, 0.012, 0.008, 0.006, 0.004, 0.0026, 0.0015, 0.0011, 0.0007)  # ~340 ... ~13,800 vertices
    res = {h: _solve(scene("baseline", **{"mesh.size": h, "output.stresses": False})) for h in sizes}
    finest = res[sizes[-1]]
    r_f, u_f = finest.surface["r"], finest.surface["u_abs"]
    err = {h: float(np.abs(np.interp(r_f, r.surface["r"], r.surface["u_abs"]) - u_f).max()) for h, r in res.items()}
    figs = list(mesh_study_figure(res, err, out / "grid_refinement.png", out / "grid_refinement_profiles.png"))
    paper_like = min(res, key=lambda h: abs(res[h].summary["n_vertices"] - 2806))
    rows = [
        _bound_row("mesh_2806", "mesh", f"the ~2806-vertex mesh ({res[paper_like].summary['n_vertices']} here) "
                   "differs from the finest by about 0.001 um", 0.002, err[paper_like] * UM, "um"),
    ]
    return rows, figs


RUNNERS = {"geometry": run_geometry, "baseline": run_baseline, "material": run_material,
           "thickness": run_thickness, "shapes": run_shapes, "heterogeneous": run_heterogeneous, "mesh": run_mesh}


def _run_one(name: str, out: str):
    t0 = time.perf_counter()
    rows, figs = RUNNERS[name](Path(out))
    return name, [asdict(r) for r in rows], [str(f) for f in figs], time.perf_counter() - t0


def run(out="out/paper", only=None, workers: int = 2, log=print, overwrite: bool = False,
        progress: bool = True) -> list[Row]:
    """Run the scenarios (all, or ``only``), write figures and the comparison; return the rows.

    ``out`` is committed whole when every scenario is done (see :mod:`eyelens.folders`).
    ``progress``: a bar of the scenarios on stderr, naming those running (the baseline alone
    takes about 10 s), and a line per scenario done; ``log`` gets those lines and the closing one."""
    with folders.staged(out, "paper", overwrite=overwrite) as stage:
        return _run_into(stage, Path(out), only, workers, log, progress)


def _run_into(out: Path, final: Path, only, workers, log, progress) -> list[Row]:
    names = [n for n in SCENARIOS if not only or n in only]
    rows: dict[str, list[Row]] = {}
    t0 = time.perf_counter()
    with spawn_pool(max(1, workers)) as ex, bar(len(names), "paper", unit="scenario", enabled=progress) as b:
        running = {ex.submit(_run_one, name, str(out)): name for name in names}  # spawned: see eyelens.pool
        while running:
            _show_running(b, running)
            tick(b)
            done, _ = wait(running, timeout=1.0, return_when=FIRST_COMPLETED)
            for f in done:
                del running[f]
                name, rs, figs, dt = f.result()
                rows[name] = [Row(**r) for r in rs]
                _show_running(b, running)
                b.update(1)
                if progress:
                    with above(b):
                        log(f"  {name:<14s} {dt:6.1f} s  {len(rs)} statements, "
                            f"figures: {', '.join(Path(f).name for f in figs)}")
    ordered = [r for n in names for r in rows[n]]  # the scenario order, whatever order they finished in
    write_comparison(ordered, out)
    n_ok = sum(r.verdict == "agrees" for r in ordered)
    log(f"eyelens paper: {n_ok}/{len(ordered)} statements agree; {time.perf_counter() - t0:.1f} s; "
        f"see {final / 'comparison.md'}")
    return ordered



def _show_running(b, running: dict):
    names = [n for f, n in running.items() if f.running()]
    b.set_postfix_str(f"running: {', '.join(names)}" if names else "", refresh=False)
