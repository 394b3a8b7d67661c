"""The output folder of a sweep: its case list, the case folders and their rows, the table.

``sweep.json`` holds the case list; ``cases/<id>/`` one committed folder per finished case (the
result folder plus ``row.json``, its table row); ``table.csv`` (and ``table.parquet``) is
regenerated from the rows. See docs/sweeps.md.
"""
from __future__ import annotations

import csv
import fcntl
import io
import json
import os
import threading
import time
from pathlib import Path
from typing import Iterable, Sequence

from . import folders
from .errors import ParameterError
from .files import json_default
from .scene import _flatten

STATUSES = ("ok", "not_converged", "failed")
TEXT_COLUMNS = ("id", "status", "error_type", "error", "stop_reason")  # never parsed as numbers
LEAD_COLUMNS = ("index", "id")
STATUS_COLUMNS = ("status", "error_type", "error", "time_s")
# Headline numbers first in the table, in this order; the others follow alphabetically.
HEADLINE = ("converged", "iterations", "stop_reason", "Sigma", "p0", "p_min", "r_p_min", "p_max",
            "p_edge", "R_lens_edge", "un_max_inward_center", "un_max_outward_limbus",
            "un_max_inward_edge", "un_abs_max", "u_max", "S_abs_max", "S_eff_max")


def flatten_summary(summary: dict) -> dict:
    """summary.json as one flat row: nested dicts (``stages_s``) become ``stages_s.<name>``."""
    out = {}
    for k, v in summary.items():
        if k == "scene":
            continue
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
        (stage / "row.json").write_text(json.dumps(row, indent=1, default=json_default) + "\n")


def _write_atomic(path: Path, text: str):
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{threading.get_ident()}.tmp")
    with open(tmp, "w") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


# -- the output folder --------------------------------------------------------------------------
class SweepFolder:
    """The output folder of a sweep: lock, case list, finished rows, the table."""

    def __init__(self, out):
        self.out = Path(out)
        self.cases_dir = self.out / "cases"
        self._lock_file = None

    def lock(self):
        """One sweep at a time per folder: a second run would compute the same cases twice."""
        self.out.mkdir(parents=True, exist_ok=True)
        f = open(self.out / ".lock", "w")
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            f.close()
            raise ParameterError(f"--out {str(self.out)!r}: another sweep is running in this folder") from None
        self._lock_file = f
        folders.remove_stale_stages(self.cases_dir)  # left by a killed run: never committed

    def unlock(self):
        if self._lock_file:
            self._lock_file.close()
            self._lock_file = None

    def write_sweep(self, sweep):
        _write_atomic(self.out / "sweep.json", json.dumps(sweep.to_json(), indent=1) + "\n")

    def read_sweep(self) -> dict:
        p = self.out / "sweep.json"
        if not p.exists():
            raise ParameterError(f"{str(self.out)!r} is not a sweep output folder (no sweep.json)")
        return json.loads(p.read_text())

    def row(self, cid: str) -> dict | None:
        p = self.cases_dir / cid / "row.json"
        try:
            return json.loads(p.read_text())
        except (FileNotFoundError, json.JSONDecodeError):
            return None

    def rows(self, ids: Iterable[str]) -> dict[str, dict]:
        return {cid: r for cid in ids if (r := self.row(cid)) is not None}

    def write_table(self, rows: list[dict], params: Sequence[str], parquet: bool = False) -> Path:
        """table.csv (and table.parquet) from rows, written atomically, rows in case order."""
        rows = sorted(rows, key=lambda r: r["index"])
        cols = table_columns(rows, params)
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=cols, extrasaction="ignore", lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow({k: _csv_value(r.get(k)) for k in cols})
        path = self.out / "table.csv"
        _write_atomic(path, buf.getvalue())
        if parquet:
            _write_parquet(self.out / "table.parquet", rows, cols)
        return path


def table_columns(rows: list[dict], params: Sequence[str]) -> list[str]:
    lead = list(LEAD_COLUMNS) + list(params) + list(STATUS_COLUMNS)
    seen = {k for r in rows for k in r} - set(lead)
    head = [k for k in HEADLINE if k in seen]
    return lead + head + sorted(seen - set(head))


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
    tmp = path.with_name(f".{path.name}.tmp")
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
