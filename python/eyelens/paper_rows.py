"""The paper's quantitative statements against eyelens: one row each, and the comparison table.

A row holds the statement, the paper's number, ours, the relative difference and a verdict; a
row that differs links to its explanation in docs/paper-comparison.md.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

from . import units

DOC = "docs/paper-comparison.md"


@dataclass
class Row:
    """One quantitative statement of the paper, and ours."""

    id: str
    scenario: str
    statement: str
    paper: str
    ours: str
    rel_diff: str
    verdict: str
    note: str = ""


REL_TOL = 0.02  # the two limbus modes alone move the headline numbers by up to 1.5 % (docs/derivations.md D16.3)


def _num_row(id, scenario, statement, paper, ours, *, digits=None, sig=None, rel_tol=REL_TOL, unit="", note=""):
    """A numeric row. It agrees when |ours - paper| is within half a unit of the paper's last
    printed digit (``digits`` decimals, or ``sig`` significant digits) or within ``rel_tol``
    (2 % unless the paper says "about")."""
    diff = (ours - paper) / abs(paper) if paper else float("nan")
    tol = 0.0
    if digits is not None:
        tol = 0.5 * 10.0 ** (-digits)
    if sig is not None:
        tol = 0.5 * 10.0 ** (math.floor(math.log10(abs(paper))) - sig + 1)
    if rel_tol is not None:
        tol = max(tol, rel_tol * abs(paper))
    ok = abs(ours - paper) <= tol
    fmt = f"{{:.{max(digits or 0, 3)}g}}" if digits is None else f"{{:.{digits + 2}f}}"
    return Row(id, scenario, statement, f"{paper:g} {unit}".strip(), _ours(fmt.format(ours), ours, unit),
               f"{diff:+.1%}", "agrees" if ok else "differs", "" if ok else note)


def _bool_row(id, scenario, statement, holds, ours_text, note=""):
    return Row(id, scenario, statement, "yes", ours_text, "", "agrees" if holds else "differs",
               "" if holds else note)


def _bound_row(id, scenario, statement, bound, ours, unit="", note=""):
    return Row(id, scenario, statement, f"< {bound:g} {unit}".strip(), _ours(f"{ours:.3g}", ours, unit), "",
               "agrees" if ours < bound else "differs", "" if ours < bound else note)


def _ours(text: str, ours: float, unit: str) -> str:
    """Our number as the paper states it (its unit), and a pressure or stress also in Pa."""
    return f"{text} MPa ({units.sig(units.pa(ours))} Pa)" if unit == "MPa" else f"{text} {unit}".strip()


def write_comparison(rows: list[Row], out: Path):
    cols = list(Row.__dataclass_fields__)
    with open(out / "comparison.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for r in rows:
            w.writerow([getattr(r, c) for c in cols])
    lines = ["# The paper's statements against eyelens", "",
             "| id | scenario | statement | paper | eyelens | rel. diff | verdict |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        verdict = f"[{r.verdict}](../{DOC}#{r.note})" if r.note else r.verdict
        lines.append(f"| {r.id} | {r.scenario} | {r.statement} | {r.paper} | {r.ours} | {r.rel_diff} | {verdict} |")
    (out / "comparison.md").write_text("\n".join(lines) + "\n")


