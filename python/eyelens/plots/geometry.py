"""Figures of the model's inputs: ocular surfaces and lenses (the paper's Figure "eye_geometry"),
the varying thickness profile (Figure A1), the mesh, and the heterogeneous Young's modulus.

Lengths in cm, thickness in micrometres, moduli in MPa.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure
from matplotlib.tri import Triangulation

from . import save
from ..geometry import EYE_PRESETS, LENS_PRESETS, Thickness, eye, lens

UM = 1e-4  # um -> cm

_EYE_LABELS = {"flat_cornea": "flat cornea", "average": "average cornea",
               "steep_cornea": "steep cornea", "flat_sclera": "average cornea, flat sclera"}


def _save(fig: Figure, path) -> Path:
    return save(fig, path, dpi=150)


def eye_geometry_plot(eyes=None, lenses=None, base_eye=None, thickness: Thickness | None = None) -> Figure:
    """The figure of :func:`eye_geometry_figure`, not yet saved (its artists carry labels)."""
    eyes = eyes or {n: eye(n) for n in EYE_PRESETS}
    lenses = lenses or {n: lens(n) for n in LENS_PRESETS}
    base_eye = base_eye or eyes.get("average") or next(iter(eyes.values()))
    thickness = thickness or Thickness.constant(100.0)
    fig = Figure(figsize=(15, 4.8), layout="constrained")
    ax_a, ax_b, ax_c = fig.subplots(1, 3, width_ratios=(1.0, 1.0, 1.1))
    for name, e in eyes.items():
        r = _surface_r(e)
        line, = ax_a.plot(r, e.h(r), lw=1.4, label=f"eye {_EYE_LABELS.get(name, name)}")
        rl = np.array([e.r_cornea, e.r_sclera])
        ax_a.plot(rl, e.h(rl), "o", ms=4, mfc="white", color=line.get_color())
    ax_a.set(xlabel="r [cm]", ylabel="z [cm]", aspect="equal")
    ax_a.set_title("A  ocular surfaces z = h(r), true position (o: limbus bounds)", loc="left", fontsize=10)
    ax_a.legend(fontsize=8, loc="lower left")

    r = _surface_r(base_eye)
    ax_b.plot(r, base_eye.h(r), color="k", lw=1.2, label="eye h(r)")
    for name, L in lenses.items():
        rr = np.linspace(0.0, L.R_lens, 400)
        g, tau = L.g(rr), thickness.eval(rr)[0] * UM
        band = ax_b.fill_between(rr, g, g + tau, alpha=0.6, label=f"lens {name} (K = {L.K:g} cm)")
        ax_b.plot(rr, g, color=band.get_facecolor()[0], lw=0.8)
        clearance, = ax_c.plot(rr, (g - base_eye.h(rr)) / UM, lw=1.4, color=band.get_facecolor()[0][:3],
                               label=f"lens {name}")
        clearance.set_gid("clearance")
    for ax in (ax_b, ax_c):
        for rb in (base_eye.r_cornea, base_eye.r_sclera):
            ax.axvline(rb, color="0.6", ls="--", lw=0.8)
    r_max = 1.15 * max(L.R_lens for L in lenses.values())
    z_lo = float(base_eye.h(min(r_max, base_eye.R_eye)))
    ax_b.set(xlabel="r [cm]", ylabel="z [cm]", aspect="equal", xlim=(0, r_max), ylim=(z_lo - 0.05, 0.08))
    base_name = next((_EYE_LABELS.get(n, n) for n, e in eyes.items() if e is base_eye), "the eye")
    ax_b.set_title(f"B  lenses on the eye ({base_name}) before contact, {_tau_text(thickness)}", loc="left",
                   fontsize=10)
    ax_b.legend(fontsize=8, loc="lower left")
    ax_c.axhline(0.0, color="k", lw=0.8)
    ax_c.set(xlabel="r [cm]", ylabel="clearance g(r) - h(r) [µm]")
    ax_c.set_title("C  clearance: posterior lens - eye (< 0: overlap)", loc="left", fontsize=10)
    ax_c.legend(fontsize=8, loc="upper left")
    return fig


def eye_geometry_figure(path, eyes=None, lenses=None, base_eye=None, thickness: Thickness | None = None) -> Path:
    """The paper's Figure "eye_geometry", in true position at equal aspect.

    A: the ocular surfaces h(r) with the limbus bounds. B: the lenses (posterior g, anterior
    g + tau) on ``base_eye`` before contact. C: the clearance g - h in µm along r (dashed: the
    limbus bounds of ``base_eye``).

    Parameters
    ----------
    eyes : dict name -> EyeShape, default the four presets.
    lenses : dict name -> LensShape, default the three presets.
    base_eye : EyeShape, default the average eye of ``eyes``, else its first.
    thickness : Thickness of the lenses, default the constant 100 µm.
    """
    return _save(eye_geometry_plot(eyes, lenses, base_eye, thickness), path)


def _tau_text(thickness: Thickness) -> str:
    if thickness.kind == "constant":
        return f"tau = {thickness.eval(0.0)[0]:g} µm"
    return "tau(r) " + ("varying" if thickness.kind == "paper" else thickness.kind)


def _surface_r(e, n=600):
    """Radii for drawing h, dense near R_eye where the average sclera turns vertical."""
    t = np.linspace(0.0, 1.0, n)
    return e.R_eye * np.sin(0.5 * np.pi * t)


def thickness_plot(thickness: Thickness | None = None, R_lens: float = 0.7,
                   constant_um: float | None = 100.0, limbus=(0.5, 0.7)) -> Figure:
    """The figure of :func:`thickness_figure`, not yet saved (the profile is the line ``tau``)."""
    thickness = thickness or Thickness.paper_varying()
    r = np.linspace(0.0, R_lens, 1401)
    tau = thickness.eval(r)[0]
    i = int(np.argmax(tau))
    fig = Figure(figsize=(6, 4), layout="constrained")
    ax = fig.subplots()
    ax.axvspan(*limbus, color="0.92", label=f"limbus ({limbus[0]:g} <= r <= {limbus[1]:g} cm)")
    line, = ax.plot(r, tau, lw=1.8, label=f"lens thickness ({_tau_text(thickness)})")
    line.set_gid("tau")
    if constant_um is not None:
        ax.axhline(constant_um, color="k", ls="--", lw=1, label=f"constant {constant_um:g} µm")
    if np.ptp(tau) > 0:
        ax.plot(r[i], tau[i], "v", color="C3", label=f"max {tau[i]:.1f} µm at r = {r[i]:.3f} cm")
        ax.plot([0, R_lens], [tau[0], tau[-1]], "o", color="C2",
                label=f"centre {tau[0]:.2f} µm, edge {tau[-1]:.2f} µm")
    ax.set(xlabel="r [cm]", ylabel="lens thickness tau [µm]", xlim=(0, R_lens), ylim=(0, 1.15 * tau[i]))
    ax.legend(fontsize=8, loc="lower right" if np.ptp(tau) == 0 else "upper left")
    return fig


def thickness_figure(path, thickness: Thickness | None = None, R_lens: float = 0.7,
                     constant_um: float | None = 100.0, limbus=(0.5, 0.7)) -> Path:
    """tau(r) of a lens up to ``R_lens`` (default the paper's varying profile: its Figure A1),
    with its maximum and edge values when it varies and, unless ``constant_um`` is None, a
    constant lens for comparison; ``limbus`` (r_cornea, r_sclera) is shaded."""
    return _save(thickness_plot(thickness, R_lens, constant_um, limbus), path)


def _edge_segments(points, triangles):
    """Each curved triangle edge as two straight pieces through its mid node."""
    t = triangles
    idx = np.concatenate([t[:, [0, 3]], t[:, [3, 1]], t[:, [1, 4]], t[:, [4, 2]], t[:, [2, 5]], t[:, [5, 0]]])
    return points[idx]


def mesh_figure(mesh, path, zoom=((0.45, 0.85), (-0.5, -0.12))) -> Path:
    """The mesh (curved P2 edges), and a zoom on the lens zone near Gamma_out."""
    fig = Figure(figsize=(11, 5), layout="constrained")
    ax_a, ax_b = fig.subplots(1, 2, width_ratios=(1, 1.2))
    seg = _edge_segments(mesh.points, mesh.triangles)
    surf = mesh.points[mesh.surface_nodes]
    for ax in (ax_a, ax_b):
        ax.add_collection(LineCollection(seg, colors="0.25", linewidths=0.3))
        ax.plot(surf[:, 0], surf[:, 1], color="C3", lw=1.0, label="Gamma_out")
        ax.set(xlabel="r [cm]", ylabel="z [cm]", aspect="equal")
    lz = mesh.meta.get("lens_zone")
    ax_a.autoscale_view()
    ax_a.set_title(f"{mesh.n_vertices} vertices, {mesh.n_triangles} P2 triangles, "
                   f"max edge {mesh.max_edge_length:.3g} cm", loc="left", fontsize=10)
    (r0, r1), (z0, z1) = zoom
    ax_a.add_patch(_rect(r0, z0, r1 - r0, z1 - z0))
    ax_b.set(xlim=(r0, r1), ylim=(z0, z1))
    sz = mesh.meta.get("size")
    ax_b.set_title("zoom on the lens zone" + (f": surface size {sz:g} cm for r <= {lz:g} cm" if sz else ""),
                   loc="left", fontsize=10)
    if lz is not None:
        ax_b.axvline(lz, color="C0", ls=":", lw=1, label=f"lens_zone = {lz:g} cm")
    ax_b.legend(fontsize=8, loc="lower left")
    return _save(fig, path)


def _rect(x, y, w, hgt):
    from matplotlib.patches import Rectangle

    return Rectangle((x, y), w, hgt, fill=False, ec="C0", lw=1.2)


def modulus_figure(eye_shape, path, modulus=None, mesh=None, n_grid: int = 900, note: str = "") -> Path:
    """The heterogeneous E_eye (log colour scale) with the region boundaries.

    Parameters
    ----------
    eye_shape : EyeShape (R_s == R_eye)
    modulus : HeterogeneousModulus, default the paper's field on ``eye_shape``.
    mesh : Mesh, optional
        If given, E is drawn at its nodes (what an FE solver samples); otherwise on a regular
        grid of ``n_grid`` points per cm, which shows the kinks of the field sharply.
    note : a line under the title (e.g. that the scene's own eye is homogeneous).
    """
    from ..modulus import HeterogeneousModulus

    E = modulus or HeterogeneousModulus(eye_shape)
    norm = LogNorm(vmin=E.E_cent, vmax=max(E.E_sclera, E.E_cornea))
    fig = Figure(figsize=(11, 5), layout="constrained")
    ax_a, ax_b = fig.subplots(1, 2)
    for ax in (ax_a, ax_b):
        pc = _draw_modulus(ax, E, eye_shape, norm, mesh, n_grid)
        _region_lines(ax, E)
        ax.set(xlabel="r [cm]", ylabel="z [cm]", aspect="equal")
    ax_a.set_title("A  heterogeneous Young's modulus E_eye" + (f"\n{note}" if note else ""), loc="left",
                   fontsize=10 if note else None)
    ax_a.legend(fontsize=7, loc="lower left", facecolor="0.55", framealpha=1.0)
    ax_b.set(xlim=(0.3, 0.95), ylim=(-0.75, -0.05))
    ax_b.set_title("B  zoom: outer layer and limbus", loc="left")
    fig.colorbar(pc, ax=[ax_a, ax_b], label="E_eye [MPa] (log scale)", shrink=0.9)
    return _save(fig, path)


def _draw_modulus(ax, E, eye_shape, norm, mesh, n_grid):
    if mesh is not None:
        t = mesh.triangles
        sub = np.concatenate([t[:, [0, 3, 5]], t[:, [3, 1, 4]], t[:, [5, 4, 2]], t[:, [3, 4, 5]]])
        p = mesh.points
        return ax.tripcolor(Triangulation(p[:, 0], p[:, 1], sub), E(p[:, 0], p[:, 1]),
                            shading="gouraud", norm=norm, cmap="viridis")
    z_b, z_top = eye_shape.z_bottom, float(eye_shape.h(0.0))
    r = np.linspace(0.0, eye_shape.R_eye, int(n_grid * eye_shape.R_eye) + 1)
    z = np.linspace(z_b, z_top, int(n_grid * (z_top - z_b)) + 1)
    R, Z = np.meshgrid(r, z)
    vals = np.ma.masked_where(Z > eye_shape.h(r)[None, :], E(R, Z))
    return ax.imshow(vals, origin="lower", extent=(r[0], r[-1], z[0], z[-1]), norm=norm,
                     cmap="viridis", interpolation="nearest")


def _region_lines(ax, E):
    phi = np.linspace(0.0, np.pi / 2, 800)
    zs = E.z_s
    for rho, style, color, label in (
            (E.rho_out(phi), "-", "k", "Gamma_out"),
            (E.rho_mid(phi), "--", "w", f"Gamma_mid (normal offset {E.d_mid:g} cm)"),
            (np.full_like(phi, E.d_cent), ":", "w", f"Gamma_cent (rho = d_cent = {E.d_cent:.3g} cm)")):
        ax.plot(rho * np.cos(phi), zs + rho * np.sin(phi), style, color=color, lw=1.0, label=label)
    for ang, name, color in ((E.phi_05, "phi_0.5", "C3"), (E.phi_07, "phi_0.7", "C1")):
        rho = float(E.rho_out(ang))
        ax.plot([E.d_cent * np.cos(ang), rho * np.cos(ang)], [zs + E.d_cent * np.sin(ang), zs + rho * np.sin(ang)],
                color=color, lw=1.2, label=f"ray {name} = {np.degrees(ang):.2f} deg (limbus bound)")
