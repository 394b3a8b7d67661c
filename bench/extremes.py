"""Extremes grid: does every scene at and beyond the paper's range either converge to a
physically consistent answer or stop with a reason?

The paper stops at E = E_lens/E_eye = 50 and nu = 0.49. This grid goes to E = 1e-3 ... 1e3,
nu_eye up to 0.4999, constant thickness 10-500 um and the paper's varying profile, lens base
curves K_lens 0.70-1.10 cm and radii R_lens 0.60-0.75 cm (with the preset sag kept, or adjusted
so the lens ellipse stays valid), every eye and lens shape, homogeneous and heterogeneous eyes,
and meshes from the coarsest to the finest the scene accepts: one axis at a time, plus selected
cross products (see :func:`cases`).

Every case runs in a worker process with a time limit. Its outcome is one of

* ``converged``: the coupling converged and :func:`check_result` found the answer consistent
  (finite, residual below eps, lens unfolded, pressure self-equilibrated, deformed surface
  monotone);
* ``refused``: the scene was rejected with a ParameterError naming the key (an invalid lens,
  a mesh too coarse for the spline, ...);
* ``no_lens``: no conforming lens on the undeformed eye (SolverError: no root, the lens leaves
  the surface, integration failure);
* ``not_converged``: the coupling stopped (diverged / stalled / max_iterations / the lens on a
  deformed eye), with its residual history in ``detail``;
* bad outcomes, each a bug: ``inconsistent`` (converged but a check failed), ``nan`` (a
  non-finite number in a returned result), ``crash`` (any other exception, or the worker
  died), ``timeout``.

Usage: ``PYTHONPATH=python python bench/extremes.py [--workers 2] [--timeout 300]
[--groups E nu ...]``. Writes ``bench/results/extremes.csv`` (one row per case) and
``extremes.md`` (summary counts, the convergence envelope, iterations against E for each
relaxation, the knot-spacing comparison and the table of every case).
"""
from __future__ import annotations

import argparse
import csv
import math
import multiprocessing as mp
import sys
import time
import traceback
from collections import Counter, defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"

E_EYE = 0.2                                   # MPa: E ratios below are E_lens / 0.2
E_RATIOS = [float(f"{10 ** (k / 3):.4g}") for k in range(-9, 10)]   # 1e-3 ... 1e3, 19 values
NUS = [0.3, 0.45, 0.49, 0.499, 0.4999]
TAUS = [10, 20, 35, 50, 75, 100, 150, 200, 300, 400, 500]            # um
K_LENS = [round(0.70 + 0.025 * k, 3) for k in range(17)]             # 0.70 ... 1.10 cm
R_LENS = [0.60, 0.625, 0.65, 0.675, 0.70, 0.725, 0.75]
EYES = ["flat_cornea", "average", "steep_cornea", "flat_sclera"]
LENSES = ["flat", "average", "steep"]
MESH_SIZES = [0.2, 0.15, 0.1, 0.05, 0.02, 0.012, 0.004, 0.002, 0.001, 5e-4, 2e-4]  # cm: the scene's range
METHODS = {"none": {"solver.relaxation": "none"},
           "fixed 0.5": {"solver.relaxation": "fixed", "solver.omega": 0.5},
           "aitken": {"solver.relaxation": "aitken"},
           "anderson": {"solver.relaxation": "anderson"}}
BAD = ("inconsistent", "nan", "crash", "timeout")

# The average lens's sag as a fraction of R^2/K: z_lens = -Q R^2 / K keeps the lens ellipse's
# shape (a/R = Q / sqrt(2Q - 1)) when K or R change; valid lenses need 1/2 < Q < 1
# (eyelens.geometry.LensShape). The three presets have Q = 0.625-0.661.
Q_AVERAGE = 0.3630 * 0.87 / 0.7**2


def adjusted_z(K: float, R: float) -> float:
    return round(-Q_AVERAGE * R * R / K, 6)


@dataclass
class Case:
    id: str
    group: str
    keys: dict                 # dotted scene keys on top of BASE
    timeout: float = 0.0       # 0: the run's default
    tags: dict = field(default_factory=dict)   # axis values, for the envelope tables


