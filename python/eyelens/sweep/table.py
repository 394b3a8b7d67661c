"""The table of a sweep: its columns, ``table.csv`` (and ``table.parquet`` when pyarrow is
importable) written from the rows, ``table.csv`` read back, and the table as a pandas DataFrame
or (a grid sweep) an xarray Dataset.

The rows are keyed by the names of the summary and the scene (``p0``, ``lens.E``); the files
and the frames name each column with its unit (``p0_MPa``, ``lens.E_MPa``:
:func:`eyelens.units.column`), and :func:`read_table` gives the rows back under the plain
names, from a table of this version or of an earlier one (whose headers had no units).
"""
from __future__ import annotations

import csv
import io
import math
import os
from pathlib import Path
from typing import Sequence

from .. import frames, units
from ..errors import ParameterError
from ..scene import KEYS_BY_NAME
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
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([column_name(k) for k in cols])
    w.writerows([_csv_value(r.get(k)) for k in cols] for r in table)
    write_atomic(out / TABLE_CSV, buf.getvalue())
    if parquet:
        _write_parquet(out / TABLE_PARQUET, table, cols)
    return table


def column_unit(name: str) -> str:
    """The model unit of a table column: a scene key's (eyelens.scene), else an output's."""
    key = KEYS_BY_NAME.get(name)
    return key.unit if key is not None else units.unit_of(name)


def column_name(name: str) -> str:
    """The column of ``name`` in table.csv, table.parquet and the frames.

    >>> column_name("lens.E"), column_name("p0"), column_name("status"), column_name("time_s")
    ('lens.E_MPa', 'p0_MPa', 'status', 'time_s')
    """
    return units.column(name, column_unit(name))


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
    data = {column_name(c): [r.get(c) for r in rows] for c in cols}
    tmp = temp_path(path)
    pq.write_table(pa.table(data), tmp)
    os.replace(tmp, path)


def read_table(path) -> list[dict]:
    """table.csv back as dicts of typed values (numbers, booleans, strings; empty -> None), keyed
    by the plain names (``p0``, ``lens.E``), whether the headers name units or are the plain
    names (tables written before the units were named)."""
    with open(path, newline="") as f:
        reader = csv.reader(f)
        names = [units.name_of(h, column_unit) for h in next(reader, [])]
        return [{k: v if k in TEXT_COLUMNS else _parse(v) for k, v in zip(names, r)} for r in reader]


def table_params(rows: list[dict]) -> list[str]:
    """The swept keys of table rows: the columns between ``id`` and the status and version."""
    keys = list(rows[0]) if rows else []
    start = keys.index("id") + 1 if "id" in keys else 0
    params = []
    for k in keys[start:]:
        if k in STATUS_COLUMNS or k in VERSION_COLUMNS:
            break
        params.append(k)
    return params


def table_frame(table):
    """A sweep's table as a pandas DataFrame, one row per case in case order.

    Parameters
    ----------
    table : list of dict, SweepRun, str or Path
        The rows (:attr:`SweepRun.rows`, :func:`read_table`, :func:`load_output`), what
        :func:`run_sweep` returned, an output folder, or its table.csv.

    Returns
    -------
    pandas.DataFrame
        The columns of table.csv, named with their units (``lens.E_MPa``, ``p0_MPa``,
        ``status``...), the values in the model's units (cm, MPa).

    Raises
    ------
    ImportError
        pandas is not installed (the extra ``eyelens[frames]``).

    Examples
    --------
    >>> rows = [{"index": i, "id": f"c{i}", "lens.E": E, "status": "ok", "p0": E / 4000}
    ...         for i, E in enumerate([0.1, 0.2])]
    >>> df = table_frame(rows)
    >>> list(df.columns)
    ['index', 'id', 'lens.E_MPa', 'status', 'error_type', 'error', 'time_s', 'eyelens', 'solver_revision', 'p0_MPa']
    >>> df["p0_MPa"].tolist()
    [2.5e-05, 5e-05]
    """
    pd = frames.require("pandas")
    rows = _rows(table)
    cols = table_columns(rows, table_params(rows))
    return pd.DataFrame([[r.get(c) for c in cols] for r in rows], columns=[column_name(c) for c in cols])


def table_dataset(table):
    """A grid sweep's table as an xarray Dataset whose dimensions are the swept keys.

    Parameters
    ----------
    table : list of dict, SweepRun, str or Path
        As for :func:`table_frame`.

    Returns
    -------
    xarray.Dataset
        One dimension per swept key, named as the table's column (``lens.E_MPa``), its
        coordinates the swept values, sorted; the other columns as variables, each with its model unit
        in ``attrs["units"]``.

    Raises
    ------
    ParameterError
        The cases are not one per point of the grid of the swept keys (zipped keys, or cases
        missing): :func:`table_frame` takes any table.
    ImportError
        pandas or xarray is not installed (the extra ``eyelens[frames]``).

    Examples
    --------
    >>> rows = [{"index": i, "id": f"c{i}", "lens.E": E, "lens.shape": shape, "status": "ok", "p0": E / 4000}
    ...         for i, (E, shape) in enumerate([(0.1, "flat"), (0.1, "steep"), (0.2, "flat"), (0.2, "steep")])]
    >>> ds = table_dataset(rows)
    >>> dict(ds.sizes), ds["p0_MPa"].attrs["units"]
    ({'lens.E_MPa': 2, 'lens.shape': 2}, 'MPa')
    """
    frames.require("xarray")
    rows = _rows(table)
    params = table_params(rows)
    values = [{r.get(k) for r in rows} for k in params]
    points = {tuple(r.get(k) for k in params) for r in rows}
    if not params or len(points) != len(rows) or math.prod(map(len, values)) != len(rows):
        raise ParameterError(
            f"table_dataset: the {len(rows)} cases are not a full grid of {', '.join(params) or 'swept keys'} "
            f"({math.prod(map(len, values))} points): zipped keys or missing cases; use table_frame")
    dims = [column_name(k) for k in params]
    ds = table_frame(rows).set_index(dims).to_xarray()
    for name in ds.variables:
        unit = column_unit(units.name_of(name, column_unit))
        if unit and unit != "-":
            ds[name].attrs["units"] = unit
    return ds


def _rows(table) -> list[dict]:
    if isinstance(table, (str, os.PathLike)):
        p = Path(table)
        return read_table(p / TABLE_CSV if p.is_dir() else p)
    return list(getattr(table, "rows", table))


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
