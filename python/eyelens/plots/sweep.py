"""Figures of a sweep: the headline outputs against each swept parameter.

Each output is drawn in the unit people read (:data:`eyelens.units.QUANTITIES`: µm, Pa), each
swept key labelled with its scene unit. An axis is logarithmic where the relation can be a
power law: the swept values (and, for the y axis, the output) positive and spanning at least a
decade.
"""
from __future__ import annotations

import math
from pathlib import Path

from matplotlib.figure import Figure

from .. import units
from ..scene import KEYS_BY_NAME
from . import save

DEFAULT_OUTPUTS = ("S_eff_max", "p_min", "p_max", "p_edge", "un_max_inward_center",
                   "un_max_outward_limbus", "u_max", "iterations")
DECADE = 10.0  # the span (max / min) from which an axis of positive values is logarithmic
MAX_SERIES = 10  # more combinations of the other parameters than this are drawn as points


def label(key: str) -> str:
    """An output's axis label: its name and the unit people read."""
    q = units.QUANTITIES.get(key)
    if q is None:
        return key
    return f"{q.label} [{q.shown}]" if q.shown else q.label


def param_label(key: str) -> str:
    """A swept scene key with its unit (µm for the thickness keys, as the scene states them)."""
    k = KEYS_BY_NAME.get(key)
    unit = "" if k is None or k.unit == "-" else k.unit.replace("um", "µm")
    return f"{key} [{unit}]" if unit else key


def scaled(key: str, v):
    return None if v is None else units.shown(key, v)


def log_scale(values) -> bool:
    """True when ``values`` (3 or more) are all positive and span at least :data:`DECADE`."""
    v = [x for x in values if x is not None]
    return len(v) > 2 and min(v) > 0 and max(v) / min(v) >= DECADE


def _number(v) -> float | None:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return None
    return float(v) if math.isfinite(v) else None


def plot_sweep(meta: dict, rows: list[dict], out_dir, outputs=None) -> list[Path]:
    """One PNG per swept parameter: each headline output against it, one line per combination
    of the other swept parameters. Failed cases are left out. Returns the paths written."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = [r for r in rows if r.get("status") != "failed"]
    outputs = [k for k in (outputs or meta.get("outputs") or DEFAULT_OUTPUTS)
               if any(_number(r.get(k)) is not None for r in rows)]
    paths = []
    if not rows or not outputs:
        return paths
    params = meta["params"]
    order = {p: _first_seen([c["params"].get(p) for c in meta["cases"]]) for p in params}
    for p in params:
        paths.append(_param_figure(p, [q for q in params if q != p], order, rows, outputs,
                                   out_dir / f"sweep_{_safe(p)}.png"))
    return paths


def _first_seen(values):
    out = []
    for v in values:
        if v not in out:
            out.append(v)
    return out


def _safe(name: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "._-" else "_" for ch in name)


def _param_figure(p, others, order, rows, outputs, path) -> Path:
    categorical = any(isinstance(v, (str, bool)) for v in order[p])
    xs_all = order[p]
    pos = {v: i for i, v in enumerate(xs_all)}
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        groups.setdefault(tuple(r.get(q) for q in others), []).append(r)
    as_lines = len(groups) <= MAX_SERIES
    ncol = min(4, len(outputs))
    nrow = math.ceil(len(outputs) / ncol)
    fig = Figure(figsize=(3.6 * ncol, 2.9 * nrow + 0.4), layout="constrained")
    axes = fig.subplots(nrow, ncol, squeeze=False)
    logx = not categorical and all(isinstance(v, (int, float)) for v in xs_all) and log_scale(xs_all)
    for ax, key in zip(axes.flat, outputs):
        ys = []
        for g, rs in groups.items():
            pts = sorted((pos[r[p]], r[p], scaled(key, _number(r.get(key)))) for r in rs if r.get(p) in pos)
            pts = [(i, x, y) for i, x, y in pts if y is not None]
            if not pts:
                continue
            x = [i if categorical else xv for i, xv, _ in pts]
            y = [yv for _, _, yv in pts]
            ys += y
            name = ", ".join(f"{q}={v}" for q, v in zip(others, g)) or None
            if as_lines:
                ax.plot(x, y, "o-", ms=3, lw=1.2, label=name)
            else:
                ax.plot(x, y, ".", ms=3, color="0.3")
        ax.set_ylabel(label(key), fontsize=8)
        ax.set_xlabel(param_label(p), fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
        if logx:
            ax.set_xscale("log")
        if logx and log_scale(ys):  # log-log: a power law is a straight line
            ax.set_yscale("log")
        else:
            ax.ticklabel_format(axis="y", style="sci", scilimits=(-3, 4), useOffset=False)
        if categorical:
            ax.set_xticks(range(len(xs_all)), [str(v) for v in xs_all], rotation=30, fontsize=7)
    for ax in list(axes.flat)[len(outputs):]:
        ax.axis("off")
    if as_lines and others:
        h, lab = axes.flat[0].get_legend_handles_labels()
        if lab:
            fig.legend(h, lab, loc="outside lower center", ncol=min(3, len(lab)), fontsize=7, frameon=False)
    note = "" if as_lines or not others else f" ({len(groups)} combinations of the others, as points)"
    fig.suptitle(f"sweep over {p}{note}", fontsize=10)
    return save(fig, path, dpi=110)
