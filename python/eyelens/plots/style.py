"""What the figures of a result share: the stress unit, colour keys, panel letters, the scene caption.

Layouts are fixed fractions of the figure, not computed by a layout engine: tight layout
measures every text of every axes and was 38 % of the time of the figures of a run.
"""
from __future__ import annotations

import numpy as np
from matplotlib.image import BboxImage
from matplotlib.lines import Line2D
from matplotlib.patches import Rectangle
from matplotlib.ticker import FixedLocator, MaxNLocator, ScalarFormatter
from matplotlib.transforms import Bbox, TransformedBbox

from .. import units


def stress_unit(values_mpa) -> tuple[str, float]:
    """(unit, factor from MPa) for stresses and pressures: Pa, or kPa from 1000 Pa on, so tick
    labels keep at most 3 digits."""
    peak = units.pa(float(np.nanmax(np.abs(values_mpa)))) if np.size(values_mpa) else 0.0
    return ("kPa", units.PA_PER_MPA / 1e3) if peak >= 1e3 else ("Pa", units.PA_PER_MPA)


def symmetric_limit(values) -> float:
    """max |values|, or 1 for a field that is zero everywhere (a colour range must not be empty)."""
    lim = float(np.nanmax(np.abs(values))) if np.size(values) else 0.0
    return lim if lim > 0 and np.isfinite(lim) else 1.0


def colour_key(ax, mappable, label):
    """The colour scale of ``mappable`` as a bar right of ``ax``, with 3-5 ticks and ``label``.

    Drawn straight onto the figure (an image, an outline, tick marks and texts) rather than as a
    matplotlib colour bar: a colour bar is an axes of its own, and creating and drawing its axes
    was 25 % of the stresses figure's time (bench/results/figure_speed.md), the keys ~5 %.
    """
    fig = ax.figure
    ax.apply_aspect()  # an equal-aspect axes has its final box only now
    box = ax.get_position()
    w_in = fig.get_size_inches()[0]
    x0, y0, w, h = box.x1 + 0.1 / w_in, box.y0, 0.16 / w_in, box.height
    lo, hi = mappable.norm.vmin, mappable.norm.vmax
    bar = BboxImage(TransformedBbox(Bbox.from_bounds(x0, y0, w, h), fig.transFigure), cmap=mappable.get_cmap(),
                    norm=mappable.norm, origin="lower", interpolation="nearest")
    bar.set_data(np.linspace(lo, hi, 256)[:, None])
    fig.add_artist(bar)
    fig.add_artist(Rectangle((x0, y0), w, h, transform=fig.transFigure, fill=False, lw=0.8, ec="k"))
    tick = 0.05 / w_in
    text = ScalarFormatter(useOffset=False)  # every label whole: no "+1e3" above the bar
    text.create_dummy_axis()
    ticks = _ticks_within(lo, hi, 4)
    text.set_locs(ticks)
    for v in ticks:
        y = y0 + h * (v - lo) / (hi - lo)
        fig.add_artist(Line2D([x0 + w, x0 + w + tick], [y, y], transform=fig.transFigure, lw=0.8, color="k"))
        fig.text(x0 + w + 1.5 * tick, y, text(v), va="center", fontsize=9)
    fig.text(x0 + w / 2, y0 + h + 0.006, label, ha="center", va="bottom", fontsize=9)  # the unit, on top
    return bar


def fix_positions(fig, ticks: int = 4):
    """Place every axis label at a fixed distance from its axes and thin the ticks, before drawing.

    Matplotlib otherwise measures the tick labels of every axes to place its axis labels and
    its titles (a title given a height stays there): ~40 % of the drawing time of a 9-axes
    figure. Fixed distances suit the fixed layouts here.
    """
    w_in, h_in = fig.get_size_inches()
    for ax in fig.axes:
        for loc in ("center", "left"):
            if ax.get_title(loc):
                ax.set_title(ax.get_title(loc), loc=loc, y=1.0)
        ax.apply_aspect()  # an equal-aspect axes shrinks its box now, not at drawing time
        box = ax.get_position()
        gap_x, gap_y = 0.36 / (box.height * h_in), 0.62 / (box.width * w_in)  # inches, as axes fractions
        for axis, (x, y) in ((ax.xaxis, (0.5, -gap_x)), (ax.yaxis, (-gap_y, 0.5))):
            if axis.get_scale() == "linear":
                axis.set_major_locator(_in_view(axis, ticks))
            if axis.label.get_text():
                axis.set_label_coords(x, y)


def scene_of(result):
    """The :class:`~eyelens.scene.Scene` a result ran (its resolved keys, so its shapes)."""
    from ..scene import Scene

    return Scene(result.scene)


def _in_view(axis, n) -> FixedLocator:
    """At most n + 1 round ticks inside the axis' current limits: a plain MaxNLocator also
    places one beyond each end, and every tick, drawn or not, is a costly object."""
    return FixedLocator(_ticks_within(*sorted(axis.get_view_interval()), n))


def _ticks_within(lo, hi, n) -> list[float]:
    """MaxNLocator's round ticks between lo and hi, the ends included to rounding (1.2000000000000002)."""
    eps = 1e-9 * (hi - lo)
    return [t for t in MaxNLocator(n).tick_values(lo, hi) if lo - eps <= t <= hi + eps]


def panel_label(ax, letter):
    ax.text(-0.16, 1.03, letter, transform=ax.transAxes, fontsize=13, fontweight="bold")


def _modulus(v) -> str:
    return v if isinstance(v, str) else f"{v:g} MPa"


def thickness_text(thickness: dict) -> str:
    prof = thickness.get("profile", "constant")
    if prof == "constant":
        return f"τ = {thickness['tau']:g} µm"
    return "τ(r): the paper's varying profile" if prof == "paper" else "τ(r) tabulated"


def scene_caption(scene: dict, summary: dict | None = None) -> str:
    """One line naming the scene of a result (its resolved nested dict): shapes, moduli, thickness."""
    e, L = scene.get("eye", {}), scene.get("lens", {})
    eye_E, lens_E = e.get("E"), L.get("E")
    if e.get("model") == "rigid":
        ratio = "rigid eye"
    elif isinstance(eye_E, (int, float)) and isinstance(lens_E, (int, float)):
        ratio = f"E_lens/E_eye = {lens_E / eye_E:.3g}"
    else:
        ratio = "heterogeneous eye"
    # a shape key given on top of a preset changes the shape: name it
    eye_over = "".join(f", {k} {e[k]:g}" for k in ("K_c", "e2", "R_s") if k in e)
    lens_over = "".join(f", {k} {L[k]:g} cm" for k in ("K", "z_lens") if k in L)
    parts = [f"eye {e.get('shape', '?')}{eye_over} (E_eye {_modulus(eye_E)}, ν {e.get('nu', '?')})",
             f"lens {L.get('shape', '?')}{lens_over} (E_lens {_modulus(lens_E)}, R_lens {L.get('R_lens', '?')} cm)",
             ratio, thickness_text(L.get("thickness", {}))]
    if summary and summary.get("n_vertices"):
        parts.append(f"{summary['n_vertices']:,} vertices")
    return "   ·   ".join(parts)
