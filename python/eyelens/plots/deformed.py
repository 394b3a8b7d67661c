"""The deformed lens on the deformed eye, the eye's displacements exaggerated by a stated factor.

The eye moves by micrometres, the lens by hundreds of micrometres when it conforms: one factor
cannot show both. The eye's displacement is multiplied by ``factor`` (chosen so that its
largest value is a few percent of the eye); the lens is drawn where it sits, in contact with
that exaggerated surface from the apex to its deformed edge radius R_lens_edge, its thickness
along the normal. Dashed: the eye and the free lens before contact, at true scale.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.collections import PolyCollection
from matplotlib.figure import Figure

from .. import units
from . import save
from .style import OwnTicksAxes, fix_positions, scene_caption, scene_of

VISIBLE = 0.04  # the largest exaggerated eye displacement, as a fraction of R_eye


def exaggeration(u_max_cm: float, size_cm: float) -> float:
    """A round factor (1, 2 or 5 times a power of ten) that makes ``u_max_cm`` about
    ``VISIBLE`` of ``size_cm``, never below 1.

    >>> exaggeration(0.54e-4, 1.2)
    500.0
    """
    if not (u_max_cm > 0 and math.isfinite(u_max_cm)):
        return 1.0
    want = VISIBLE * size_cm / u_max_cm
    if want <= 1.0:
        return 1.0
    k = math.floor(math.log10(want))
    return max(m * 10.0 ** k for m in (1, 2, 5) if m * 10.0 ** k <= want)


def _band(posterior, tau_cm):
    """The anterior of a lens of thickness ``tau_cm`` on the polyline ``posterior`` (along its normal)."""
    t = np.gradient(posterior, axis=0)
    n = np.column_stack([-t[:, 1], t[:, 0]]) / np.hypot(t[:, 0], t[:, 1])[:, None]
    return posterior + n * tau_cm[:, None]


def deformed_figure(result, path) -> Path:
    """A: the eye and the lens, deformed (solid, eye displacements × factor) and before contact
    (dashed); B: the same near the lens edge. Equal aspect in both."""
    scene = scene_of(result)
    geo = scene.geometry
    S, L = result.surface, result.lens
    factor = exaggeration(float(result.summary.get("u_max") or 0.0), geo.eye.R_eye)
    r = np.asarray(S["r"])
    surf = np.column_stack([r + factor * np.asarray(S["u_r"]), geo.eye.h(r) + factor * np.asarray(S["u_z"])])
    s = np.asarray(L["s"])
    tau = geo.thickness.eval(s)[0] / units.UM_PER_CM
    # the lens is in contact: its posterior lies on the drawn (exaggerated) surface at its radius R
    R = np.asarray(L["R"])
    post = np.column_stack([R, np.interp(R, surf[:, 0], surf[:, 1])])
    ante = _band(post, tau)
    free_post = np.column_stack([s, geo.lens.g(s)])
    free_ante = _band(free_post, tau)

    fig = Figure(figsize=(13, 5.6))
    ax_a, ax_b = fig.subplots(1, 2, subplot_kw=dict(axes_class=OwnTicksAxes),
                              gridspec_kw=dict(left=0.06, right=0.985, top=0.88, bottom=0.16, wspace=0.18,
                                               width_ratios=(1.0, 1.25)))
    z_b = geo.eye.z_bottom
    r_ref = np.linspace(0.0, geo.eye.R_eye, 400)
    for ax in (ax_a, ax_b):
        # polygons as collections: Axes.fill walks every vertex to update the data limits
        eye_poly = np.column_stack([np.r_[0.0, surf[:, 0], surf[-1, 0]], np.r_[z_b, surf[:, 1], z_b]])
        ax.add_collection(PolyCollection([eye_poly], facecolors="#f3d9c9", linewidths=0), autolim=False)
        ax.plot(surf[:, 0], surf[:, 1], color="#a0522d", lw=1.3, label=f"deformed eye (u × {factor:g})")
        ax.plot(r_ref, geo.eye.h(r_ref), color="0.4", ls="--", lw=0.8, label="eye before contact")
        ax.add_collection(PolyCollection([np.r_[post, ante[::-1]]], facecolors="#4a90d9", alpha=0.8, linewidths=0,
                                         label="deformed lens (on the deformed eye)"), autolim=False)
        ax.plot(free_post[:, 0], free_post[:, 1], color="#1f4e8c", ls="--", lw=0.8, label="free lens (posterior)")
        ax.plot(free_ante[:, 0], free_ante[:, 1], color="#1f4e8c", ls=":", lw=0.8, label="free lens (anterior)")
        ax.set(xlabel="r [cm]", ylabel="z [cm]", aspect="equal")
    ax_a.set(xlim=(0, geo.eye.R_eye * 1.02), ylim=(z_b, 0.08))
    ax_a.set_title("A  whole eye", loc="left", fontsize=10)
    R_edge = float(post[-1, 0])
    ax_b.set(xlim=(R_edge - 0.25, R_edge + 0.15), ylim=(post[-1, 1] - 0.12, post[-1, 1] + 0.14))
    ax_b.set_title("B  near the lens edge", loc="left", fontsize=10)
    ax_b.legend(loc="upper right", fontsize=8)
    fig.suptitle(f"Deformed lens on the deformed eye: eye displacements exaggerated × {factor:g} "
                 f"(max |u| = {units.um(float(result.summary.get('u_max') or 0.0)):.3g} µm), "
                 "the lens at true size on that surface", fontsize=11)
    fig.text(0.01, 0.015, scene_caption(result.scene, result.summary), fontsize=9, color="0.2")
    fix_positions(fig)
    return save(fig, path, dpi=100, layout=False, fast=True)
