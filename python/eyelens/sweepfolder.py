"""The output folder of a sweep: its case list, the case folders and their rows, the table.

``sweep.json`` holds the sweep's definition (swept keys, the case list) and what wrote it;
``cases/<id>/`` one committed folder (:mod:`eyelens.folders`, with a manifest) per finished case:
the result folder plus ``row.json``, its row; ``table.csv`` (and ``table.parquet``) is rebuilt
from the current definition and the rows of the case folders that verify.

What is on disk is checked, not trusted: a case counts as done only when its folder's manifest
verifies and its ``row.json`` is a row of that case at that place in the sweep; the folder
belongs to a sweep only when its ``sweep.json`` says so. See docs/sweeps.md.
"""
from __future__ import annotations

import csv
import fcntl
import io
import json
import os
import re
import shutil
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

from . import folders
from .errors import ParameterError
from .files import json_default
from .provenance import numbers_version
from .scene import _flatten

STATUSES = ("ok", "not_converged", "failed")
LEAD_COLUMNS = ("index", "id")
STATUS_COLUMNS = ("status", "error_type", "error", "time_s")
VERSION_COLUMNS = ("eyelens", "solver_revision")  # the keys of provenance.numbers_version()
TEXT_COLUMNS = ("id", "status", "error_type", "error", "stop_reason", "eyelens",
                "provenance.git_commit")  # never parsed as numbers
# Headline numbers first in the table, in this order; the others follow alphabetically.
HEADLINE = ("converged", "iterations", "stop_reason", "Sigma", "p0", "p_min", "r_p_min", "p_max",
            "p_edge", "R_lens_edge", "un_max_inward_center", "un_max_outward_limbus",
            "un_max_inward_edge", "un_abs_max", "u_max", "S_abs_max", "S_eff_max")
# A summary's provenance has ~15 entries (library versions, machine, time). The table keeps the
# git commit, which tells two builds of one version apart; the version and solver revision are
# columns of every row (VERSION_COLUMNS); the rest stays in each case's summary.json.
TABLE_PROVENANCE = ("git_commit",)

SWEEP_JSON, ROW, LOCK = "sweep.json", "row.json", ".lock"
SWEEP_FORMAT, SWEEP_FORMAT_VERSION = "eyelens-sweep", 1
LOCK_TEXT = "eyelens sweep lock\n"
ROW_KEYS = ("index", "id", "params", "version", "status")  # a row has at least these
_PLACE = ("index", "id", "params", "version")  # where and by what: the rest is the case's outcome
_TEMP_RE = re.compile(r"^\.(?:table\.csv|table\.parquet|sweep\.json)\.(?P<pid>\d+)\.\d+\.tmp$")


# -- rows ---------------------------------------------------------------------------------------
def new_row(task: dict) -> dict:
    """The start of a case's row: where the case sits in the sweep, and what computes it."""
    return {"index": task["index"], "id": task["id"], "params": plain(task["params"]),
            "version": numbers_version()}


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


def table_row(case, row: dict) -> dict:
    """A case's table row: index and params from the sweep's definition, the rest from its row."""
    version = {k: row["version"].get(k) for k in VERSION_COLUMNS}
    return {"index": case.index, "id": case.id, **case.params, **version,
            **{k: v for k, v in row.items() if k not in _PLACE}}


def table_columns(rows: list[dict], params: Sequence[str]) -> list[str]:
    lead = list(LEAD_COLUMNS) + list(params) + list(STATUS_COLUMNS) + list(VERSION_COLUMNS)
    seen = {k for r in rows for k in r} - set(lead)
    head = [k for k in HEADLINE if k in seen]
    return lead + head + sorted(seen - set(head))


def plain(x):
    """``x`` as it reads back from JSON (tuples become lists, numpy scalars numbers)."""
    return json.loads(json.dumps(x, default=json_default))


def _scalar(v) -> bool:
    return v is None or isinstance(v, (bool, int, float, str))


def _short(v) -> str:
    text = json.dumps(v, default=str)
    return text if len(text) <= 40 else text[:37] + "..."


# -- case folders -----------------------------------------------------------------------------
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
        _write_row(stage, row)


def _write_row(folder: Path, row: dict):
    (folder / ROW).write_text(json.dumps(row, indent=1, default=json_default) + "\n")


@dataclass
class Scan:
    """What :meth:`SweepFolder.scan` found for the cases of a sweep."""

    rows: dict = field(default_factory=dict)  # case id -> row, of every complete case folder
    damaged: dict = field(default_factory=dict)  # case id -> what is wrong with its folder
    other_versions: dict = field(default_factory=dict)  # case id -> the version of its row, if not this one
    moved: int = 0  # rows placed again at the case's new index (reposition)


