"""The output folder of a sweep: whose it is, its lock, its definition, its verified case folders.

``sweep.json`` holds the sweep's definition (swept keys, the case list) and what wrote it;
``cases/<id>/`` one committed folder (:mod:`eyelens.folders`, with a manifest) per finished case:
the result folder plus ``row.json``, its row; ``table.csv`` (and ``table.parquet``) is rebuilt
from the current definition and the rows of the case folders that verify (:mod:`.table`).

What is on disk is checked, not trusted: a case counts as done only when its folder's manifest
verifies and its ``row.json`` is a row of that case at that place in the sweep; the folder
belongs to a sweep only when its ``sweep.json`` says so. See docs/sweeps.md.
"""
from __future__ import annotations

import fcntl
import json
import os
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

from .. import folders
from ..errors import ParameterError
from ..files import json_default
from ..provenance import numbers_version
from .atomic import remove_stale_temps, write_atomic
from .rows import ROW, plain, position_problem, row_problem, write_row
from .table import TABLE_CSV, TABLE_PARQUET, write_table

SWEEP_JSON, LOCK = "sweep.json", ".lock"
SWEEP_FORMAT, SWEEP_FORMAT_VERSION = "eyelens-sweep", 1
LOCK_TEXT = "eyelens sweep lock\n"


@dataclass
class Scan:
    """What :meth:`SweepFolder.scan` found for the cases of a sweep."""

    rows: dict = field(default_factory=dict)  # case id -> row, of every complete case folder
    damaged: dict = field(default_factory=dict)  # case id -> what is wrong with its folder
    other_versions: dict = field(default_factory=dict)  # case id -> the version of its row, if not this one
    moved: int = 0  # rows placed again at the case's new index (reposition)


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
            # Once more at the end, still locked: a worker that died during the run (or a killed
            # run's worker that outlived the first scan) left its staging folder behind.
            folders.remove_stale_stages(self.cases_dir)
            self._lock_file.close()
            self._lock_file = None

    def remove_stale_temps(self):
        """The temporary files of table.csv, table.parquet and sweep.json left by processes that are gone."""
        remove_stale_temps(self.out, (TABLE_CSV, TABLE_PARQUET, SWEEP_JSON))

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
        write_atomic(self.out / SWEEP_JSON, json.dumps(doc, indent=1, default=json_default) + "\n")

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
        with folders.staged(d, "case", owned=True, what="sweep case", clean=False) as stage:
            for name in folders.read_manifest(d)["files"]:
                if name != ROW:
                    _link_or_copy(d / name, stage / name)
            write_row(stage, new)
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
        """The folder's table (:func:`.table.write_table`); returns the table's rows."""
        return write_table(self.out, params, cases, rows, parquet)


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
