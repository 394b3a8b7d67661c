"""What the figures of a result share: the stress unit, colour keys, panel letters, the scene caption.

Layouts are fixed fractions of the figure, not computed by a layout engine: tight layout
measures every text of every axes and was 38 % of the time of the figures of a run. Ticks are
drawn as plain markers and texts on axes that build no Tick objects (:class:`OwnTicksAxes`).
"""
from __future__ import annotations

import numpy as np
from matplotlib.axes import Axes
from matplotlib.axis import XAxis, YAxis
from matplotlib.image import BboxImage
from matplotlib.lines import Line2D
from matplotlib.patches import Rectangle
from matplotlib.markers import TICKDOWN, TICKLEFT
from matplotlib.ticker import MaxNLocator, NullLocator, ScalarFormatter
from matplotlib.transforms import Bbox, ScaledTranslation, TransformedBbox

from .. import units

# matplotlib's default major tick length, label pad [pt] and tick label size [pt]
TICK_PT, PAD_PT, TICK_FONT = 3.5, 3.5, 10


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
    ticks = _ticks_within(lo, hi, 4)
    ys = [y0 + h * (v - lo) / (hi - lo) for v in ticks]
    fig.add_artist(Line2D(np.tile([x0 + w, x0 + w + tick, np.nan], len(ys)), np.repeat(ys, 3),
                          transform=fig.transFigure, lw=0.8, color="k"))  # one line, NaN between the ticks
    for y, text in zip(ys, _tick_labels(ticks)):  # every label whole: no "+1e3" above the bar
        fig.text(x0 + w + 1.5 * tick, y, text, va="center", fontsize=9)
    fig.text(x0 + w / 2, y0 + h + 0.006, label, ha="center", va="bottom", fontsize=9)  # the unit, on top
    return bar


class _NoTickObjects:
    """An axis that starts with no Tick objects: matplotlib builds one major and one minor tick
    per axis when an axes is created (5 artists each, a deep-copied marker style among them;
    48 ticks for the 24 axes of the two figures of a run). Ticks a locator asks for are still
    created on demand; the figures here draw theirs with :func:`_draw_ticks`."""

    def reset_ticks(self):
        self.majorTicks, self.minorTicks = [], []


class _XAxis(_NoTickObjects, XAxis):
    pass


class _YAxis(_NoTickObjects, YAxis):
    pass


class OwnTicksAxes(Axes):
    """An :class:`~matplotlib.axes.Axes` whose axes build no Tick objects until asked (pass as
    ``axes_class``); :func:`fix_positions` draws its ticks."""

    def _init_axis(self):  # as Axes._init_axis, with the axis classes above
        self.xaxis = _XAxis(self, clear=False)
        self.spines.bottom.register_axis(self.xaxis)
        self.spines.top.register_axis(self.xaxis)
        self.yaxis = _YAxis(self, clear=False)
        self.spines.left.register_axis(self.yaxis)
        self.spines.right.register_axis(self.yaxis)

    def clear(self):
        super().clear()
        for spine in self.spines.values():
            spine.get_position()  # sets its default position and transform, else left to the first Tick


def fix_positions(fig, ticks: int = 4):
    """Place every axis label at a fixed distance from its axes and draw the ticks, before drawing.

    Matplotlib otherwise measures the tick labels of every axes to place its axis labels and
    its titles (a title given a height stays there): ~40 % of the drawing time of a 9-axes
    figure. Fixed distances suit the fixed layouts here. The ticks of a linear axis are drawn
    by :func:`_draw_ticks`, not by matplotlib's axis.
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
            if axis.get_scale() == "linear" and ax.get_visible():
                _draw_ticks(ax, axis, ticks)
            if axis.label.get_text():
                axis.set_label_coords(x, y)


def _draw_ticks(ax, axis, n):
    """At most n + 1 round ticks inside the axis' view, drawn as one line of tick markers and a
    text per label, in place of matplotlib's ticks (5 artists each, a deep-copied marker style
    among them: creating them was 39 % of a profile of the two figures of a run,
    bench/results/figure_speed.md).

    The axis keeps no ticks of its own (a NullLocator), so the view must be final: it is read
    here and frozen. Labels are the values themselves, never an offset or a power of ten above the axis.
    The markers and texts carry gid ``"xtick"``/``"ytick"`` and ``"xticklabel"``/``"yticklabel"``.
    """
    x = axis is ax.xaxis
    lo, hi = sorted(axis.get_view_interval())
    (ax.set_xlim if x else ax.set_ylim)(axis.get_view_interval())  # later artists must not move the ticks
    locs = _ticks_within(lo, hi, n)
    axis.set_major_locator(NullLocator())
    axis.set_minor_locator(NullLocator())
    name = "x" if x else "y"
    trans = ax.get_xaxis_transform() if x else ax.get_yaxis_transform()
    zeros = [0.0] * len(locs)
    # add_artist, not add_line: the markers must not enter the data limits
    ax.add_artist(Line2D(locs if x else zeros, zeros if x else locs, transform=trans, ls="none",
                         marker=TICKDOWN if x else TICKLEFT, ms=TICK_PT, mew=0.8, color="k",
                         clip_on=False, gid=name + "tick"))
    shift = (0.0, -(TICK_PT + PAD_PT) / 72) if x else (-(TICK_PT + PAD_PT) / 72, 0.0)
    trans = trans + ScaledTranslation(*shift, ax.figure.dpi_scale_trans)
    for v, label in zip(locs, _tick_labels(locs)):
        ax.text(v if x else 0.0, 0.0 if x else v, label, transform=trans, fontsize=TICK_FONT,
                ha="center" if x else "right", va="top" if x else "center_baseline", gid=name + "ticklabel")


def _tick_labels(locs) -> list[str]:
    """The labels matplotlib's default formatter gives ``locs``, without offset or scientific notation."""
    text = ScalarFormatter(useOffset=False)
    text.set_scientific(False)
    text.create_dummy_axis()
    text.set_locs(locs)
    return [text(v) for v in locs]


def scene_of(result):
    """The :class:`~eyelens.scene.Scene` a result ran (its resolved keys, so its shapes)."""
    from ..scene import Scene

    return Scene(result.scene)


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
