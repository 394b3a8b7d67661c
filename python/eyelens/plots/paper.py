"""Figures of the paper's parameter studies: "material_props", "thickness", "shapes",
"grid_refinement" (and the appendix figure of |u| on Gamma_out for every mesh).

Displacements in µm, pressures and stresses in Pa (:mod:`eyelens.units`), lengths in cm.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib
from matplotlib.figure import Figure

from .. import units
from ..post import strip_average
from . import save

UM = units.UM_PER_CM
PA = units.PA_PER_MPA


def material_figure(res, ratio, rel_p, rel_s, r_strip, path) -> Path:
    """A: u_n on Gamma_out per E; B: rel_p; C: rel_S_eff averaged over the 0.02 cm strip."""
    fig = Figure(figsize=(16, 4.8))
    axes = fig.subplots(1, 3)
    cmap = matplotlib.colormaps["viridis"]
    for i, E in enumerate(res):
        c = cmap(i / max(1, len(res) - 1))
        lab = f"E = {ratio[E]:g}"
        s = res[E].surface
        axes[0].plot(s["r"], s["u_n"] * UM, color=c, label=lab)
        axes[1].plot(res[E].lens["s"], rel_p[E], color=c, label=lab)
        axes[2].plot(r_strip, rel_s[E], color=c, label=lab)
    axes[0].set(xlim=(0, 1.0), xlabel="eye reference r [cm]", ylabel=r"$u_n$ [µm]", title="A  normal displacement")
    axes[1].set(xlabel="lens reference r [cm]", ylabel=r"$rel_p$", title=r"B  $rel_p$ (vs E = 1/2)")
    axes[2].set(xlim=(0, 1.0), xlabel="eye reference r [cm]", ylabel=r"$rel_{S_{eff}}$",
                title=r"C  $rel_{S_{eff}}$, 0.02 cm strip average")
    for a in axes:
        a.axhline(0, color="0.7", lw=0.6)
    axes[0].legend(fontsize=8)
    return save(fig, path)


def thickness_figure(const, vary, path) -> Path:
    """A: u_n, B: p, C: S_eff (0.02 cm strip average), constant (solid) vs varying (dashed)."""
    fig = Figure(figsize=(16, 4.8))
    axes = fig.subplots(1, 3)
    for res, style, lab in ((const, "-", r"constant $\tau$ = 100 µm"), (vary, "--", r"varying $\tau(r)$")):
        axes[0].plot(res.surface["r"], res.surface["u_n"] * UM, "k" + style, label=lab)
        axes[1].plot(res.lens["s"], res.lens["p"] * PA, "k" + style, label=lab)
        r, s = strip_average(res)
        axes[2].plot(r, s * PA, "k" + style, label=lab)
    axes[0].set(xlim=(0, 1.0), xlabel="eye reference r [cm]", ylabel=r"$u_n$ [µm]", title="A  normal displacement")
    axes[1].set(xlabel="lens reference r [cm]", ylabel="p [Pa]", title="B  suction pressure")
    axes[2].set(xlim=(0, 1.0), xlabel="eye reference r [cm]", ylabel=r"$S_{eff}$ [Pa]",
                title="C  effective stress, 0.02 cm strip average")
    axes[0].legend()
    return save(fig, path)


def shapes_figure(res, eyes, lenses, path) -> Path:
    """Rows: eyes; columns: eta_r, p, u_n, S_eff (strip average); one line per lens."""
    styles = dict(zip(lenses, ("-", "--", ":")))
    fig = Figure(figsize=(18, 3.4 * len(eyes)))
    axes = fig.subplots(len(eyes), 4, squeeze=False)
    for i, e in enumerate(eyes):
        for l in lenses:
            r = res[(e, l)]
            st = "k" + styles[l]
            axes[i, 0].plot(r.lens["s"], r.lens["eta_r"] * UM, st, label=f"{l} lens")
            axes[i, 1].plot(r.lens["s"], r.lens["p"] * PA, st)
            axes[i, 2].plot(r.surface["r"], r.surface["u_n"] * UM, st)
            rs, s = strip_average(r)
            axes[i, 3].plot(rs, s * PA, st)
        axes[i, 0].set_ylabel(f"{e.replace('_', ' ')}\n" + r"$\eta_r$ [µm]")
        axes[i, 1].set_ylabel("p [Pa]")
        axes[i, 2].set_ylabel(r"$u_n$ [µm]")
        axes[i, 3].set_ylabel(r"$S_{eff}$ [Pa]")
        for a in axes[i, 2:]:
            a.set_xlim(0, 1.0)
    for j, t in enumerate(("radial lens displacement", "suction pressure", "normal ocular displacement",
                           "effective stress (0.02 cm strip)")):
        axes[0, j].set_title(t)
        axes[-1, j].set_xlabel("r [cm]")
    axes[0, 0].legend(fontsize=8)
    return save(fig, path)


def mesh_study_figure(res, err, path_a, path_profiles) -> tuple[Path, Path]:
    """A: max |(|u|) - (|u|)_finest| on Gamma_out vs max edge length; B: |u| on Gamma_out per mesh."""
    sizes = sorted(res, reverse=True)
    edge = [res[h].summary.get("max_edge_length", h) for h in sizes]
    e = [err[h] * UM for h in sizes]
    nv = [res[h].summary["n_vertices"] for h in sizes]
    fig = Figure(figsize=(6.5, 4.8))
    ax = fig.subplots()
    ax.loglog(edge[:-1], e[:-1], "ko-")
    for x, y, n in zip(edge[:-1], e[:-1], nv[:-1]):
        ax.annotate(f"{n}", (x, y), textcoords="offset points", xytext=(4, 4), fontsize=8)
    ax.set(xlabel="maximum edge length [cm]", ylabel=r"max $|\,\|u\| - \|u\|_{finest}|$ on $\Gamma_{out}$ [µm]",
           title=f"A  mesh refinement (finest: {nv[-1]} vertices)")
    save(fig, path_a)
    fig = Figure(figsize=(7, 4.8))
    ax = fig.subplots()
    for h, n in zip(sizes, nv):
        s = res[h].surface
        ax.plot(s["r"], s["u_abs"] * UM, label=f"{n} vertices")
    ax.set(xlim=(0, 1.0), xlabel="eye reference r [cm]", ylabel=r"$\|u\|$ on $\Gamma_{out}$ [µm]",
           title="|u| on the ocular surface for every mesh")
    ax.legend(fontsize=8)
    return Path(path_a), save(fig, path_profiles)
