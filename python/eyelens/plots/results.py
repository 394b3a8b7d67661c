"""Figures of one result: the paper's Figure "standard" and Figure "stresses".

Displacements are drawn in micrometres, stresses and pressures in MPa, lengths in cm.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib.tri as mtri
import numpy as np
from matplotlib.figure import Figure

from . import save

UM = 1e4  # cm -> um


def triangulation(fields: dict) -> mtri.Triangulation:
    """Linear sub-triangulation of the 6-node triangles (4 per element) for contour plots."""
    t = np.asarray(fields["triangles"])
    sub = np.concatenate([t[:, [0, 3, 5]], t[:, [3, 1, 4]], t[:, [5, 4, 2]], t[:, [3, 4, 5]]])
    p = np.asarray(fields["points"])
    return mtri.Triangulation(p[:, 0], p[:, 1], sub)


def _contour(ax, tri, values, title, unit, vlim=None, cmap="RdBu_r"):
    v = np.asarray(values)
    lim = vlim if vlim is not None else float(np.nanmax(np.abs(v))) or 1.0
    levels = np.linspace(-lim, lim, 41)
    cs = ax.tricontourf(tri, np.clip(v, -lim, lim), levels=levels, cmap=cmap, extend="neither")
    if np.nanmin(v) < 0 < np.nanmax(v):
        ax.tricontour(tri, v, levels=[0.0], colors="k", linewidths=0.9)
    ax.set_aspect("equal")
    ax.set_title(title, fontsize=10)
    ax.set_xlabel("r [cm]")
    ax.set_ylabel("z [cm]")
    ax.figure.colorbar(cs, ax=ax, shrink=0.8, label=unit, format="%.2g")


def _panel_label(ax, letter):
    ax.text(-0.14, 1.04, letter, transform=ax.transAxes, fontsize=13, fontweight="bold")


def standard_figure(result, path) -> Path:
    """Figure "standard": A lens displacements, B suction pressure, C ocular surface
    displacements, D-F u_r, u_z, u_n in the eye with their zero level curves."""
    L, S, F = result.lens, result.surface, result.fields
    fig = Figure(figsize=(15, 8.5))
    axes = fig.subplots(2, 3)
    ax = axes[0, 0]
    for key, style, label in (("eta_r", "-", r"$\eta_r$"), ("eta_z", "--", r"$\eta_z$"),
                              ("eta_n", ":", r"$\eta_n$"), ("eta_abs", "-.", r"$\|\eta\|$")):
        ax.plot(L["s"], L[key] * UM, style, label=label)
    ax.set(xlabel="lens reference r [cm]", ylabel="displacement [µm]", title="Lens displacements")
    ax.legend()
    ax = axes[0, 1]
    ax.plot(L["s"], L["p"], "k-")
    ax.axhline(0, color="0.6", lw=0.6)
    ax.set(xlabel="lens reference r [cm]", ylabel="p [MPa]", title="Suction pressure")
    ax.ticklabel_format(axis="y", style="sci", scilimits=(0, 0))
    ax = axes[0, 2]
    if S:
        for key, style, label in (("u_r", "-", r"$u_r$"), ("u_z", "--", r"$u_z$"),
                                  ("u_n", ":", r"$u_n$"), ("u_abs", "-.", r"$\|u\|$")):
            ax.plot(S["r"], S[key] * UM, style, label=label)
        ax.set_xlim(0, min(1.0, float(S["r"].max())))
        ax.legend()
    ax.axhline(0, color="0.6", lw=0.6)
    ax.set(xlabel="eye reference r [cm]", ylabel="displacement [µm]", title="Ocular surface displacements")
    if "u" in F:
        tri = triangulation(F)
        _contour(axes[1, 0], tri, F["u"][:, 0] * UM, r"$u_r$ in $\Omega$", "µm")
        _contour(axes[1, 1], tri, F["u"][:, 1] * UM, r"$u_z$ in $\Omega$", "µm")
        _contour(axes[1, 2], tri, F["u_n"] * UM, r"$u_n$ in $\Omega$", "µm")
    else:
        for a in axes[1]:
            a.set_visible(False)
    for a, letter in zip(axes.flat, "ABCDEF"):
        _panel_label(a, letter)
    return save(fig, path, dpi=110)


def _strip_panel(ax, strip, key, title, cmap):
    r, d = strip["r"], strip["d"]
    v = strip[key]
    lim = float(np.nanmax(np.abs(v))) or 1.0
    sym = cmap == "RdBu_r"
    pc = ax.pcolormesh(r, -d, v.T, shading="auto", cmap=cmap,
                       vmin=-lim if sym else 0.0, vmax=lim)
    ax.set(xlabel="eye reference r [cm]", ylabel="depth along the inward normal [cm]", title=title)
    ax.figure.colorbar(pc, ax=ax, label="MPa", format="%.2g")


def stresses_figure(result, path) -> Path:
    """Figure "stresses": A-D S_rr, S_zz, S_tt (hoop), S_rz with a common colour range;
    E tangential stress t.S.n and F effective stress in the 0.05 cm strip under Gamma_out."""
    F, strip = result.fields, result.strip
    fig = Figure(figsize=(12, 13))
    axes = fig.subplots(3, 2)
    if "S" in F:
        tri = triangulation(F)
        lim = float(np.nanmax(np.abs(F["S"])))
        names = (r"$S_{rr}$", r"$S_{zz}$", r"$S_{\theta\theta}$ (hoop)", r"$S_{rz}$")
        for i, (a, name) in enumerate(zip(axes.flat[:4], names)):
            _contour(a, tri, F["S"][:, i], name, "MPa", vlim=lim)
    if strip:
        _strip_panel(axes[2, 0], strip, "S_tn", r"$S_{tan} = t\cdot S\cdot n$ in the strip", "RdBu_r")
        _strip_panel(axes[2, 1], strip, "S_eff", r"$S_{eff}$ in the strip", "viridis")
    for a, letter in zip(axes.flat, "ABCDEF"):
        _panel_label(a, letter)
    return save(fig, path, dpi=110)


def write_run_figures(result, folder) -> list[Path]:
    """The figures `eyelens run` writes into a result folder (only those the result supports)."""
    folder = Path(folder)
    out = [standard_figure(result, folder / "standard.png")]
    if "S" in result.fields or result.strip:
        out.append(stresses_figure(result, folder / "stresses.png"))
    return out
