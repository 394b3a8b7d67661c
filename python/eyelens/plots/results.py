"""Figures of one result: the paper's Figure "standard" and Figure "stresses".

Displacements in µm, pressures and stresses in Pa (kPa from 1000 Pa on), lengths in cm; u_n is
the component along the outward normal, so inward is negative. Each field panel has its own
colour scale, symmetric about 0 for signed components.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from .. import units
from . import save
from .raster import Raster
from .style import (OwnTicksAxes, colour_key, fix_positions, panel_label, scene_caption, scene_of, stress_unit,
                    symmetric_limit)

DPI = 100
SIGN = "u_n < 0: inward"


def _grid(fig, rows, cols, top, bottom, hspace):
    """Axes at fixed positions, room on the right of each for its colour key."""
    return fig.subplots(rows, cols, squeeze=False, subplot_kw=dict(axes_class=OwnTicksAxes), gridspec_kw=dict(
        left=0.075, right=0.93, top=top, bottom=bottom, wspace=0.42, hspace=hspace))


def _caption(fig, result, y=0.012):
    fig.text(0.01, y, scene_caption(result.scene, result.summary), fontsize=9, color="0.2")


def _lines(ax, x, curves, data, scale):
    for key, style, label in curves:
        if key in data:
            ax.plot(x, np.asarray(data[key]) * scale, style, lw=1.3, label=label)
    ax.axhline(0, color="0.6", lw=0.6)


def _edge(ax, r, text=True):
    ax.axvline(r, color="0.45", ls=(0, (4, 3)), lw=0.9)
    if text:
        ax.text(r, 0.98, " lens edge", transform=ax.get_xaxis_transform(), va="top", fontsize=8, color="0.35")


def _surface_and_edge(ax, result, eye):
    """Γ_out as a thin line (it also hides the pixel steps of the image's edge) and the deformed
    lens edge as a marker on it, in a field panel."""
    r = eye.R_eye * np.sin(np.linspace(0.0, 0.5 * np.pi, 200))  # dense where the sclera turns down
    ax.plot(r, eye.h(r), color="0.35", lw=0.7)
    R = result.summary.get("R_lens_edge")
    if R is not None:
        ax.plot([R], [float(eye.h(R))], "v", color="k", ms=6, clip_on=False)


def standard_figure(result, path, raster: Raster | None = None) -> Path:
    """Figure "standard": A lens displacements, B suction pressure, C ocular surface
    displacements, D-F u_r, u_z, u_n in the eye with their zero level curves; the lens edge
    marked in every panel, the scene in the caption. ``raster``: the mesh located on the pixel
    grid (:class:`Raster`), shared by the figures of one result."""
    L, S, F = result.lens, result.surface, result.fields
    fig = Figure(figsize=(14, 8.2))
    axes = _grid(fig, 2, 3, top=0.95, bottom=0.1, hspace=0.32)
    um = units.UM_PER_CM
    ax = axes[0, 0]
    _lines(ax, L["s"], (("eta_r", "-", "η_r"), ("eta_z", "--", "η_z"), ("eta_n", ":", "η_n"),
                        ("eta_abs", "-.", "|η|")), L, um)
    _edge(ax, float(L["s"][-1]))
    ax.set(xlabel="lens reference r [cm]", ylabel="displacement [µm]", title="Lens displacements")
    ax.legend(loc="lower left", fontsize=8)
    ax = axes[0, 1]
    unit, f = stress_unit(L["p"])
    _lines(ax, L["s"], (("p", "k-", "p"),), L, f)
    _edge(ax, float(L["s"][-1]))
    p_min = float(np.min(L["p"]))
    ax.set(xlabel="lens reference r [cm]", ylabel=f"p [{unit}]", title="Suction pressure")
    ax.text(0.03, 0.04, f"min {units.pressure_text(p_min)}", transform=ax.transAxes, fontsize=8)
    ax = axes[0, 2]
    if S:
        _lines(ax, S["r"], (("u_r", "-", "u_r"), ("u_z", "--", "u_z"), ("u_n", ":", "u_n"),
                            ("u_abs", "-.", "|u|")), S, um)
        ax.set_xlim(0, min(1.0, float(S["r"].max())))
        ax.legend(loc="lower right", fontsize=8)
        if result.summary.get("R_lens_edge") is not None:
            _edge(ax, float(result.summary["R_lens_edge"]))
    ax.set(xlabel="eye reference r [cm]", ylabel=f"displacement [µm]   ({SIGN})", title="Ocular surface displacements")
    if "u" in F:
        raster, eye = raster or Raster.of(F), scene_of(result).geometry.eye
        for a, values, name in ((axes[1, 0], F["u"][:, 0], "u_r"), (axes[1, 1], F["u"][:, 1], "u_z"),
                                (axes[1, 2], F["u_n"], "u_n")):
            raster.draw(a, values, "µm", scale=um)
            a.set(title=f"{name} in the eye" + (" (inward < 0)" if name == "u_n" else ""),
                  xlabel="r [cm]", ylabel="z [cm]")
            _surface_and_edge(a, result, eye)
    else:
        for a in axes[1]:
            a.set_visible(False)
    for a, letter in zip(axes.flat, "ABCDEF"):
        panel_label(a, letter)
    _caption(fig, result)
    fix_positions(fig)
    return save(fig, path, dpi=DPI, layout=False, fast=True)


def _strip_panel(ax, strip, key, title, signed):
    r, d = np.asarray(strip["r"]), np.asarray(strip["d"]) * units.UM_PER_CM
    v = np.asarray(strip[key])
    unit, f = stress_unit(v)
    img = v.T * f  # rows: depth
    lim = symmetric_limit(img)
    # bilinear between the sample points: the strip grid is 0.002 cm deep per row, and flat
    # cells showed each row as a band
    im = ax.imshow(img, origin="upper", extent=(r[0], r[-1], d[-1], d[0]), aspect="auto",
                   interpolation="bilinear", cmap="RdBu_r" if signed else "viridis",
                   vmin=-lim if signed else 0.0, vmax=lim)
    ax.set(xlabel="eye reference r [cm]", ylabel="depth below Γ_out [µm]", title=title)
    colour_key(ax, im, unit)


def stresses_figure(result, path, raster: Raster | None = None) -> Path:
    """Figure "stresses": A-D S_rr, S_zz, S_θθ (hoop), S_rz in the eye, each with its own colour
    scale symmetric about 0; E tangential stress t.S.n and F effective stress in the 0.05 cm
    strip under Γ_out (depth in µm)."""
    F, strip = result.fields, result.strip
    fig = Figure(figsize=(11, 12))
    axes = _grid(fig, 3, 2, top=0.965, bottom=0.06, hspace=0.3)
    if "S" in F:
        raster, eye = raster or Raster.of(F), scene_of(result).geometry.eye
        unit, f = stress_unit(F["S"])
        names = ("S_rr", "S_zz", "S_θθ (hoop)", "S_rz")
        for i, (a, name) in enumerate(zip(axes.flat[:4], names)):
            raster.draw(a, F["S"][:, i], unit, scale=f)
            a.set(title=f"{name} in the eye", xlabel="r [cm]", ylabel="z [cm]")
            _surface_and_edge(a, result, eye)
    else:
        for a in axes.flat[:4]:
            a.set_visible(False)
    if strip:
        _strip_panel(axes[2, 0], strip, "S_tn", "S_tan = t·S·n in the strip", signed=True)
        _strip_panel(axes[2, 1], strip, "S_eff", "S_eff (von Mises) in the strip", signed=False)
        for a in axes[2]:
            if result.summary.get("R_lens_edge") is not None:
                _edge(a, float(result.summary["R_lens_edge"]), text=False)
    else:
        for a in axes[2]:
            a.set_visible(False)
    for a, letter in zip(axes.flat, "ABCDEF"):
        panel_label(a, letter)
    _caption(fig, result, y=0.008)
    fix_positions(fig)
    return save(fig, path, dpi=DPI, layout=False, fast=True)


def write_run_figures(result, folder) -> list[Path]:
    """The figures `eyelens run` writes into a result folder (only those the result supports)."""
    from .deformed import deformed_figure

    folder = Path(folder)
    raster = Raster.of(result.fields) if "points" in result.fields else None
    out = [standard_figure(result, folder / "standard.png", raster)]
    if "S" in result.fields or result.strip:
        out.append(stresses_figure(result, folder / "stresses.png", raster))
    if "u_r" in result.surface:  # an elastic eye: its surface moved
        out.append(deformed_figure(result, folder / "deformed.png"))
    return out