# -- the output folder --------------------------------------------------------------------------
class SweepFolder:
    """The output folder of a sweep: lock, definition, case folders, the table."""

    def __init__(self, out):
        self.out = Path(out)
        self.cases_dir = self.out / "cases"
        self._lock_file = None

    # -- whose folder -----------------------------------------------------------------------
    def check(self):
        """Refuse (ParameterError) an ``--out`` that is not a new folder, an empty one or a
        sweep's output folder; nothing is created or changed."""
        path = folders.check_target(self.out, what="--out", owned=True)  # '.', a file, a dangling link
        if not path.is_dir():
            return
        if os.path.lexists(path / SWEEP_JSON):
            self.read_sweep()
            return
        names = os.listdir(path)
        if names and not (names == [LOCK] and _is_our_lock(path / LOCK)):
            raise ParameterError(f"--out {str(self.out)!r} is a folder that is not a sweep output (no {SWEEP_JSON}) "
                                 "and not empty: refused, nothing in it was touched; name a new or empty folder")

    def lock(self):
        """Check the folder, then take it: one sweep at a time (a second would compute the same
        cases twice). Removes what killed runs left: staging folders and temporary files."""
        self.check()
        try:
            self.out.mkdir(parents=True, exist_ok=True)
            f = open(self.out / LOCK, "a")
        except OSError as e:
            raise ParameterError(f"--out {str(self.out)!r}: cannot create it or its lock file {LOCK}: "
                                 f"{e.strerror or e}") from None
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            f.close()
            raise ParameterError(f"--out {str(self.out)!r}: another sweep is running in this folder") from None
        if os.fstat(f.fileno()).st_size == 0:
            f.write(LOCK_TEXT)
            f.flush()
        self._lock_file = f
        folders.remove_stale_stages(self.cases_dir)  # never committed
        self.remove_stale_temps()

    def unlock(self):
        if self._lock_file:
            self._lock_file.close()
            self._lock_file = None

    def remove_stale_temps(self):
        """The temporary files of table.csv, table.parquet and sweep.json left by processes that are gone."""
        for e in os.scandir(self.out):
            m = _TEMP_RE.match(e.name)
            if m and e.is_file(follow_symlinks=False) and not folders._alive(int(m["pid"])):
                Path(e.path).unlink(missing_ok=True)

    # -- the definition ---------------------------------------------------------------------
    def has_sweep(self) -> bool:
        return os.path.lexists(self.out / SWEEP_JSON)

    def read_sweep(self) -> dict:
        """sweep.json, checked; a ParameterError if there is none or it is not eyelens's."""
        p = self.out / SWEEP_JSON
        try:
            d = json.loads(p.read_text())
        except FileNotFoundError:
            raise ParameterError(f"{str(self.out)!r} is not a sweep output folder (no {SWEEP_JSON})") from None
        except (OSError, ValueError) as e:
            raise ParameterError(f"{str(p)!r} cannot be read as a sweep description: {e}") from None
        problem = _sweep_json_problem(d)
        if problem:
            raise ParameterError(f"{str(p)!r} is not a sweep description of eyelens ({problem}): refused, "
                                 "nothing in the folder was touched")
        return d

    def write_sweep(self, sweep):
        doc = {"format": SWEEP_FORMAT, "format_version": SWEEP_FORMAT_VERSION, "version": numbers_version(),
               **sweep.to_json()}
        _write_atomic(self.out / SWEEP_JSON, json.dumps(doc, indent=1, default=json_default) + "\n")

    # -- the cases --------------------------------------------------------------------------
    def read_case(self, case) -> tuple[dict | None, str | None]:
        """(row, None) if the case's folder is complete and holds a row of this case (wherever
        it sits in the sweep); (None, what is wrong) if it is damaged; (None, None) if absent."""
        d = self.cases_dir / case.id
        if not os.path.lexists(d):
            return None, None
        problem = folders.verify(d)
        if problem is not None:
            return None, problem
        files = folders.read_manifest(d)["files"]
        try:
            row = json.loads((d / ROW).read_text()) if ROW in files else None
        except (OSError, ValueError):
            row = None
        problem = "row.json is missing or not JSON" if row is None else row_problem(row, case)
        if problem is None and row["status"] != "failed" and "summary.json" not in files:
            problem = f"its status is {row['status']} but it holds no result"
        return (None, f"{str(d)!r}: {problem}") if problem else (row, None)

    def scan(self, cases, reposition: bool = False, tick=None) -> Scan:
        """Read every case's folder. A complete folder whose row sits elsewhere in the sweep is
        damaged, unless ``reposition`` (--extend): then it is committed again at its new place.
        ``tick()`` is called after each case."""
        found, current = Scan(), numbers_version()
        for c in cases:
            if tick is not None:
                tick()
            row, problem = self.read_case(c)
            if row is not None and position_problem(row, c):
                if reposition:
                    row, found.moved = self.reposition(c, row), found.moved + 1
                else:
                    row, problem = None, f"{str(self.cases_dir / c.id)!r}: {position_problem(row, c)}"
            if problem:
                found.damaged[c.id] = problem
            elif row is not None:
                found.rows[c.id] = row
                if row["version"] != current:
                    found.other_versions[c.id] = row["version"]
        return found

    def reposition(self, case, row: dict) -> dict:
        """Commit the case's folder again with its row at the case's index and params; the
        other files are hard links to the verified ones (copies where the system cannot link)."""
        d = self.cases_dir / case.id
        new = {**row, "index": case.index, "params": plain(case.params)}
        with folders.staged(d, "case", owned=True, what="sweep case") as stage:
            for name in folders.read_manifest(d)["files"]:
                if name != ROW:
                    _link_or_copy(d / name, stage / name)
            _write_row(stage, new)
        return new

    def remove_cases(self) -> int:
        """Remove the case folders eyelens wrote (--restart): only the files their manifests
        list, the manifest last; anything else in them, and anything else in cases/, stays."""
        n = 0
        for e in sorted(os.scandir(self.cases_dir), key=lambda e: e.name) if self.cases_dir.is_dir() else []:
            m = folders.read_manifest(e.path) if e.is_dir(follow_symlinks=False) else None
            if m is not None and m.get("kind") == "case":
                _remove_listed(Path(e.path), m["files"])
                n += 1
        return n

    # -- the table --------------------------------------------------------------------------
    def write_table(self, params: Sequence[str], cases, rows: dict, parquet: bool = False) -> list[dict]:
        """table.csv (and table.parquet) of the cases with a row, in case order, written
        atomically; index and params from ``cases`` (the definition). Returns the table's rows."""
        table = [table_row(c, rows[c.id]) for c in cases if c.id in rows]
        cols = table_columns(table, params)
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=cols, extrasaction="ignore", lineterminator="\n")
        w.writeheader()
        for r in table:
            w.writerow({k: _csv_value(r.get(k)) for k in cols})
        _write_atomic(self.out / "table.csv", buf.getvalue())
        if parquet:
            _write_parquet(self.out / "table.parquet", table, cols)
        return table