# Every case: stresses on (for max|S|), the strip off (it only post-processes), fields kept for
# the strain check but not the figures.
BASE = {"output.strip": False, "output.figures": False, "output.vtu": False}


def _E(ratio):
    return {"lens.E": float(f"{ratio * E_EYE:.6g}")}


def cases() -> list[Case]:
    out: list[Case] = []

    def add(group, keys, timeout=0.0, **tags):
        name = ",".join(f"{k.split('.')[-1]}={v}" for k, v in tags.items())
        out.append(Case(f"{group}:{name}", group, keys, timeout, tags))

    # E, one at a time, for each relaxation (iterations against E)
    for m, mk in METHODS.items():
        for e in E_RATIOS:
            add("E", {**_E(e), **mk}, E=e, method=m)
    # nu_eye x E
    for nu in NUS:
        for e in (1e-3, 0.1, 0.5, 5, 50, 500, 1000):
            add("nu", {**_E(e), "eye.nu": nu}, nu=nu, E=e)
    # thickness x E (u depends on E tau for a constant profile: tau 500 at E 1000 is the
    # stiffest lens of the grid, like E = 5000 at 100 um)
    for tau in TAUS + ["paper"]:
        tk = {"lens.thickness.profile": "paper"} if tau == "paper" else {"lens.thickness.tau": float(tau)}
        for e in (1e-3, 0.5, 5, 50, 200, 1000):
            add("tau", {**_E(e), **tk}, tau=tau, E=e)
    # base curve: preset sag kept (invalid or non-conforming lenses must be refused) or adjusted
    for K in K_LENS:
        for z in ("kept", "adjusted"):
            zk = {} if z == "kept" else {"lens.z_lens": adjusted_z(K, 0.7)}
            for e in (0.5, 50, 1000):
                add("K_lens", {**_E(e), "lens.K": K, **zk}, K=K, z=z, E=e)
    # lens radius
    for R in R_LENS:
        for z in ("kept", "adjusted"):
            zk = {} if z == "kept" else {"lens.z_lens": adjusted_z(0.87, R)}
            for e in (0.5, 50, 1000):
                add("R_lens", {**_E(e), "lens.R_lens": R, **zk}, R=R, z=z, E=e)
    # eye x lens shapes
    for eye in EYES:
        for lens in LENSES:
            for e in (0.5, 50, 1000):
                add("shape", {**_E(e), "eye.shape": eye, "lens.shape": lens}, eye=eye, lens=lens, E=e)
    # heterogeneous eye (E relative to E_cornea = 0.2 MPa)
    for nu in (0.49, 0.4999):
        for e in (1e-3, 0.05, 0.5, 5, 50, 500, 1000):
            add("hetero", {**_E(e), "eye.E": "heterogeneous", "eye.nu": nu}, nu=nu, E=e)
    for eye in ("flat_sclera",):  # not defined there: refused
        add("hetero", {"eye.E": "heterogeneous", "eye.shape": eye}, eye=eye, E=0.5)
    add("hetero", {"eye.E": "heterogeneous", "eye.R_eye": 1.1}, eye="R_eye=1.1", E=0.5)
    # meshes, coarsest to finest
    for size in MESH_SIZES:
        for e in (0.5, 50, 1000):
            add("mesh", {**_E(e), "mesh.size": size}, timeout=900.0 if size < 1e-3 else 0.0, size=size, E=e)
    # knot spacing of the smoothing spline at stiff lenses
    for knot in (0.02, 0.04, 0.08):
        for e in (50, 100, 1000):
            add("knot", {**_E(e), "solver.knot_spacing": knot}, knot=knot, E=e)
    # cross products
    for nu in (0.3, 0.4999):
        for tau in (10, 500):
            for e in (1e-3, 1, 1000):
                add("cross", {**_E(e), "eye.nu": nu, "lens.thickness.tau": float(tau)}, nu=nu, tau=tau, E=e)
    for eye in EYES:
        for lens in LENSES:
            for tau in (35, 500):
                add("cross", {**_E(1000), "eye.shape": eye, "lens.shape": lens, "lens.thickness.tau": float(tau)},
                    eye=eye, lens=lens, tau=tau, E=1000)
        for nu in (0.4999,):
            add("cross", {**_E(1000), "eye.shape": eye, "eye.nu": nu}, eye=eye, nu=nu, E=1000)
        add("cross", {**_E(1000), "eye.shape": eye, "lens.thickness.profile": "paper"}, eye=eye, tau="paper", E=1000)
    for eye in EYES:
        for e in (1e-3, 5, 200):
            add("cross", {**_E(e), "eye.shape": eye}, eye=eye, E=e)
        for nu in NUS:
            add("cross", {**_E(50), "eye.shape": eye, "eye.nu": nu}, eye=eye, nu=nu, E=50)
    for K in (0.70, 0.80, 0.90, 1.00, 1.10):
        for e in (5, 200):
            add("cross", {**_E(e), "lens.K": K, "lens.z_lens": adjusted_z(K, 0.7)}, K=K, z="adjusted", E=e)
        for R in (0.60, 0.675, 0.75):
            add("cross", {**_E(50), "lens.K": K, "lens.R_lens": R, "lens.z_lens": adjusted_z(K, R)}, K=K, R=R, E=50)
    for size in (0.1, 0.002):
        for e in (0.5, 1000):
            add("cross", {**_E(e), "mesh.size": size, "eye.nu": 0.4999}, size=size, nu=0.4999, E=e)
    for tau in (10, 500):
        for e in (0.5, 1000):
            add("cross", {**_E(e), "eye.E": "heterogeneous", "lens.thickness.tau": float(tau)}, hetero=True, tau=tau, E=e)
    return out


