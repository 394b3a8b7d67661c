"""Does the P2 displacement formulation of the eye lock as nu_eye -> 1/2 on this problem?

Reference: a Taylor-Hood P2-P1 mixed displacement-pressure formulation on the same meshes,
assembled here independently in numpy/scipy (collapsed Gauss quadrature, its own shape
functions), r-weighted with the hoop terms (docs/derivations.md D8.2):

    int 2 mu eps(u):eps(w) r + int p div(w) r = f(w),   int div(u) q r - int p q / lambda r = 0,

p = lambda div u the pressure, continuous P1 on the triangle corners; Taylor-Hood is inf-sup
stable, so it does not lock for any lambda. The same assembly with p eliminated (the pure
displacement form) is checked against the C++ solver first: if they agree, any difference
between the mixed and the displacement answers is the formulation, not the code.

For nu = 0.49, 0.499, 0.4999 (and 0.49999, to show the trend), E = 1/2 and 50 and two meshes, the lens-eye coupling is run to
convergence with each eye (the C++ lens, the staggered plain iteration in Python: both
converge in <= 16 iterations at these E), and the headline numbers are compared: the u_n
profile on Gamma_out, the max inward/outward u_n, p(0) and min p, max |S_ij| and max S_eff of
the r-weighted P1 stress projection, computed the same way for both.

Usage: ``PYTHONPATH=python python bench/locking.py``; writes bench/results/locking.md.
"""
from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

import eyelens
from eyelens import _core, geometry
from eyelens.eye import Eye
from eyelens.meshing import mesh_eye
from eyelens.lens import default_grid as lens_grid

HERE = Path(__file__).resolve().parent


# -- reference element ----------------------------------------------------------------------
def collapsed_gauss(n: int = 5):
    """Points (xi, eta) and weights (summing to 1/2) on the reference triangle: Gauss-Legendre
    on the square mapped by (u, v) -> (u, v (1 - u)); exact for degree 2n - 2 and more."""
    x, w = np.polynomial.legendre.leggauss(n)
    x, w = 0.5 * (x + 1), 0.5 * w
    U, V = np.meshgrid(x, x, indexing="ij")
    W = np.outer(w, w) * (1 - U)
    return np.column_stack([U.ravel(), (V * (1 - U)).ravel()]), W.ravel()


def p2_basis(xi):
    """N (Q, 6) and dN/d(xi, eta) (Q, 6, 2), nodes v0 v1 v2 m01 m12 m20, L1 = xi, L2 = eta."""
    a, b = xi[:, 0], xi[:, 1]
    c = 1 - a - b
    N = np.column_stack([c * (2 * c - 1), a * (2 * a - 1), b * (2 * b - 1), 4 * c * a, 4 * a * b, 4 * b * c])
    da = np.column_stack([1 - 4 * c, 4 * a - 1, 0 * a, 4 * (c - a), 4 * b, -4 * b])
    db = np.column_stack([1 - 4 * c, 0 * a, 4 * b - 1, -4 * a, 4 * a, 4 * (c - b)])
    return N, np.stack([da, db], axis=2)


