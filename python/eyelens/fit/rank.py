"""The ranking of a fit: the criteria, their weights and the score of each lens.

With ``v_c`` the value of criterion c (a magnitude, >= 0), ``best_c`` its smallest value among
the ranked lenses and ``f_c`` a floor below which differences are not resolved by the model::

    n_c = max(v_c, f_c) / max(best_c, f_c)          (1 for the best lens, 2 for twice as much)
    score = sum_c w_c n_c / sum_c w_c                (1 = best in every criterion)

Lenses are ranked by increasing score. Only converged lenses are ranked; criteria that the
run cannot give (the rigid eye has no stresses or displacements) are dropped and said so.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .. import units
from ..errors import ParameterError


@dataclass(frozen=True)
class Criterion:
    key: str  # a summary key; its units (data files, report) are eyelens.units'
    meaning: str
    floor: float  # in the summary's unit: differences below this are below the model's resolution
    elastic_only: bool

    @property
    def quantity(self) -> units.Quantity:
        return units.QUANTITIES[self.key]


CRITERIA = {c.key: c for c in (
    Criterion("S_eff_max", "maximum effective (von Mises) stress in the eye", 1e-9, True),
    Criterion("p_abs_max", "peak suction pressure |p| under the lens", 1e-9, False),
    Criterion("un_max_outward_limbus", "limbal displacement: max outward u_n for 0.4 < r < 0.65 cm", 1e-7, True),
    Criterion("un_max_inward_center", "central displacement: max inward u_n for r <= 0.4 cm", 1e-7, True),
    Criterion("p_edge", "|p| at the lens edge", 1e-9, False),
)}
DEFAULT_WEIGHTS = {k: 1.0 for k in CRITERIA}


def parse_weights(spec, where: str = "--weights") -> dict:
    """``"S_eff_max=1,p_abs_max=2"`` or a dict; names must be criteria, weights >= 0."""
    if isinstance(spec, str):
        d = {}
        for item in filter(None, (s.strip() for s in spec.split(","))):
            if "=" not in item:
                raise ParameterError(f"{where} {item!r}: expected NAME=WEIGHT")
            k, v = item.split("=", 1)
            try:
                d[k.strip()] = float(v)
            except ValueError:
                raise ParameterError(f"{where} {item!r}: the weight must be a number") from None
        spec = d
    if not isinstance(spec, dict):
        raise ParameterError(f"{where} = {spec!r}: expected NAME = WEIGHT pairs")
    for k, v in spec.items():
        if k not in CRITERIA:
            raise ParameterError(f"{where}: unknown criterion {k!r}; allowed: {', '.join(CRITERIA)}")
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
            raise ParameterError(f"{where}: {k} = {v!r}: a weight must be a finite number >= 0")
    return {k: float(v) for k, v in spec.items()}


def ranking_header(used) -> list[str]:
    """The columns of ranking.csv: the criteria in the model's units (``S_eff_max_MPa``,
    ``un_max_inward_center_cm``: :func:`eyelens.units.column`), then the normalised values ``n_<criterion>``."""
    return ["rank", "lens", "score"] + [units.column(k) for k in CRITERIA] + [f"n_{k}" for k in used]


@dataclass
class Ranked:
    name: str
    values: dict  # criterion -> magnitude in summary units
    normalised: dict
    score: float
    row: dict


def criterion_value(key: str, row: dict) -> float | None:
    v = row.get(key)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        return None
    # Magnitudes: no outward (inward) displacement at all counts as 0, the best possible.
    return abs(v) if key in ("p_edge", "p_abs_max") else max(float(v), 0.0)


def rank(rows: list[dict], weights: dict) -> tuple[list[Ranked], dict, list[str]]:
    """(ranked lenses, the weights used, notes). Only rows with status "ok" are ranked."""
    ok = [r for r in rows if r.get("status") == "ok"]
    notes = []
    used = {}
    for k, w in weights.items():
        if w <= 0:
            continue
        if ok and all(criterion_value(k, r) is not None for r in ok):
            used[k] = w
        elif ok:
            notes.append(f"`{k}` is not available for every lens "
                         f"({'the rigid eye has no FE solution' if CRITERIA[k].elastic_only else 'missing'}); "
                         "left out of the score")
    if ok and not used:
        raise ParameterError("--weights: no criterion with a positive weight is available for these runs")
    best = {k: min(criterion_value(k, r) for r in ok) for k in used}
    ranked = []
    for r in ok:
        vals = {k: criterion_value(k, r) for k in CRITERIA if criterion_value(k, r) is not None}
        norm = {k: max(vals[k], CRITERIA[k].floor) / max(best[k], CRITERIA[k].floor) for k in used}
        score = sum(used[k] * norm[k] for k in used) / sum(used.values())
        ranked.append(Ranked(r["lens"], vals, norm, score, r))
    ranked.sort(key=lambda x: (x.score, x.name))
    return ranked, used, notes