# -- one case ----------------------------------------------------------------------------------
HEADLINE = ["Sigma", "p0", "p_min", "p_edge", "R_lens_edge", "un_max_inward_center", "un_max_outward_limbus",
            "un_abs_max", "u_max", "S_abs_max", "S_eff_max", "n_vertices"]


def check_result(r, eps: float) -> list[str]:
    """Physical consistency of a converged result; returns the failed checks (empty: fine)."""
    bad = []
    L, s = r.lens, r.surface
    for k, v in r.summary.items():
        if isinstance(v, float) and not math.isfinite(v):
            bad.append(f"summary {k} = {v}")
    for g in ("lens", "surface", "fields"):
        for k, v in getattr(r, g).items():
            a = np.asarray(v)
            if a.dtype.kind == "f" and not np.all(np.isfinite(a)):
                bad.append(f"{g}.{k} not finite")
    if bad:
        return bad
    if r.history and len(r.history["du"]):
        if max(r.history["du"][-1], r.history["dp"][-1]) >= eps:
            bad.append("last relative change above eps")
    R = L["R"]
    if not np.all(np.diff(R) > 0):
        bad.append("lens folds: R_lens(s) not increasing")
    # |T(R_lens)| ~ rtol R_lens is the shooting's floor; 1e-6 cm is 2e-4 of T's scale 0.006 cm.
    if abs(L["residual"]) > 1e-6:
        bad.append(f"lens edge tension T(R_lens) = {L['residual']:.3g} cm")
    # Zero net vertical force (docs/derivations.md D7.4): int p R dR = 0 exactly. The trapezoid rule on the
    # lens grid leaves <= 2.1e-4 of int |p| R dR on smooth pressures (docs/derivations.md D7.4); steep lens edges
    # and stiff lenses put sharp features in p, so the rule's own error is estimated from the
    # grid of double spacing (second order: error ~ (I_h - I_2h) / 3) and allowed twice over.
    f = L["p"] * R
    net, net2 = _trapezoid(R, f), _trapezoid(R[::2] if R.size % 2 else np.r_[R[:-1:2], R[-1]],
                                             f[::2] if f.size % 2 else np.r_[f[:-1:2], f[-1]])
    tot = _trapezoid(R, np.abs(f))
    if tot > 0 and abs(net) > 1e-3 * tot + 2 * abs(net - net2) / 3:
        bad.append(f"pressure not self-equilibrated: {abs(net) / tot:.2e} (quadrature error ~{abs(net - net2) / 3 / tot:.1e})")
    if s:
        m = s["r"] < 0.95
        if not np.all(np.diff(s["r"][m] + s["u_r"][m]) > 0):
            bad.append("deformed surface map r + u_r not increasing")
    if r.summary.get("R_lens_edge", 0) >= r.scene["eye"]["R_eye"]:
        bad.append("deformed lens edge beyond R_eye")
    return bad