class Assembly:
    """Element geometry at the quadrature points and the r-weighted forms of docs/derivations.md D8.2."""

    def __init__(self, mesh, n_gauss: int = 5):
        self.mesh = mesh
        self.x = np.asarray(mesh.points, float)
        self.tri = np.asarray(mesh.triangles)
        self.N_nodes = self.x.shape[0]
        corners = np.unique(self.tri[:, :3])
        # pressure dofs: the triangle corners, renumbered 0..n_p-1
        self.p_index = -np.ones(self.N_nodes, dtype=np.int64)
        self.p_index[corners] = np.arange(corners.size)
        self.n_p = corners.size
        xi, w = collapsed_gauss(n_gauss)
        N, dN = p2_basis(xi)
        X = self.x[self.tri]                                     # (M, 6, 2)
        J = np.einsum("mia,qib->mqab", X, dN)                    # d(r, z)/d(xi, eta)
        det = J[..., 0, 0] * J[..., 1, 1] - J[..., 0, 1] * J[..., 1, 0]
        if np.any(det <= 0):
            raise ValueError("inverted element")
        Jinv = np.linalg.inv(J)
        self.g = np.einsum("qib,mqba->mqia", dN, Jinv)           # dN/d(r, z): (M, Q, 6, 2)
        self.N = N
        self.r = np.einsum("qi,mi->mq", N, X[..., 0])
        self.wr = w[None, :] * det * self.r                        # w detJ r
        self.phi = np.column_stack([1 - xi[:, 0] - xi[:, 1], xi[:, 0], xi[:, 1]])  # P1 on corners
        M, Q = self.r.shape
        B = np.zeros((M, Q, 4, 12))
        B[:, :, 0, 0::2] = self.g[..., 0]
        B[:, :, 1, 1::2] = self.g[..., 1]
        B[:, :, 2, 0::2] = N[None] / self.r[..., None]
        B[:, :, 3, 0::2] = self.g[..., 1]
        B[:, :, 3, 1::2] = self.g[..., 0]
        self.B = B                                                # strains (e_rr, e_zz, e_tt, g_rz)
        self.dofs = np.stack([2 * self.tri, 2 * self.tri + 1], axis=2).reshape(M, 12)
        self.pdofs = self.p_index[self.tri[:, :3]]

    def _coo(self, Ke, rows, cols, shape):
        R = np.broadcast_to(rows[:, :, None], Ke.shape).ravel()
        C = np.broadcast_to(cols[:, None, :], Ke.shape).ravel()
        return sp.csr_matrix((Ke.ravel(), (R, C)), shape=shape)

    def forms(self, mu: float, lam: float):
        """A = int 2 mu eps:eps r (shear part), Bd = int q div(u) r, C = int p q r (P1 mass)."""
        Dmu = np.diag([2 * mu, 2 * mu, 2 * mu, mu])
        Ae = np.einsum("mqai,ab,mqbj,mq->mij", self.B, Dmu, self.B, self.wr)
        div = self.B[:, :, 0] + self.B[:, :, 1] + self.B[:, :, 2]          # (M, Q, 12)
        Be = np.einsum("qk,mqj,mq->mkj", self.phi, div, self.wr)
        Ce = np.einsum("qk,ql,mq->mkl", self.phi, self.phi, self.wr)
        Ve = np.einsum("mqi,mqj,mq->mij", div, div, self.wr)               # int div div r
        n2 = 2 * self.N_nodes
        A = self._coo(Ae, self.dofs, self.dofs, (n2, n2))
        Bd = self._coo(Be, self.pdofs, self.dofs, (self.n_p, n2))
        C = self._coo(Ce, self.pdofs, self.pdofs, (self.n_p, self.n_p))
        V = self._coo(Ve, self.dofs, self.dofs, (n2, n2))
        return A, Bd, C, V

    def free(self):
        fixed = np.zeros(2 * self.N_nodes, bool)
        fixed[2 * np.asarray(self.mesh.axis_nodes)] = True
        fixed[2 * np.asarray(self.mesh.bottom_nodes) + 1] = True
        return np.flatnonzero(~fixed)


class PyEye:
    """Eye solves with the numpy assembly: ``formulation`` "displacement" (lambda div div in the
    matrix) or "mixed" (Taylor-Hood). E_eye homogeneous."""

    def __init__(self, asm: Assembly, nu: float, E: float, formulation: str):
        self.asm, self.formulation = asm, formulation
        self.lam, self.mu = E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))
        A, Bd, C, V = asm.forms(self.mu, self.lam)
        self.free = asm.free()
        n2 = 2 * asm.N_nodes
        if formulation == "displacement":
            K = (A + self.lam * V).tocsc()[self.free][:, self.free]
        else:
            Bf = Bd.tocsc()[:, self.free]
            K = sp.bmat([[A.tocsc()[self.free][:, self.free], Bf.T], [Bf, -C / self.lam]], format="csc")
        self.n2 = n2
        self.lu = spla.splu(K.tocsc())

    def solve(self, f):
        """Nodal (u_r, u_z) (N, 2) and the P1 pressure at the corners (None: displacement)."""
        rhs = f[self.free]
        if self.formulation == "mixed":
            rhs = np.concatenate([rhs, np.zeros(self.asm.n_p)])
        x = self.lu.solve(rhs)
        u = np.zeros(self.n2)
        u[self.free] = x[: self.free.size]
        return u.reshape(-1, 2), (x[self.free.size:] if self.formulation == "mixed" else None)

    def stresses(self, u, p):
        """(S_rr, S_zz, S_tt, S_rz) at the corners by r-weighted L2 projection onto P1, and S_eff."""
        a = self.asm
        ue = u.reshape(-1)[a.dofs]                                    # (M, 12)
        eps = np.einsum("mqaj,mj->mqa", a.B, ue)                      # (M, Q, 4)
        if p is None:
            pq = self.lam * (eps[..., 0] + eps[..., 1] + eps[..., 2])
        else:
            pq = np.einsum("qk,mk->mq", a.phi, p[a.pdofs])
        S = np.stack([pq + 2 * self.mu * eps[..., 0], pq + 2 * self.mu * eps[..., 1],
                      pq + 2 * self.mu * eps[..., 2], self.mu * eps[..., 3]], axis=-1)
        Me = np.einsum("qk,ql,mq->mkl", a.phi, a.phi, a.wr)
        M = a._coo(Me, a.pdofs, a.pdofs, (a.n_p, a.n_p)).tocsc()
        rhs = np.zeros((a.n_p, 4))
        be = np.einsum("qk,mqc,mq->mkc", a.phi, S, a.wr)
        for k in range(3):
            np.add.at(rhs, a.pdofs[:, k], be[:, k])
        Sn = spla.splu(M).solve(rhs)
        Srr, Szz, Stt, Srz = Sn.T
        Seff = np.sqrt(0.5 * ((Srr - Szz) ** 2 + (Szz - Stt) ** 2 + (Stt - Srr) ** 2) + 3 * Srz**2)
        return Sn, Seff


