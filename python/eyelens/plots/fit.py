"""Figures of a lens fit (:mod:`eyelens.fit`): the normalised criteria of every lens, and the
suction pressure and ocular displacement under each.

Displacements are drawn in µm, pressures in Pa, lengths in cm (:mod:`eyelens.units`).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from . import save
from .. import units
from .sweep import label


def fit_criteria_figure(ranked, criteria, path) -> Path:
    """Grouped bars: each criterion normalised by the catalogue's best (1 = best), per lens,
    lenses in rank order; the score is the weighted mean of the bars."""
    names = [r.name for r in ranked]
    n, m = len(names), len(criteria)
    fig = Figure(figsize=(max(6.0, 0.9 * n + 2), 3.8))
    ax = fig.subplots()
    width = 0.8 / max(m, 1)
    x = np.arange(n)
    for j, c in enumerate(criteria):
        ax.bar(x + (j - (m - 1) / 2) * width, [r.normalised.get(c, np.nan) for r in ranked], width,
               label=label(c).split(" [")[0])
    ax.plot(x, [r.score for r in ranked], "k_", ms=18, mew=2, label="score (weighted mean)")
    ax.axhline(1.0, color="0.5", lw=0.8)
    ax.set_xticks(x, names, rotation=30, ha="right", fontsize=8)
    ax.set_ylabel("value / catalogue best")
    ax.set_title("criteria normalised by the catalogue's best value (lower is better)", fontsize=10)
    ax.legend(fontsize=7, ncol=2)
    ax.grid(axis="y", alpha=0.3)
    return save(fig, path, dpi=110)


def fit_profiles_figure(profiles: dict, path) -> Path:
    """Suction pressure p(R) under every lens and, when the eye is elastic, the normal
    displacement u_n(r) of the ocular surface. ``profiles[name] = (lens, surface)`` dicts."""
    elastic = any(s and "u_n" in s for _, s in profiles.values())
    fig = Figure(figsize=(11 if elastic else 6, 3.8))
    axes = fig.subplots(1, 2 if elastic else 1, squeeze=False)
    ax = axes[0, 0]
    for name, (lens, _) in profiles.items():
        ax.plot(lens["R"], units.pa(lens["p"]), lw=1.2, label=name)
    ax.axhline(0, color="0.5", lw=0.8)
    ax.set_xlabel("R (deformed radial position) [cm]")
    ax.set_ylabel("suction pressure p [Pa]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    if elastic:
        ax = axes[0, 1]
        for name, (_, s) in profiles.items():
            if s and "u_n" in s:
                ax.plot(s["r"], units.um(np.asarray(s["u_n"])), lw=1.2, label=name)
        ax.axhline(0, color="0.5", lw=0.8)
        ax.set_xlim(0, 0.9)
        ax.set_xlabel("r [cm]")
        ax.set_ylabel("normal displacement u_n [µm] (outward > 0)")
        ax.grid(alpha=0.3)
    return save(fig, path, dpi=110)