def definition_difference(stored: dict, sweep) -> str | None:
    """None if ``stored`` (a sweep.json) defines the same cases, in the same order, with the same
    swept keys as ``sweep``; else what differs, in words."""
    if stored["params"] != list(sweep.params):
        return f"swept keys {stored['params']} there, {list(sweep.params)} here"
    old = [c["id"] for c in stored["cases"]]
    new = [c.id for c in sweep.cases]
    if old == new:
        if [c["params"] for c in stored["cases"]] == [plain(c.params) for c in sweep.cases]:
            return None
        return "the same scenes under other values of the swept keys"
    if sorted(old) == sorted(new):
        i = next(i for i, (a, b) in enumerate(zip(old, new)) if a != b)
        return f"the same {len(new)} cases in another order (from index {i})"
    common = len(set(old) & set(new))
    return f"{len(old)} cases there, {len(new)} here, {common} of them the same scene"


def _sweep_json_problem(d) -> str | None:
    if not isinstance(d, dict):
        return "not a JSON object"
    if d.get("format", SWEEP_FORMAT) != SWEEP_FORMAT:  # no format: written by eyelens before 2026-12
        return f"format {d.get('format')!r}"
    if d.get("format_version", SWEEP_FORMAT_VERSION) != SWEEP_FORMAT_VERSION:
        return f"format version {d.get('format_version')!r}, this eyelens reads {SWEEP_FORMAT_VERSION}"
    cases, params = d.get("cases"), d.get("params")
    if not isinstance(params, list) or not all(isinstance(p, str) for p in params):
        return "no list of swept keys"
    if not isinstance(cases, list) or not all(
            isinstance(c, dict) and c.get("index") == i and isinstance(c.get("id"), str)
            and isinstance(c.get("params"), dict) for i, c in enumerate(cases)):
        return "no list of cases"
    return None


def _is_our_lock(p: Path) -> bool:
    try:
        return p.is_file() and not p.is_symlink() and p.read_text() in ("", LOCK_TEXT)
    except (OSError, UnicodeDecodeError):
        return False


def _link_or_copy(src: Path, dst: Path):
    dst.parent.mkdir(parents=True, exist_ok=True)
    try:
        os.link(src, dst)
    except OSError:
        shutil.copy2(src, dst)


def _remove_listed(folder: Path, files: dict):
    for name in files:
        (folder / name).unlink(missing_ok=True)
    (folder / folders.MANIFEST).unlink(missing_ok=True)
    for d in sorted({(folder / name).parent for name in files} | {folder}, key=lambda p: len(p.parts), reverse=True):
        try:
            d.rmdir()
        except OSError:  # something eyelens did not list is in it: it stays
            pass


def _temp_path(path: Path) -> Path:
    """The temporary file beside ``path`` (the pid tells the next locker whether it is stale)."""
    return path.with_name(f".{path.name}.{os.getpid()}.{threading.get_ident()}.tmp")


def _write_atomic(path: Path, text: str):
    tmp = _temp_path(path)
    with open(tmp, "w") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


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
    tmp = _temp_path(path)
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
