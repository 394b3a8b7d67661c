"""Units: the model's (cm, MPa) and the people's (µm, Pa with mmHg), and what each output is in.

The model computes in cm and MPa, the units of the paper; data files keep them (named in every
column header). People read displacements in µm and pressures in Pa, so the console, the
figures and the reports convert here, and nowhere else.
"""
from __future__ import annotations

from dataclasses import dataclass

UM_PER_CM = 1e4
MM_PER_CM = 10.0
PA_PER_MPA = 1e6
PA_PER_MMHG = 133.322387415  # conventional millimetre of mercury (BS 350)


@dataclass(frozen=True)
class Quantity:
    label: str       # what it is, in words
    unit: str        # the model's unit (data files)
    shown: str       # the unit people read (console, figures, reports)
    factor: float    # model unit -> shown unit


_LENGTH = ("cm", "µm", UM_PER_CM)
_PRESSURE = ("MPa", "Pa", PA_PER_MPA)
_NONE = ("", "", 1.0)

# summary key -> Quantity: the headline numbers of a result (docs/outputs.md lists them).
QUANTITIES = {k: Quantity(label, *u) for k, label, u in (
    ("Sigma", "Σ = R'(0)", _NONE),
    ("p0", "p(0)", _PRESSURE), ("p_min", "min p", _PRESSURE), ("p_max", "max p", _PRESSURE),
    ("p_edge", "p at the lens edge", _PRESSURE), ("p_abs_max", "peak |p|", _PRESSURE),
    ("R_lens_edge", "deformed lens edge R", ("cm", "cm", 1.0)),
    ("un_max_inward_center", "max inward u_n, r ≤ 0.4 cm", _LENGTH),
    ("un_max_outward_limbus", "max outward u_n, 0.4 < r < 0.65 cm", _LENGTH),
    ("un_max_inward_edge", "max inward u_n, 0.65 ≤ r ≤ 0.8 cm", _LENGTH),
    ("un_abs_max", "max |u_n|", _LENGTH), ("u_max", "max |u| in the eye", _LENGTH),
    ("S_abs_max", "max |S_ij|", _PRESSURE), ("S_eff_max", "max effective stress", _PRESSURE),
    ("iterations", "coupling iterations", _NONE), ("n_vertices", "mesh vertices", _NONE),
    ("wall_s", "wall time", ("s", "s", 1.0)), ("time_s", "case time", ("s", "s", 1.0)),
)}


def um(x_cm):
    """A length in cm, in µm."""
    return x_cm * UM_PER_CM


def pa(x_mpa):
    """A pressure or stress in MPa, in Pa."""
    return x_mpa * PA_PER_MPA


def pressure_text(p_mpa: float) -> str:
    """A pressure for people: Pa with mmHg in brackets.

    >>> pressure_text(-3.2e-5)
    '-32 Pa (-0.24 mmHg)'
    """
    p = pa(p_mpa)
    return f"{p:.3g} Pa ({p / PA_PER_MMHG:.2g} mmHg)"


def shown(key: str, value):
    """``value`` of the summary key ``key`` in the unit people read (unknown keys unchanged)."""
    q = QUANTITIES.get(key)
    return value if q is None or value is None else value * q.factor