def _trapezoid(x, y) -> float:
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(x)))


def _finite_numbers(summary: dict) -> bool:
    return all(math.isfinite(v) for v in summary.values() if isinstance(v, float))


def run_case(keys: dict) -> dict:
    """Solve one case in this process and classify it (see the module docstring)."""
    import eyelens
    from eyelens.errors import ParameterError, SolverError

    t0 = time.perf_counter()
    row = {"outcome": "", "detail": "", "iterations": "", "stop": ""}
    try:
        scene = eyelens.Scene({}, **{**BASE, **keys})
        r = eyelens.solve(scene)
    except ParameterError as e:
        row.update(outcome="refused", detail=str(e))
    except SolverError as e:
        row.update(outcome="no_lens", detail=str(e), stop=str(e).split(":")[0])
    except Exception as e:  # noqa: BLE001 -- classifying everything else is the point
        row.update(outcome="crash", detail=f"{type(e).__name__}: {e} | {traceback.format_exc(limit=3)}")
    else:
        s = r.summary
        row["iterations"] = s["iterations"]
        row.update({k: s.get(k, "") for k in HEADLINE})
        row["stop"] = s["stop_reason"].split(":")[0]
        row["eye_strain_max"] = s.get("eye_strain_max", "")
        row["warnings"] = " / ".join(s.get("warnings", []))
        if not _finite_numbers(s) or not np.all(np.isfinite(r.lens["p"])):
            row.update(outcome="nan", detail=s["stop_reason"])
        elif r.converged:
            bad = check_result(r, scene["solver.eps"])
            row.update(outcome="inconsistent" if bad else "converged", detail="; ".join(bad))
        else:
            row.update(outcome="not_converged", detail=s["stop_reason"])
    row["time_s"] = round(time.perf_counter() - t0, 3)
    return row


# -- the pool: worker processes with a time limit per case -------------------------------------
def _worker(conn):
    while True:
        msg = conn.recv()
        if msg is None:
            return
        conn.send(run_case(msg))


class _Slot:
    def __init__(self, ctx):
        self.ctx = ctx
        self.start()

    def start(self):
        self.conn, child = self.ctx.Pipe()
        self.proc = self.ctx.Process(target=_worker, args=(child,), daemon=True)
        self.proc.start()
        child.close()
        self.case = None

    def kill(self):
        self.proc.kill()   # this process was started here; ending it by its own handle
        self.proc.join()
        self.conn.close()


def run_all(case_list: list[Case], workers: int = 2, timeout: float = 300.0, log=print) -> list[dict]:
    """Run the cases in ``workers`` processes; a case over its limit or whose worker dies is
    recorded (``timeout`` / ``crash``) and its worker replaced."""
    ctx = mp.get_context("spawn")   # fresh interpreters: no gmsh state shared with the parent
    slots = [_Slot(ctx) for _ in range(max(1, workers))]
    todo = list(enumerate(case_list))[::-1]
    rows: dict[int, dict] = {}
    try:
        while todo or any(sl.case for sl in slots):
            for sl in slots:
                if sl.case is None and todo:
                    i, c = todo.pop()
                    sl.case, sl.t0 = (i, c), time.perf_counter()
                    sl.conn.send(c.keys)
            time.sleep(0.01)
            for sl in slots:
                if sl.case is None:
                    continue
                i, c = sl.case
                limit = c.timeout or timeout
                row = None
                if sl.conn.poll():
                    try:
                        row = sl.conn.recv()
                    except EOFError:
                        row = None
                    if row is None:
                        row = {"outcome": "crash", "detail": f"worker died (exit code {sl.proc.exitcode})"}
                        sl.kill()
                        sl.start()
                elif not sl.proc.is_alive():
                    row = {"outcome": "crash", "detail": f"worker died (exit code {sl.proc.exitcode})"}
                    sl.kill()
                    sl.start()
                elif time.perf_counter() - sl.t0 > limit:
                    row = {"outcome": "timeout", "detail": f"no answer within {limit:g} s"}
                    sl.kill()
                    sl.start()
                if row is not None:
                    row.setdefault("time_s", round(time.perf_counter() - sl.t0, 3))
                    rows[i] = {"id": c.id, "group": c.group, **row}
                    sl.case = None
                    log(f"[{len(rows):4d}/{len(case_list)}] {c.id:<60s} {row['outcome']:<14s} "
                        f"it={row.get('iterations', '')!s:>4} {row['time_s']:7.2f}s")
    finally:
        for sl in slots:
            try:
                sl.conn.send(None)
            except (BrokenPipeError, OSError):
                pass
            sl.proc.join(timeout=5)
            if sl.proc.is_alive():
                sl.kill()
    return [rows[i] for i in range(len(case_list))]


