"""Figures of a sweep (headline outputs against the swept parameters) and of a lens fit.

Displacements are drawn in micrometres, stresses and pressures in MPa, lengths in cm.
"""
from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

UM = 1e4  # cm -> um
DEFAULT_OUTPUTS = ("S_eff_max", "p_min", "p_max", "p_edge", "un_max_inward_center",
                   "un_max_outward_limbus", "u_max", "iterations")
# summary key -> (label, scale, unit)
LABELS = {
    "S_eff_max": ("max effective stress", 1.0, "MPa"), "S_abs_max": ("max |S_ij|", 1.0, "MPa"),
    "p0": ("p(0)", 1.0, "MPa"), "p_min": ("min p", 1.0, "MPa"), "p_max": ("max p", 1.0, "MPa"),
    "p_edge": ("p at the lens edge", 1.0, "MPa"), "p_abs_max": ("peak |p|", 1.0, "MPa"),
    "un_max_inward_center": ("max inward u_n, centre", UM, "µm"),
    "un_max_outward_limbus": ("max outward u_n, limbus", UM, "µm"),
    "un_max_inward_edge": ("max inward u_n, lens edge", UM, "µm"),
    "un_abs_max": ("max |u_n|", UM, "µm"), "u_max": ("max |u|", UM, "µm"),
    "R_lens_edge": ("deformed lens edge R", 1.0, "cm"), "Sigma": ("Σ = R'(0)", 1.0, ""),
    "iterations": ("coupling iterations", 1.0, ""), "wall_s": ("wall time", 1.0, "s"),
    "time_s": ("case time", 1.0, "s"),
}
MAX_SERIES = 10  # more combinations of the other parameters than this are drawn as points


def label(key: str) -> str:
    name, _, unit = LABELS.get(key, (key, 1.0, ""))
    return f"{name} [{unit}]" if unit else name


def scaled(key: str, v):
    s = LABELS.get(key, (key, 1.0, ""))[1]
    return None if v is None else v * s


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
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.6 * ncol, 2.9 * nrow + 0.4), squeeze=False,
                             layout="constrained")
    positive = not categorical and all(isinstance(v, (int, float)) and v > 0 for v in xs_all)
    logx = positive and len(xs_all) > 2 and max(xs_all) / min(xs_all) >= 50
    for ax, key in zip(axes.flat, outputs):
        for gi, (g, rs) in enumerate(groups.items()):
            pts = sorted((pos[r[p]], r[p], scaled(key, _number(r.get(key)))) for r in rs if r.get(p) in pos)
            pts = [(i, x, y) for i, x, y in pts if y is not None]
            if not pts:
                continue
            x = [i if categorical else xv for i, xv, _ in pts]
            y = [yv for _, _, yv in pts]
            name = ", ".join(f"{q}={v}" for q, v in zip(others, g)) or None
            if as_lines:
                ax.plot(x, y, "o-", ms=3, lw=1.2, label=name)
            else:
                ax.plot(x, y, ".", ms=3, color="0.3")
        ax.set_ylabel(label(key), fontsize=8)
        ax.set_xlabel(p, fontsize=8)
        ax.tick_params(labelsize=7)
        ax.ticklabel_format(axis="y", style="sci", scilimits=(-3, 4), useOffset=False)
        ax.grid(alpha=0.3)
        if logx:
            ax.set_xscale("log")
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
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# -- lens fit ---------------------------------------------------------------------------------
def fit_criteria_figure(ranked, criteria, path) -> Path:
    """Grouped bars: each criterion normalised by the catalogue's best (1 = best), per lens,
    lenses in rank order; the score is the weighted mean of the bars."""
    names = [r.name for r in ranked]
    n, m = len(names), len(criteria)
    fig, ax = plt.subplots(figsize=(max(6.0, 0.9 * n + 2), 3.8))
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
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def fit_profiles_figure(profiles: dict, path) -> Path:
    """Suction pressure p(R) under every lens and, when the eye is elastic, the normal
    displacement u_n(r) of the ocular surface. ``profiles[name] = (lens, surface)`` dicts."""
    elastic = any(s and "u_n" in s for _, s in profiles.values())
    fig, axes = plt.subplots(1, 2 if elastic else 1, figsize=(11 if elastic else 6, 3.8), squeeze=False)
    ax = axes[0, 0]
    for name, (lens, _) in profiles.items():
        ax.plot(lens["R"], lens["p"], lw=1.2, label=name)
    ax.axhline(0, color="0.5", lw=0.8)
    ax.set_xlabel("R (deformed radial position) [cm]")
    ax.set_ylabel("suction pressure p [MPa]")
    ax.ticklabel_format(axis="y", style="sci", scilimits=(-3, 3))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    if elastic:
        ax = axes[0, 1]
        for name, (_, s) in profiles.items():
            if s and "u_n" in s:
                ax.plot(s["r"], np.asarray(s["u_n"]) * UM, lw=1.2, label=name)
        ax.axhline(0, color="0.5", lw=0.8)
        ax.set_xlim(0, 0.9)
        ax.set_xlabel("r [cm]")
        ax.set_ylabel("normal displacement u_n [µm] (outward > 0)")
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)