# -- the coupled problem with a Python eye ----------------------------------------------------
def couple(solve_eye, load, surface_nodes, points, eye_shape, lens_shape, tau, E_lens, grid,
           eps=1e-6, knot=0.04, max_it=100):
    """The paper's plain staggered iteration (docs/derivations.md D10, D11) around any eye solver."""
    h_core, g_core, t_core = eye_shape.core, lens_shape.core, tau.core
    opt = _core.LensOptions(rtol=1e-10, atol=1e-16)
    r_nodes = points[surface_nodes, 0]
    u = np.zeros_like(points)
    delta, p_prev, extra = None, None, None
    for n in range(1, max_it + 1):
        L = _core.solve_lens(h_core, delta, g_core, t_core, E_lens, 0.49, list(grid), opt)
        R = r_nodes + u[surface_nodes, 0]
        keep = R < eye_shape.R_eye
        Rk, rk = R[keep], r_nodes[keep]
        assert np.all(np.diff(Rk) > 0), "surface map not increasing"
        f = load(np.interp(L.R, Rk, rk), np.asarray(L.p), float(np.interp(L.R_edge, Rk, rk)))
        u_new, extra = solve_eye(f)
        p = np.asarray(L.p)
        done = n >= 2 and max(np.abs(u_new - u).max() / np.abs(u).max(),
                              np.abs(p - p_prev).max() / np.abs(p_prev).max()) < eps
        u, p_prev = u_new, p
        R = r_nodes + u[surface_nodes, 0]
        keep = R < eye_shape.R_eye
        d = eye_shape.h(r_nodes[keep]) + u[surface_nodes[keep], 1] - eye_shape.h(R[keep])
        delta = _core.EvenSpline.fit(list(R[keep]), list(d), knot, 0.95)
        if done:
            return u, extra, L, n
    raise RuntimeError("no convergence")


def headline(u, S, Seff, L, surface_nodes, points, eye_shape, corners):
    r = points[surface_nodes, 0]
    nr, nz = eye_shape.normal(np.clip(r, 0, eye_shape.R_eye))
    un = u[surface_nodes, 0] * nr + u[surface_nodes, 1] * nz
    return {"un": un, "un_in_c": float((-un[r <= 0.4]).max()), "un_out_l": float(un[(r > 0.4) & (r < 0.65)].max()),
            "p0": float(L.p[0]), "p_min": float(np.min(L.p)), "S_abs": float(np.abs(S).max()), "S_eff": float(Seff.max())}