# -- reports -----------------------------------------------------------------------------------
COLUMNS = ["id", "group", "outcome", "stop", "iterations", *HEADLINE, "eye_strain_max", "time_s", "detail", "warnings"]


def _fmt(v):
    if isinstance(v, float):
        return f"{v:.5g}"
    return str(v)


def write_csv(rows, path: Path):
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: _fmt(r.get(k, "")) for k in COLUMNS})


def _cell(row):
    o = row["outcome"]
    if o == "converged":
        return str(row["iterations"]) + ("*" if row.get("warnings") else "")
    return {"refused": "R", "no_lens": "L", "not_converged": "F:" + row.get("stop", "")[:8]}.get(o, o.upper())


def markdown(case_list, rows, wall) -> str:
    by_id = {c.id: (c, r) for c, r in zip(case_list, rows)}
    counts = Counter(r["outcome"] for r in rows)
    lines = ["# Extremes grid", "",
             f"{len(rows)} cases, {wall:.0f} s wall time. Generated by `bench/extremes.py`.", "",
             "| outcome | cases |", "|---|---|"]
    for o in ("converged", "refused", "no_lens", "not_converged", *BAD):
        lines.append(f"| {o} | {counts.get(o, 0)} |")
    groups = defaultdict(Counter)
    for r in rows:
        groups[r["group"]][r["outcome"]] += 1
    lines += ["", "| group | " + " | ".join(("converged", "refused", "no_lens", "not_converged", "bad")) + " |",
              "|---|---|---|---|---|---|"]
    for g, c in groups.items():
        lines.append(f"| {g} | {c['converged']} | {c['refused']} | {c['no_lens']} | {c['not_converged']} | "
                     f"{sum(c[b] for b in BAD)} |")
    n_warn = sum(1 for r in rows if r["outcome"] == "converged" and r.get("warnings"))
    lines += ["", f"Of the converged cases, {n_warn} carry the small-strain warning (eye strain above "
              "2 %; `eyelens.post.STRAIN_LIMIT`).", "",
              "Cells below: coupling iterations when converged (* with the strain warning); R refused "
              "(ParameterError), L no conforming lens (SolverError), F:reason not converged.", ""]
    # iterations against E per method
    lines += ["## Iterations against E = E_lens/E_eye (average eye and lens, tau = 100 um, nu = 0.49)", "",
              "| E | " + " | ".join(METHODS) + " |", "|---|" + "---|" * len(METHODS)]
    for e in E_RATIOS:
        cells = []
        for m in METHODS:
            c, r = by_id[f"E:E={e},method={m}"]
            cells.append(_cell(r))
        lines.append(f"| {e:g} | " + " | ".join(cells) + " |")
    lines += _pivot(by_id, "nu", "nu", NUS, "E", (1e-3, 0.1, 0.5, 5, 50, 500, 1000), "nu_eye x E")
    lines += _pivot(by_id, "tau", "tau", TAUS + ["paper"], "E", (1e-3, 0.5, 5, 50, 200, 1000), "thickness [um] x E")
    lines += _table_K(by_id)
    lines += _table_R(by_id)
    lines += ["", "## Knot spacing of the smoothing spline (average eye and lens, tau = 100 um)", "",
              "| knot [cm] | E | iterations | max inward u_n centre [um] | max |u_n| [um] | p(0) [MPa] | max |S| [MPa] |",
              "|---|---|---|---|---|---|---|"]
    for knot in (0.02, 0.04, 0.08):
        for e in (50, 100, 1000):
            c, r = by_id[f"knot:knot={knot},E={e}"]
            num = lambda k, s=1.0: f"{r[k] * s:.5g}" if isinstance(r.get(k), float) else "—"  # noqa: E731
            lines.append(f"| {knot} | {e} | {_cell(r)} | {num('un_max_inward_center', 1e4)} | "
                         f"{num('un_abs_max', 1e4)} | {num('p0')} | {num('S_abs_max')} |")
    lines += ["", "## Every case", "", "| id | outcome | it | max|u_n| [um] | eye strain | time [s] | detail |",
              "|---|---|---|---|---|---|---|"]
    for r in rows:
        un = f"{r['un_abs_max'] * 1e4:.4g}" if isinstance(r.get("un_abs_max"), float) else ""
        st = f"{r['eye_strain_max']:.2g}" if isinstance(r.get("eye_strain_max"), float) else ""
        det = str(r.get("detail", "")).replace("|", "/").replace("\n", " ")
        det = det if len(det) <= 160 else det[:157] + "..."
        lines.append(f"| {r['id']} | {r['outcome']} | {r.get('iterations', '')} | {un} | {st} | {r.get('time_s', '')} | {det} |")
    return "\n".join(lines) + "\n"


