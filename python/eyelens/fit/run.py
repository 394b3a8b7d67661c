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
    """Run every lens of ``catalogue`` (a path or :class:`~eyelens.fit.catalogue.Catalogue`) on
    ``eye`` and write the report (:mod:`eyelens.fit.report`) into ``out``, beside the sweep's
    cases. ``weights``, ``overrides``, ``max_cases`` (the largest number of lenses): see
    :func:`~eyelens.fit.catalogue.plan_fit`; the others: see :func:`run_fit`."""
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