def main():
    eye_shape, lens_shape = geometry.eye("average"), geometry.lens("average")
    tau = geometry.Thickness.constant(100.0)
    grid = lens_grid(lens_shape.R_lens, 0.001)
    rows, checks = [], []
    t0 = time.perf_counter()
    for size in (0.004, 0.002):
        mesh = mesh_eye(eye_shape, size=size)
        asm = Assembly(mesh)
        cpp = Eye(mesh, nu=0.49, E=0.2)
        # the two quadratures integrate r detJ (a polynomial) exactly: the same area moment
        checks.append(("sum w detJ r (numpy / C++) - 1", float(asm.wr.sum() / cpp.solver.quadrature_weights().sum() - 1)))
        surf = np.asarray(cpp.solver.surface_nodes(), dtype=np.int64)
        corners = np.unique(asm.tri[:, :3])
        for nu in (0.49, 0.499, 0.4999, 0.49999):  # the last beyond the issue's range, for the trend
            cpp = Eye(mesh, nu=nu, E=0.2)
            disp = PyEye(asm, nu, 0.2, "displacement")
            mixed = PyEye(asm, nu, 0.2, "mixed")
            f = cpp.load(np.linspace(0, 0.72, 50), 3e-5 * np.cos(np.linspace(0, 0.72, 50) * 6), 0.72)
            u_c, u_d = cpp.solve(f), disp.solve(f)[0]
            checks.append((f"nu = {nu}, h = {size}: |u_numpy - u_C++| / |u|, same load",
                           float(np.abs(u_d - u_c).max() / np.abs(u_c).max())))
            for E in (0.5, 50):
                E_lens = 0.2 * E
                res = {}
                for name, eye in (("displacement", disp), ("mixed", mixed)):
                    u, pr, L, n = couple(eye.solve, cpp.load, surf, asm.x, eye_shape, lens_shape, tau, E_lens, grid)
                    S, Seff = eye.stresses(u, pr)
                    res[name] = (headline(u, S, Seff, L, surf, asm.x, eye_shape, corners), n)
                hd, hm = res["displacement"][0], res["mixed"][0]
                row = {"size": size, "n_vertices": mesh.n_vertices, "nu": nu, "E": E,
                       "it": f"{res['displacement'][1]}/{res['mixed'][1]}",
                       "un_profile": float(np.abs(hd["un"] - hm["un"]).max() / np.abs(hm["un"]).max())}
                for k in ("un_in_c", "un_out_l", "p0", "p_min", "S_abs", "S_eff"):
                    row[k] = hd[k] / hm[k] - 1
                row["S_abs_mixed"] = hm["S_abs"]
                rows.append(row)
                print(row, flush=True)
    md = report(rows, checks, time.perf_counter() - t0)
    (HERE / "results").mkdir(exist_ok=True)
    (HERE / "results" / "locking.md").write_text(md)
    print(md)


def report(rows, checks, wall):
    worst = max(max(abs(v) for k, v in r.items() if k in ("un_profile", "un_in_c", "un_out_l", "p0", "p_min",
                                                             "S_abs", "S_eff")) for r in rows)
    lines = ["# Locking of the P2 displacement eye as nu -> 1/2", "",
             "Generated by `bench/locking.py` "
             f"({wall:.0f} s). Relative differences displacement / mixed - 1 of the coupled solution "
             "(u_n profile: max over Gamma_out of |u_n^disp - u_n^mixed| / max |u_n^mixed|).", "",
             "Checks of the numpy assembly:", ""]
    lines += [f"* {name}: {v:.2e}" for name, v in checks]
    lines += ["", "| mesh size [cm] | vertices | nu | E | iterations disp/mixed | u_n profile | max inward u_n (r<=0.4) | "
              "max outward u_n (limbus) | p(0) | min p | max abs S_ij | max S_eff | max abs S_ij mixed [MPa] |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['size']} | {r['n_vertices']} | {r['nu']} | {r['E']} | {r['it']} | {r['un_profile']:.1e} | "
                     f"{r['un_in_c']:+.1e} | {r['un_out_l']:+.1e} | {r['p0']:+.1e} | {r['p_min']:+.1e} | "
                     f"{r['S_abs']:+.1e} | {r['S_eff']:+.1e} | {r['S_abs_mixed']:.3e} |")
    worst4 = max(max(abs(v) for k, v in r.items() if k in ("un_profile", "un_in_c", "un_out_l", "p0", "p_min",
                                                              "S_abs", "S_eff")) for r in rows if r["nu"] <= 0.4999)
    lines += ["", f"Largest difference for nu <= 0.4999: {worst4:.2e} ({100 * worst4:.3g} %); over all rows "
              f"(nu up to 0.49999): {worst:.2e} ({100 * worst:.3g} %)."]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.exit(main())
