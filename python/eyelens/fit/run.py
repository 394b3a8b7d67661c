"""The fit command: check the output folder, run the lenses as a sweep, rank them, write the report."""
from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

from .. import sweep as sw
from ..scene import Scene
from .catalogue import FitPlan, fit_case, plan_fit
from .rank import Ranked, rank
from .report import check_report, write_report


@dataclass
class FitReport:
    """What :func:`fit` did: the ranking and where the report is."""

    out: Path
    report: Path  # report.md, in the report folder
    ranked: list[Ranked]
    unranked: list[dict]
    weights: dict  # the weights in the score


def check_out(out, plan: FitPlan, extend: bool = False, restart: bool = False):
    """Refuse (ParameterError) an output folder the fit would refuse (see
    :func:`eyelens.sweep.check_out`), or one whose ``report/`` eyelens fit did not write. Changes nothing."""
    sw.check_out(out, plan.sweep, extend, restart)
    check_report(out)


def fit(eye: str | Scene, catalogue, out, *, weights=None, overrides: dict | None = None,
        case_fn=None, executor=None, workers: int | None = None, progress: bool = True,
        max_cases: int | None = None, extend: bool = False, restart: bool = False,
        reuse_other_versions: bool = False) -> FitReport:
    """Run every lens of a catalogue on one eye, rank the lenses and write the report.

    Parameters
    ----------
    eye : str or Scene
        An eye preset name (``"average"``, ``"steep_cornea"``...), a scene file, or a Scene;
        its lens keys are replaced by each candidate's.
    catalogue : str, Path or Catalogue
        The catalogue file (its format: :mod:`eyelens.fit.catalogue`) or one already read.
    out : str or Path
        The output folder: the sweep's cases, and ``report/`` with ``report.md`` (pressures in
        Pa with mmHg, displacements in µm), ``ranking.csv`` (the model's units, named in the
        header: ``S_eff_max_MPa``, ``un_max_inward_center_cm``) and the figures.
    weights : str or dict, optional
        ``"S_eff_max=1,p_abs_max=2"`` or a dict; the criteria and the score:
        :mod:`eyelens.fit.rank`.
    overrides, max_cases
        Scene keys set on every case; the largest number of lenses
        (:func:`~eyelens.fit.catalogue.plan_fit`).
    case_fn, executor, workers, progress, extend, restart, reuse_other_versions
        How the lenses run and how ``out`` is reused: see :func:`run_fit` and
        :func:`~eyelens.sweep.run_sweep`.

    Returns
    -------
    FitReport
        The ranked lenses (best first), those not ranked, the weights in the score, and the
        path of report.md.

    Raises
    ------
    ParameterError
        A bad catalogue, eye or weight, or an ``out`` (or its ``report/``) that eyelens did
        not write; before any lens runs.

    Examples
    --------
    >>> import tempfile
    >>> from eyelens.fit import catalogue_from_dict, fit
    >>> cat = catalogue_from_dict({"lenses": {"soft": {"E": 0.1}, "stiff": {"E": 1.0}}})
    >>> rep = fit(Scene({"eye": {"model": "rigid"}}), cat, tempfile.mkdtemp() + "/fit",   # the lens alone
    ...           executor="inline", progress=False)
    >>> [r.name for r in rep.ranked], rep.report.name
    (['soft', 'stiff'], 'report.md')
    """
    plan = plan_fit(eye, catalogue, weights=weights, overrides=overrides, max_cases=max_cases)
    return run_fit(plan, out, case_fn=case_fn, executor=executor, workers=workers, progress=progress,
                   extend=extend, restart=restart, reuse_other_versions=reuse_other_versions)


def run_fit(plan: FitPlan, out, *, case_fn=None, executor=None, workers: int | None = None,
            progress: bool = True, extend: bool = False, restart: bool = False,
            reuse_other_versions: bool = False) -> FitReport:
    """Run a planned fit into ``out``. ``case_fn``: the solve each lens's case wraps (default
    :func:`eyelens.sweep.solve_case`); ``executor``, ``workers``, ``progress``, ``extend``,
    ``restart``, ``reuse_other_versions``: how to run and how to reuse ``out`` (see
    :func:`~eyelens.sweep.run_sweep`)."""
    check_out(out, plan, extend, restart)  # the report's place too, before any lens runs
    fn = functools.partial(fit_case, inner=case_fn) if case_fn else fit_case
    run = sw.run_sweep(plan.sweep, out, case_fn=fn, executor=executor, workers=workers, progress=progress,
                       extend=extend, restart=restart, reuse_other_versions=reuse_other_versions)
    ranked, used, notes = rank(run.rows, plan.weights)
    unranked = [r for r in run.rows if r.get("status") != "ok"]
    report = write_report(Path(out), plan, ranked, unranked, used, notes)
    return FitReport(Path(out), report, ranked, unranked, used)
