"""One case: run it (in a worker), make its row, commit its folder ``cases/<id>/`` in one step.

:func:`execute_case` and the case functions run in worker processes, which import them by
qualified name: they stay at module level. :func:`record_failure` runs in the sweep's process.
"""
from __future__ import annotations

import time
import traceback
from pathlib import Path
from typing import Callable

from .. import folders
from ..scene import Scene, _flatten
from .rows import new_row, write_row
from .spec import Case

# A summary's provenance has ~15 entries (library versions, machine, time). The table keeps the
# git commit, which tells two builds of one version apart; the version and solver revision are
# columns of every row (table.VERSION_COLUMNS); the rest stays in each case's summary.json.
TABLE_PROVENANCE = ("git_commit",)


def solve_case(scene: Scene):
    """The default case function: :func:`eyelens.solve` (safe in concurrent threads)."""
    from ..pipeline import solve

    return solve(scene)


def case_task(case: Case) -> dict:
    """What a worker gets of a case: plain data, cheap to pickle."""
    return {"index": case.index, "id": case.id, "params": case.params, "scene": case.scene}


def execute_case(case_fn: Callable, case: dict, out: str) -> dict:
    """Run one case (a :func:`case_task`) and commit its folder ``cases/<id>/`` atomically;
    return its row.

    Errors of the case (any exception) are recorded in the row; the sweep goes on.
    """
    t0 = time.perf_counter()
    row = new_row(case)
    result, tb = None, None
    try:
        result = case_fn(Scene(case["scene"]))
        status = "ok" if result.converged else "not_converged"
        row.update(status=status, error_type="", error="" if status == "ok" else
                   str(result.summary.get("stop_reason", "")))
    except Exception as e:  # the case failed; record why and go on
        row.update(_failure(e))
        tb = traceback.format_exc()
    row["time_s"] = None
    if result is not None:
        row.update(flatten_summary(result.summary))
    commit_case(Path(out), case["id"], row, result=result, tb=tb, t0=t0)
    return row


def record_failure(out: Path, case: Case, err: BaseException, kind: str | None = None) -> dict:
    """Commit the row of a case that failed outside :func:`execute_case` (its worker died, the
    executor raised); ``kind`` replaces the exception's type name. Returns the row."""
    row = {**new_row(case_task(case)), **_failure(err, kind), "time_s": None}
    commit_case(out, case.id, row, tb="".join(traceback.format_exception(err)))
    return row


def _failure(err: BaseException, kind: str | None = None) -> dict:
    return {"status": "failed", "error_type": kind or type(err).__name__,
            "error": str(err).splitlines()[0] if str(err) else ""}


def flatten_summary(summary: dict) -> dict:
    """summary.json as one flat row: nested dicts (``stages_s``) become ``stages_s.<name>``;
    of ``provenance`` only :data:`TABLE_PROVENANCE`."""
    out = {}
    for k, v in summary.items():
        if k == "scene":
            continue
        if k == "provenance" and isinstance(v, dict):
            v = {kk: v[kk] for kk in TABLE_PROVENANCE if kk in v}
        if isinstance(v, dict):
            out.update({f"{k}.{kk}": vv for kk, vv in _flatten(v).items()})
        elif isinstance(v, (bool, int, float, str)) or v is None:
            out[k] = v
        elif hasattr(v, "item"):
            out[k] = v.item()
    return out


def commit_case(out: Path, cid: str, row: dict, result=None, tb: str | None = None, t0: float | None = None):
    """Write ``cases/<id>/`` (result files, row.json, traceback, manifest) in one commit.
    With ``t0`` (a perf_counter start), ``row["time_s"]`` is set to the time until the result is saved."""
    # No fsync per case: the commit makes a killed sweep safe, an fsync costs as much as a tenth
    # of a fast case, and after a power loss a torn file fails the manifest's checksum.
    with folders.staged(out / "cases" / cid, "case", owned=True, what="sweep case") as stage:
        if result is not None:
            result.write_files(stage, vtu=result.scene.get("output", {}).get("vtu", True))
        if tb:
            (stage / "traceback.txt").write_text(tb)
        if t0 is not None:
            row["time_s"] = time.perf_counter() - t0
        write_row(stage, row)