def _pivot(by_id, group, rkey, rvals, ckey, cvals, title):
    lines = ["", f"## {title}", "", f"| {rkey} \\ {ckey} | " + " | ".join(f"{v:g}" for v in cvals) + " |",
             "|---|" + "---|" * len(cvals)]
    for rv in rvals:
        cells = [_cell(by_id[f"{group}:{rkey}={rv},{ckey}={cv}"][1]) for cv in cvals]
        lines.append(f"| {rv} | " + " | ".join(cells) + " |")
    return lines


def _table_K(by_id):
    lines = ["", "## Lens base curve K_lens (R_lens = 0.7): sag kept at -0.363 cm / adjusted to -Q R^2/K", "",
             "| K [cm] | kept E=0.5 | kept 50 | kept 1000 | adjusted z [cm] | adj. 0.5 | adj. 50 | adj. 1000 |",
             "|---|---|---|---|---|---|---|---|"]
    for K in K_LENS:
        kept = [_cell(by_id[f"K_lens:K={K},z=kept,E={e}"][1]) for e in (0.5, 50, 1000)]
        adj = [_cell(by_id[f"K_lens:K={K},z=adjusted,E={e}"][1]) for e in (0.5, 50, 1000)]
        lines.append(f"| {K} | " + " | ".join(kept) + f" | {adjusted_z(K, 0.7)} | " + " | ".join(adj) + " |")
    return lines


def _table_R(by_id):
    lines = ["", "## Lens radius R_lens (K = 0.87): sag kept / adjusted", "",
             "| R [cm] | kept E=0.5 | kept 50 | kept 1000 | adjusted z [cm] | adj. 0.5 | adj. 50 | adj. 1000 |",
             "|---|---|---|---|---|---|---|---|"]
    for R in R_LENS:
        kept = [_cell(by_id[f"R_lens:R={R},z=kept,E={e}"][1]) for e in (0.5, 50, 1000)]
        adj = [_cell(by_id[f"R_lens:R={R},z=adjusted,E={e}"][1]) for e in (0.5, 50, 1000)]
        lines.append(f"| {R} | " + " | ".join(kept) + f" | {adjusted_z(0.87, R)} | " + " | ".join(adj) + " |")
    return lines


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--timeout", type=float, default=300.0, help="seconds per case (finest meshes: 900)")
    ap.add_argument("--groups", nargs="+", help="run only these groups (default: all)")
    ap.add_argument("--out", default=str(RESULTS / "extremes"), help="output stem (default: %(default)s)")
    a = ap.parse_args(argv)
    cl = [c for c in cases() if not a.groups or c.group in a.groups]
    t0 = time.perf_counter()
    rows = run_all(cl, a.workers, a.timeout)
    wall = time.perf_counter() - t0
    out = Path(a.out)
    write_csv(rows, out.with_suffix(".csv"))
    if not a.groups:
        out.with_suffix(".md").write_text(markdown(cl, rows, wall))
    counts = Counter(r["outcome"] for r in rows)
    print(f"{len(rows)} cases in {wall:.0f} s: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    return 1 if any(counts[b] for b in BAD) else 0


if __name__ == "__main__":
    sys.exit(main())
