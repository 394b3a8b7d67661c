"""Lens fitting: run a catalogue of candidate lenses on one eye and rank them.

* :mod:`.catalogue`: the catalogue file (its format is there), the eye scene, the sweep of one
  case per lens, the plan of a fit (:func:`plan_fit`).
* :mod:`.rank`: the criteria, their weights and the score (the formula is there).
* :mod:`.report`: the report folder ``report/``, committed as one unit; :mod:`.markdown` its text.
* :mod:`.run`: :func:`fit` (plan and run) and :func:`run_fit` (run a plan).

Everything the command line and a user call is importable from here.
"""
from .catalogue import (CATALOGUE_TOP_LEVEL, FIT_OUTPUTS, Candidate, Catalogue, FitPlan, catalogue_from_dict,
                        eye_scene, fit_case, fit_sweep, load_catalogue, plan_fit)
from .markdown import MEANING, report_markdown
from .rank import CRITERIA, DEFAULT_WEIGHTS, Criterion, Ranked, criterion_value, parse_weights, rank
from .report import REPORT, REPORT_KIND, check_report, write_report
from .run import FitReport, check_out, fit, run_fit

__all__ = [
    "Candidate", "Catalogue", "FitPlan", "catalogue_from_dict", "load_catalogue", "eye_scene", "fit_sweep",
    "fit_case", "plan_fit", "FIT_OUTPUTS", "CATALOGUE_TOP_LEVEL",
    "Criterion", "CRITERIA", "DEFAULT_WEIGHTS", "Ranked", "criterion_value", "parse_weights", "rank",
    "MEANING", "report_markdown", "REPORT", "REPORT_KIND", "check_report", "write_report",
    "FitReport", "check_out", "fit", "run_fit",
]
