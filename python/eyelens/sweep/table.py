"""The table of a sweep: its columns, ``table.csv`` (and ``table.parquet`` when pyarrow is
importable) written from the rows, and ``table.csv`` read back."""
from __future__ import annotations

import csv
import io
import os
from pathlib import Path
from typing import Sequence

from .atomic import temp_path, write_atomic

TABLE_CSV, TABLE_PARQUET = "table.csv", "table.parquet"
LEAD_COLUMNS = ("index", "id")
STATUS_COLUMNS = ("status", "error_type", "error", "time_s")
VERSION_COLUMNS = ("eyelens", "solver_revision")  # the keys of provenance.numbers_version()
TEXT_COLUMNS = ("id", "status", "error_type", "error", "stop_reason", "eyelens",
                "provenance.git_commit")  # never parsed as numbers
# Headline numbers first in the table, in this order; the others follow alphabetically.
HEADLINE = ("converged", "iterations", "stop_reason", "Sigma", "p0", "p_min", "r_p_min", "p_max",
            "p_edge", "R_lens_edge", "un_max_inward_center", "un_max_outward_limbus",
            "un_max_inward_edge", "un_abs_max", "u_max", "S_abs_max", "S_eff_max")
_PLACE = ("index", "id", "params", "version")  # where and by what: the rest is the case's outcome


def table_row(case, row: dict) -> dict:
    """A case's table row: index and params from the sweep's definition, the rest from its row."""
    version = {k: row["version"].get(k) for k in VERSION_COLUMNS}
    return {"index": case.index, "id": case.id, **case.params, **version,
            **{k: v for k, v in row.items() if k not in _PLACE}}


def table_columns(rows: list[dict], params: Sequence[str]) -> list[str]:
    """Index, id, the swept keys, status, version; then the :data:`HEADLINE` numbers the rows
    have, in that order; then the rest, alphabetically."""
    lead = list(LEAD_COLUMNS) + list(params) + list(STATUS_COLUMNS) + list(VERSION_COLUMNS)
    seen = {k for r in rows for k in r} - set(lead)
    head = [k for k in HEADLINE if k in seen]
    return lead + head + sorted(seen - set(head))


def write_table(out: Path, params: Sequence[str], cases, rows: dict, parquet: bool = False) -> list[dict]:
    """table.csv (and table.parquet) in ``out`` of the cases with a row, in case order, written
    atomically; index and params from ``cases`` (the definition). Returns the table's rows."""
    table = [table_row(c, rows[c.id]) for c in cases if c.id in rows]
    cols = table_columns(table, params)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in table:
        w.writerow({k: _csv_value(r.get(k)) for k in cols})
    write_atomic(out / TABLE_CSV, buf.getvalue())
    if parquet:
        _write_parquet(out / TABLE_PARQUET, table, cols)
    return table


def _csv_value(v):
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)
    return v


def _write_parquet(path: Path, rows: list[dict], cols: list[str]):
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return
    data = {c: [r.get(c) for r in rows] for c in cols}
    tmp = temp_path(path)
    pq.write_table(pa.table(data), tmp)
    os.replace(tmp, path)


def read_table(path) -> list[dict]:
    """table.csv back as dicts of typed values (numbers, booleans, strings; empty -> None)."""
    with open(path, newline="") as f:
        return [{k: v if k in TEXT_COLUMNS else _parse(v) for k, v in r.items()} for r in csv.DictReader(f)]


def _parse(v: str):
    if v == "":
        return None
    if v in ("True", "False"):
        return v == "True"
    for t in (int, float):
        try:
            return t(v)
        except ValueError:
            pass
    return v
