"""A case's row (``row.json``): where the case sits in the sweep, what computed it, its outcome;
and the checks that tell a row of a case from anything else found on disk."""
from __future__ import annotations

import json
from pathlib import Path

from ..files import json_default
from ..provenance import numbers_version

STATUSES = ("ok", "not_converged", "failed")
ROW = "row.json"
ROW_KEYS = ("index", "id", "params", "version", "status")  # a row has at least these


def new_row(task: dict) -> dict:
    """The start of a case's row: where the case sits in the sweep, and what computes it."""
    return {"index": task["index"], "id": task["id"], "params": plain(task["params"]),
            "version": numbers_version()}


def row_problem(row, case) -> str | None:
    """None if ``row`` (a parsed row.json) is a row of ``case``, wherever it sits in a sweep;
    else what is wrong."""
    if not isinstance(row, dict):
        return f"row.json holds {_short(row)}, not a row"
    missing = [k for k in ROW_KEYS if k not in row]
    if missing:
        return f"row.json has no {missing[0]!r}"
    if row["id"] != case.id:
        return f"row.json is the row of case {_short(row['id'])}"
    if row["status"] not in STATUSES:
        return f"row.json: status {_short(row['status'])} is not one of {', '.join(STATUSES)}"
    if isinstance(row["index"], bool) or not isinstance(row["index"], int) or row["index"] < 0:
        return f"row.json: index {_short(row['index'])} is not a case index"
    if not isinstance(row["params"], dict) or not isinstance(row["version"], dict):
        return "row.json: params and version must be tables"
    bad = [k for k, v in [*row.items(), *row["version"].items()] if k not in ("params", "version") and not _scalar(v)]
    return f"row.json: {bad[0]} is not a number or text" if bad else None


def position_problem(row: dict, case) -> str | None:
    """None if ``row`` (a row of ``case``) sits where the sweep puts the case, else where it sits."""
    if row["index"] == case.index and row["params"] == plain(case.params):
        return None
    return f"row.json places the case at index {row['index']} with {row['params']}, the sweep at {case.index}"


def plain(x):
    """``x`` as it reads back from JSON (tuples become lists, numpy scalars numbers)."""
    return json.loads(json.dumps(x, default=json_default))


def _scalar(v) -> bool:
    return v is None or isinstance(v, (bool, int, float, str))


def _short(v) -> str:
    text = json.dumps(v, default=str)
    return text if len(text) <= 40 else text[:37] + "..."


def write_row(folder: Path, row: dict):
    (folder / ROW).write_text(json.dumps(row, indent=1, default=json_default) + "\n")
