"""Parameter sweeps: many scenes, run in parallel, resumable, one table row per case.

A sweep file (TOML) names a base scene and the scene keys to vary::

    description = "E_lens on the average eye"
    base = "../baseline.toml"          # a scene file relative to this file, or an inline [base] table
    outputs = ["S_eff_max", "p_min"]   # optional: headline outputs for --plot

    [grid]                             # Cartesian product of every list
    "lens.E" = {logspace = [0.1, 10, 9]}
    "eye.shape" = ["average", "flat_cornea"]

    [zip]                              # equal-length lists, varied together
    "lens.K" = [0.84, 0.87, 0.90]
    "lens.z_lens" = [-0.3857, -0.3630, -0.3405]

``[[zip]]`` (an array of tables) gives several zipped groups, crossed with each other and
with the grid. Ranges: ``{linspace = [a, b, n]}`` (n evenly spaced values from a to b) and
``{logspace = [a, b, n]}`` (n values from a to b evenly spaced in log: the endpoints are the
values themselves, not exponents as in numpy.logspace).

Each case gets a stable id, a hash of its resolved scene, so a rerun recognises finished
cases. The output folder holds ``sweep.json`` (the definition), one folder ``cases/<id>/`` per
finished case (the result folder of :meth:`Result.save` plus ``row.json``; a failed case has
``row.json`` and ``traceback.txt`` only) and ``table.csv`` (``table.parquet`` too when pyarrow
is importable). A case folder appears in one atomic commit, so a killed sweep never leaves a
half-written case. On a rerun every case folder is verified (:mod:`eyelens.sweepfolder`): a
damaged one, or one computed by another eyelens version or solver revision, is computed again;
a folder of another sweep definition is refused unless asked to extend or restart it.
"""
from __future__ import annotations

import hashlib
import itertools
import json
import math
import multiprocessing
import os
import signal
import sys
import threading
import time
import traceback
from collections import deque
from contextlib import contextmanager
from concurrent.futures import FIRST_COMPLETED, BrokenExecutor, Executor, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

from .errors import EyelensError, ParameterError
from .files import read_toml
from .provenance import numbers_version
from .scene import KEYS_BY_NAME, Scene, _flatten
from .sweepfolder import (HEADLINE, LEAD_COLUMNS, STATUS_COLUMNS, STATUSES, TEXT_COLUMNS,  # noqa: F401
                          Scan, SweepFolder, commit_case, definition_difference, flatten_summary, new_row,
                          read_table, table_columns)

RANGE_KINDS = ("linspace", "logspace")
TOP_LEVEL = ("description", "base", "grid", "zip", "outputs", "max_cases")

# -- cases -------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Case:
    """One scene of a sweep.

    Attributes
    ----------
    index : position in the sweep (the table's row order).
    id : 12 hex digits of the SHA-256 of the resolved scene (see :func:`case_id`).
    params : the swept keys and their values for this case (labels only; the scene is the truth).
    scene : the resolved scene as a nested dict (what the case runs).
    """

    index: int
    id: str
    params: dict
    scene: dict

    def to_json(self) -> dict:
        return {"index": self.index, "id": self.id, "params": self.params}


def case_id(scene_dict: dict) -> str:
    """Stable id of a resolved scene: equal scenes get equal ids, in any process, on any run."""
    text = json.dumps(scene_dict, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def cache_key(scene_dict: dict) -> str:
    """What the solver's in-process mesh and factorization caches depend on.

    Cases with equal keys reuse one factorization in a worker; the rigid eye has none. A
    homogeneous eye's modulus only scales the factorized unit-modulus matrix, so it is left out.
    """
    flat = _flatten(scene_dict)
    if flat.get("eye.model") == "rigid":
        return "rigid"
    hetero = flat.get("eye.E") == "heterogeneous"
    keep = {k: v for k, v in flat.items() if k.startswith(("eye.", "mesh.", "accuracy"))
            and (hetero or (k != "eye.E" and not k.startswith("eye.heterogeneous.")))}
    return json.dumps(keep, sort_keys=True)


@dataclass
class Sweep:
    """A validated sweep: the base scene, the swept keys and the cases (see the module doc)."""

    base: Scene
    params: list[str]
    cases: list[Case]
    description: str = ""
    outputs: list[str] = field(default_factory=list)
    source: str = ""

    @staticmethod
    def build(base: Scene | dict | None = None, grid: dict | None = None,
              zips: Sequence[dict] | dict | None = None, description: str = "",
              outputs: Sequence[str] = (), source: str = "",
              max_cases: int | tuple[int, str] | None = None) -> "Sweep":
        """Cases from a base scene, a grid ``{key: values}`` and zipped groups ``[{key: values}]``.

        The number of cases is checked against ``max_cases`` (None: see :func:`case_limit`; or a
        ``(limit, where)`` pair from it) before any value list or case is built."""
        base = base if isinstance(base, Scene) else Scene(base or {})
        if isinstance(zips, dict):
            zips = [zips]
        grid = _axes("grid", grid or {})
        groups = [_zip_axes(f"zip[{i}]" if len(zips) > 1 else "zip", z) for i, z in enumerate(zips or [])]
        params = list(grid) + [k for g in groups for k in g]
        dup = sorted({k for k in params if params.count(k) > 1})
        if dup:
            raise ParameterError(f"sweep: key {dup[0]!r} is swept twice (in [grid] and [zip], or in two zip groups)")
        limit = max_cases if isinstance(max_cases, tuple) else case_limit(("--max-cases", max_cases))
        _check_count(grid, groups, limit)
        factors = [[{k: v} for v in _values(*spec)] for k, spec in grid.items()] + [_zip_rows(g) for g in groups]
        cases, seen = [], {}
        for i, combo in enumerate(itertools.product(*factors) if factors else [()]):
            params_i = {k: v for part in combo for k, v in part.items()}
            scene = _case_scene(base, params_i)
            d = scene.to_dict()
            cid = case_id(d)
            if cid in seen:
                raise ParameterError(
                    f"sweep: cases {seen[cid]} and {params_i} are the same scene (id {cid}); "
                    "remove the duplicate value")
            seen[cid] = params_i
            cases.append(Case(i, cid, params_i, d))
        for name in outputs:
            if not isinstance(name, str):
                raise ParameterError(f"sweep outputs: {name!r} is not a name of a summary number")
        return Sweep(base, params, cases, description, list(outputs), source)

    def to_json(self) -> dict:
        return {"description": self.description, "source": self.source, "params": self.params,
                "outputs": self.outputs, "base": self.base.to_dict(resolved=False),
                "cases": [c.to_json() for c in self.cases]}


def load_sweep(path, overrides: dict | None = None, max_cases: int | None = None) -> Sweep:
    """Read and validate a sweep file; ``overrides`` (dotted keys) are applied to the base scene;
    ``max_cases`` (``--max-cases``) overrides the file's ``max_cases`` (see :func:`case_limit`)."""
    p = Path(path)
    data = read_toml(p, "sweep file")
    return sweep_from_dict(data, base_dir=p.parent, overrides=overrides, source=str(p), max_cases=max_cases)


def sweep_from_dict(data: dict, base_dir=".", overrides: dict | None = None, source: str = "",
                    max_cases: int | None = None) -> Sweep:
    unknown = sorted(set(data) - set(TOP_LEVEL))
    if unknown:
        raise ParameterError(f"sweep file: unknown entry {unknown[0]!r}; allowed: {', '.join(TOP_LEVEL)}")
    limit = case_limit(("--max-cases", max_cases), ("sweep max_cases", data.get("max_cases")))
    base = data.get("base", {})
    if isinstance(base, str):
        base_path = Path(base_dir) / base
        base_scene = Scene.from_toml(base_path)
    elif isinstance(base, dict):
        base_scene = Scene(base)
    else:
        raise ParameterError(f"sweep base = {base!r}: expected a scene file path or a [base] table")
    if overrides:
        base_scene = base_scene.replace(**overrides)
    if "grid" not in data and "zip" not in data:
        raise ParameterError("sweep file: nothing to vary; add a [grid] or [zip] table")
    for name in ("grid", "zip"):
        v = data.get(name)
        if v is not None and not isinstance(v, (dict, list)):
            raise ParameterError(f"sweep {name} = {v!r}: expected a table")
    outputs = data.get("outputs", [])
    if not isinstance(outputs, list):
        raise ParameterError(f"sweep outputs = {outputs!r}: expected a list of summary names")
    desc = data.get("description", "")
    return Sweep.build(base_scene, data.get("grid"), data.get("zip"), str(desc), outputs, source, max_cases=limit)


# -- how many cases ---------------------------------------------------------------------------
# A case costs about 0.4 ms and 5 kB to build (its resolved scene; measured: 20,000 lens.E values
# on the reference 2-core machine) before anything runs, and its rows (row.json read back, table
# row) about 8 kB more once run. 100,000 cases are then about 40 s to build and 1.3 GB, and an hour
# of computing at the best measured rate (28 cases/s, docs/sweeps.md); a million died of a
# MemoryError at 5.6 GB. Far more sweeps above this are typos ({linspace = [0.1, 1, 1000000000]})
# than plans, so more must be asked for.
DEFAULT_MAX_CASES = 100_000
MAX_CASES_ENV = "EYELENS_MAX_CASES"


def case_limit(*given: tuple[str, object]) -> tuple[int, str]:
    """(the largest number of cases allowed, where that limit comes from): the first of ``given``
    ((where, value) pairs; None = not given) that is set, else $EYELENS_MAX_CASES, else
    :data:`DEFAULT_MAX_CASES`."""
    for where, v in given:
        if v is not None:
            return _positive_int(where, v), where
    env = os.environ.get(MAX_CASES_ENV, "").strip()
    if env:
        try:
            return _positive_int(MAX_CASES_ENV, int(env)), MAX_CASES_ENV
        except ValueError:
            raise ParameterError(f"{MAX_CASES_ENV} = {env!r}: expected a whole number >= 1") from None
    return DEFAULT_MAX_CASES, "the default"


def check_case_count(n: int, limit: tuple[int, str], what: str, detail: str = ""):
    """Refuse ``n`` cases above ``limit`` (from :func:`case_limit`), naming both."""
    top, source = limit
    if n > top:
        raise ParameterError(
            f"{what}: {n:,} cases{f' ({detail})' if detail else ''} exceed the limit of {top:,} ({source}); "
            f"to run them, raise it: max_cases = N in the file, --max-cases N or {MAX_CASES_ENV}=N")


def _positive_int(where: str, v):
    if v is None:
        return None
    if isinstance(v, bool) or not isinstance(v, int) or v < 1:
        raise ParameterError(f"{where} = {v!r}: expected a whole number >= 1")
    return v


def _check_count(grid: dict, groups: list[dict], limit: tuple[int, str]):
    """The number of cases from the axis lengths alone (nothing is built yet)."""
    factors = [(k, spec[2]) for k, spec in grid.items()]
    factors += [(f"zip({', '.join(g)})", next(iter(g.values()))[2]) for g in groups]
    n = math.prod(f for _, f in factors)
    check_case_count(n, limit, "sweep", " x ".join(f"{k}: {f:,}" for k, f in factors))


def _is_range(v) -> bool:
    return isinstance(v, dict) and len(v) >= 1 and set(v) <= set(RANGE_KINDS)


def _leaves(section: str, table: dict) -> dict:
    """Flatten nested TOML tables (``[grid.lens] E = [...]``) but keep range tables whole."""
    out = {}
    for k, v in table.items():
        name = k if not section else f"{section}.{k}"
        if isinstance(v, dict) and not _is_range(v) and name not in KEYS_BY_NAME:
            out.update(_leaves(name, v))
        else:
            out[name] = v
    return out


def _axes(section: str, table: dict) -> dict[str, tuple]:
    """``{key: (where, spec, length)}``: keys and specs checked, value lists not built."""
    if not isinstance(table, dict):
        raise ParameterError(f"sweep [{section}]: expected a table of scene keys")
    axes = {}
    for key, v in _leaves("", table).items():
        where = f"{section}.{key}"
        if key not in KEYS_BY_NAME:
            raise ParameterError(f"sweep {where}: unknown scene key {key!r}; see docs/scene.md for the keys")
        axes[key] = (where, v, _length(where, v))
    return axes


def _zip_axes(section: str, table: dict) -> dict[str, tuple]:
    axes = _axes(section, table)
    if not axes:
        raise ParameterError(f"sweep [{section}]: empty; give at least one key")
    lengths = {k: spec[2] for k, spec in axes.items()}
    if len(set(lengths.values())) > 1:
        desc = ", ".join(f"{k} has {n}" for k, n in lengths.items())
        raise ParameterError(f"sweep [{section}]: zipped lists must have equal lengths ({desc})")
    return axes


def _zip_rows(axes: dict[str, tuple]) -> list[dict]:
    values = {k: _values(*spec) for k, spec in axes.items()}
    n = next(iter(axes.values()))[2]
    return [{k: values[k][i] for k in values} for i in range(n)]


def _length(where: str, v) -> int:
    """How many values ``v`` (a list or a range) gives, without building them."""
    if _is_range(v):
        if len(v) != 1:
            raise ParameterError(f"sweep {where}: give one of {RANGE_KINDS}, not several")
        kind, spec = next(iter(v.items()))
        return _range_spec(f"{where}.{kind}", kind, spec)[2]
    if isinstance(v, dict):
        raise ParameterError(f"sweep {where} = {v!r}: expected a list or {{linspace|logspace = [a, b, n]}}")
    if not isinstance(v, list):
        raise ParameterError(f"sweep {where} = {v!r}: expected a list of values or a range")
    if not v:
        raise ParameterError(f"sweep {where}: empty list; give at least one value")
    return len(v)


def _values(where: str, v, n: int) -> list:
    """The values of an axis already checked by :func:`_length` (``n`` of them)."""
    if _is_range(v):
        kind, spec = next(iter(v.items()))
        return _range(kind, *_range_spec(f"{where}.{kind}", kind, spec))
    return list(v)


def _range_spec(where: str, kind: str, spec) -> tuple[float, float, int]:
    if not isinstance(spec, list) or len(spec) != 3:
        raise ParameterError(f"sweep {where} = {spec!r}: expected [a, b, n]")
    a, b, n = spec
    for name, x in (("a", a), ("b", b)):
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
            raise ParameterError(f"sweep {where}: {name} = {x!r} must be a finite number")
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ParameterError(f"sweep {where}: n = {n!r} must be an integer >= 1")
    if kind == "logspace" and (a <= 0 or b <= 0):
        raise ParameterError(f"sweep {where}: a = {a}, b = {b} must be > 0 (the endpoints, not exponents)")
    return a, b, n


def _range(kind: str, a: float, b: float, n: int) -> list[float]:
    if n == 1:
        return [float(a)]
    t = [i / (n - 1) for i in range(n)]
    if kind == "linspace":
        vals = [a + (b - a) * s for s in t]
    else:
        vals = [math.exp(math.log(a) + (math.log(b) - math.log(a)) * s) for s in t]
    vals[0], vals[-1] = float(a), float(b)  # exact endpoints, whatever the rounding
    return [float(f"{x:.12g}") for x in vals]  # short, reproducible values in ids and tables


def _case_scene(base: Scene, params: dict) -> Scene:
    try:
        return base.replace(**params)
    except ParameterError as e:
        raise ParameterError(f"sweep case {params}: {e}") from None


# -- running one case (in a worker) -------------------------------------------------------------
def solve_case(scene: Scene):
    """The default case function: :func:`eyelens.solve` (safe in concurrent threads)."""
    from .pipeline import solve

    return solve(scene)


def execute_case(case_fn: Callable, case: dict, out: str) -> dict:
    """Run one case and commit its folder ``cases/<id>/`` atomically; return its row.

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
        row.update(status="failed", error_type=type(e).__name__, error=str(e).splitlines()[0] if str(e) else "")
        tb = traceback.format_exc()
    row["time_s"] = None
    if result is not None:
        row.update(flatten_summary(result.summary))
    commit_case(Path(out), case["id"], row, result=result, tb=tb, t0=t0)
    return row


# -- executors: lanes with cache affinity ------------------------------------------------------
class InlineExecutor(Executor):
    """Runs each task at submission, in this process (``--workers 0``; debugging, tests)."""

    def submit(self, fn, /, *args, **kwargs):
        f = Future()
        try:
            f.set_result(fn(*args, **kwargs))
        except BaseException as e:  # handed to the caller through the future, like a pool would
            f.set_exception(e)
        return f


@dataclass
class Lane:
    """One worker's queue: cases that share a cache key go to the same lane.

    ``depth`` tasks are in flight at once (one running, one queued hides the round trip);
    ``factory`` rebuilds the executor after its worker process died.
    """

    executor: Executor
    depth: int = 2
    factory: Callable[[], Executor] | None = None
    queue: deque = field(default_factory=deque)
    in_flight: list = field(default_factory=list)  # cases, in submission order


def _watch_parent():
    """Worker initializer: exit when the sweep process dies, so a killed sweep stops at once
    and no orphan goes on computing cases that the rerun will compute again."""
    parent = multiprocessing.parent_process()
    if parent is None:
        return

    def watch():
        parent.join()
        os._exit(1)

    threading.Thread(target=watch, daemon=True).start()


def local_lanes(n: int) -> list[Lane]:
    """n single-process lanes (spawned, so nothing of the parent's state is shared)."""
    ctx = multiprocessing.get_context("spawn")

    def factory():
        return ProcessPoolExecutor(max_workers=1, mp_context=ctx, initializer=_watch_parent)
    return [Lane(factory(), depth=2, factory=factory) for _ in range(n)]


def dask_lanes(client) -> list[Lane]:
    """One lane per Dask worker, pinned to it (``client.get_executor(workers=...)``)."""
    workers = sorted(client.scheduler_info()["workers"])
    if not workers:
        raise ParameterError("--dask: the cluster has no workers")
    # A loose restriction: the task runs on its lane's worker while that worker is there, and
    # elsewhere if it leaves the cluster (a strict one would wait for it forever).
    return [Lane(client.get_executor(workers=[w], allow_other_workers=True, pure=False), depth=2)
            for w in workers]


def plan(cases: Sequence[Case], n_lanes: int) -> list[deque]:
    """Group cases by cache key (groups in order of first appearance) and cut the sequence into
    n contiguous, nearly equal chunks: each key spans as few lanes as possible."""
    groups: dict[str, list[Case]] = {}
    for c in cases:
        groups.setdefault(cache_key(c.scene), []).append(c)
    seq = [c for g in groups.values() for c in g]
    size, extra = divmod(len(seq), n_lanes)
    out, start = [], 0
    for i in range(n_lanes):
        end = start + size + (1 if i < extra else 0)
        out.append(deque(seq[start:end]))
        start = end
    return out


# -- progress -----------------------------------------------------------------------------------
class Progress:
    """A one-line progress report on stderr: done, failed, rate and time left."""

    def __init__(self, total: int, skipped: int, stream=None, enabled: bool = True):
        self.total, self.skipped = total, skipped
        self.done = self.failed = 0
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.tty = getattr(self.stream, "isatty", lambda: False)()
        self.t0 = time.perf_counter()
        self._last = -1e9

    def line(self) -> str:
        el = time.perf_counter() - self.t0
        n = self.skipped + self.done
        rate = self.done / el if el > 0 else 0.0
        left = self.total - n
        eta = "nothing" if left == 0 else (_hms(left / rate) if rate > 0 else "?")
        return (f"sweep: {n}/{self.total} done ({self.skipped} earlier), {self.failed} failed, "
                f"{rate:.2f} cases/s, {_hms(el)} elapsed, {eta} left")

    def update(self, ok: bool, force: bool = False):
        self.done += 1
        self.failed += 0 if ok else 1
        self.draw(force)

    def draw(self, force: bool = False):
        if not self.enabled:
            return
        now = time.perf_counter()
        every = 0.2 if self.tty else 5.0
        if not force and now - self._last < every:
            return
        self._last = now
        end = "\r" if self.tty else "\n"
        self.stream.write(self.line().ljust(100 if self.tty else 0) + end)
        self.stream.flush()

    def close(self):
        if self.enabled:
            self._last = -1e9
            self.draw(force=True)
            if self.tty:
                self.stream.write("\n")


class CheckProgress(Progress):
    """Progress of reading the case folders of a resumed sweep, shown once it takes longer than
    ``QUIET_S``: every file's checksum is verified, about 4 ms per case of 2.7 MB (scene defaults)
    and 0.3 ms per rigid-eye case (measured: docs/sweeps.md)."""

    QUIET_S = 2.0

    def __init__(self, total: int, enabled: bool = True):
        super().__init__(total, 0, enabled=enabled)
        self._shown = False

    def line(self) -> str:
        return f"sweep: checking case folders: {self.done}/{self.total}, {_hms(time.perf_counter() - self.t0)} elapsed"

    def draw(self, force: bool = False):
        if self._shown or time.perf_counter() - self.t0 >= self.QUIET_S:
            self._shown = True
            super().draw(force)


def _hms(s: float) -> str:
    s = int(round(s))
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}"


# -- the driver ---------------------------------------------------------------------------------
@dataclass
class SweepRun:
    """What :func:`run_sweep` did."""

    out: Path
    rows: list[dict]  # the table's rows
    computed: int  # cases run now
    skipped: int  # cases done earlier and kept
    elapsed_s: float
    damaged: int = 0  # case folders found damaged (and computed again)
    other_versions: int = 0  # cases found computed by another eyelens version or solver revision

    @property
    def failed(self) -> int:
        return sum(r["status"] == "failed" for r in self.rows)

    @property
    def not_converged(self) -> int:
        return sum(r["status"] == "not_converged" for r in self.rows)


def run_sweep(sweep: Sweep | Sequence[Case], out, *, case_fn: Callable | None = None,
              executor=None, workers: int | None = None, retry_failed: bool = False,
              extend: bool = False, restart: bool = False, reuse_other_versions: bool = False,
              progress: bool = True, params: Sequence[str] | None = None,
              table_every_s: float = 0.5) -> SweepRun:
    """Run the cases that ``out`` does not have yet and write the table.

    Parameters
    ----------
    sweep : a :class:`Sweep`, or a list of :class:`Case` (then ``params`` names the columns).
    out : output folder: new, empty, or a folder of this sweep (reused by reruns). A folder of
        another sweep definition is refused unless ``extend`` or ``restart``.
    case_fn : ``case_fn(scene) -> Result``, picklable (a module-level function); default
        :func:`solve_case`.
    executor : None (``workers`` local processes), ``"inline"`` (this process), a
        ``concurrent.futures.Executor`` (one queue, everything submitted at once), or a list of
        :class:`Lane` (one queue per worker, cases sharing a mesh kept together).
    workers : local processes when ``executor`` is None (default: the number of cores).
    retry_failed : rerun cases recorded as failed (normally they count as done).
    extend : ``out`` holds another sweep definition: keep its complete cases that are in this
        one (re-indexed), compute the rest.
    restart : remove the case folders eyelens wrote in ``out`` and compute every case.
    reuse_other_versions : keep cases computed by another eyelens version or solver revision
        (normally they are computed again).
    progress : a progress line and notices on stderr.
    table_every_s : the table is regenerated at most this often while running, and at the end.
    """
    if extend and restart:
        raise ParameterError("--extend and --restart: give one of them")
    if not isinstance(sweep, Sweep):
        sweep = Sweep(Scene(), list(params or []), list(sweep))
    cases, params = sweep.cases, sweep.params
    case_fn = case_fn or solve_case
    _ignore_sigpipe()
    folder = SweepFolder(out)
    folder.lock()
    t0 = time.perf_counter()
    try:
        found = _adopt(folder, sweep, extend, restart, progress)
        rows = found.rows
        redo = _redo(found, retry_failed, reuse_other_versions, progress)
        pending = [c for c in cases if c.id not in rows or c.id in redo]
        bar = Progress(len(cases), len(cases) - len(pending), enabled=progress)
        computed = 0
        if pending:
            lanes, own = _lanes(executor, workers, len(pending))
            finished = False
            try:
                computed = _drive(lanes, pending, case_fn, folder, rows, bar, table_every_s,
                                  lambda: folder.write_table(params, cases, rows))
                finished = True
            finally:
                if own:
                    _shutdown(lanes, abort=not finished)
                if not finished:  # interrupted: leave the table current with what did finish
                    folder.write_table(params, cases, rows)
        bar.close()
        table = folder.write_table(params, cases, rows, parquet=True)
        return SweepRun(folder.out, table, computed, len(cases) - len(pending), time.perf_counter() - t0,
                        len(found.damaged), len(found.other_versions))
    finally:
        folder.unlock()


def _say(msg: str):
    print(f"sweep: {msg}", file=sys.stderr, flush=True)


def _quiet(msg: str):
    pass


def check_out(out, sweep: Sweep | None = None, extend: bool = False, restart: bool = False) -> str | None:
    """Refuse (ParameterError) an output folder that :func:`run_sweep` would refuse: not new, empty
    or a sweep's; a folder of another definition than ``sweep`` unless ``extend`` or ``restart``.
    Returns how the definitions differ (None: the same, or no sweep yet). Changes nothing."""
    folder = out if isinstance(out, SweepFolder) else SweepFolder(out)
    folder.check()
    diff = definition_difference(folder.read_sweep(), sweep) if sweep is not None and folder.has_sweep() else None
    if diff and not (extend or restart):
        raise ParameterError(
            f"--out {str(folder.out)!r} holds another sweep ({diff}): give --extend to keep its cases that "
            "are in this one, --restart to compute everything again, or name another --out")
    return diff


def _adopt(folder: SweepFolder, sweep: Sweep, extend: bool, restart: bool, progress: bool) -> Scan:
    """Take the (locked) folder for ``sweep``: refuse another definition unless extending or
    restarting, read its cases, write the definition. Nothing is changed before a refusal."""
    say = _say if progress else _quiet
    diff = check_out(folder, sweep, extend, restart)
    if restart:
        say(f"--restart: case folders of earlier runs removed: {folder.remove_cases()}")
    check = CheckProgress(len(sweep.cases), enabled=progress)
    found = folder.scan(sweep.cases, reposition=extend, tick=lambda: check.update(True))
    check.close()
    if extend and diff:
        say(f"--extend: earlier cases kept: {len(found.rows)} ({found.moved} moved to their new index), "
            f"cases to compute: {len(sweep.cases) - len(found.rows)}")
    folder.write_sweep(sweep)
    return found


def _redo(found: Scan, retry_failed: bool, reuse_other_versions: bool, progress: bool) -> set[str]:
    """The complete cases to compute again; says why."""
    say = _say if progress else _quiet
    if found.damaged:
        say(f"damaged case folders, computed again: {len(found.damaged)} "
            f"(the first: {next(iter(found.damaged.values()))})")
    redo = set()
    if found.other_versions:
        seen = ", ".join(sorted({_version_text(v) for v in found.other_versions.values()}))
        what = ("kept (--reuse-other-versions)" if reuse_other_versions else
                "computed again (--reuse-other-versions keeps them)")
        say(f"cases computed by another eyelens: {len(found.other_versions)}, by {seen}, not by this "
            f"{_version_text(numbers_version())}: {what}")
        redo |= set() if reuse_other_versions else set(found.other_versions)
    if retry_failed:
        redo |= {cid for cid, r in found.rows.items() if r["status"] == "failed"}
    return redo


def _version_text(v: dict) -> str:
    return f"eyelens {v.get('eyelens')} solver revision {v.get('solver_revision')}"


def _ignore_sigpipe():
    """Python ignores SIGPIPE (a write to a closed pipe raises instead), but gmsh.initialize
    resets it to the default, which kills the process. A process that has meshed would then die
    when it writes to the pipe of a worker that just died; restore Python's setting."""
    if hasattr(signal, "SIGPIPE") and threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGPIPE, signal.SIG_IGN)


def _lanes(executor, workers, n_pending) -> tuple[list[Lane], bool]:
    if executor is None:
        n = workers if workers is not None else (os.cpu_count() or 1)
        if n < 0:
            raise ParameterError(f"--workers {n}: must be >= 0 (0 runs in this process)")
        if n == 0:
            return [Lane(InlineExecutor(), depth=1)], True
        return local_lanes(max(1, min(n, n_pending))), True
    if executor == "inline":
        return [Lane(InlineExecutor(), depth=1)], True
    if isinstance(executor, Executor):
        return [Lane(executor, depth=1 << 30)], False
    if isinstance(executor, (list, tuple)) and executor and all(isinstance(x, Lane) for x in executor):
        return list(executor), False
    raise ParameterError(f"executor = {executor!r}: expected None, 'inline', an Executor or a list of Lane")


def _shutdown(lanes: list[Lane], abort: bool):
    """Stop the lanes' workers: let idle ones exit, or (abort) terminate running ones; a case
    cut short leaves only a staging folder, removed by the next run."""
    for lane in lanes:
        procs = list((getattr(lane.executor, "_processes", None) or {}).values())  # a pool's workers
        lane.executor.shutdown(wait=not abort, cancel_futures=True)
        if abort:
            for p in procs:
                if p.is_alive():
                    p.terminate()


# A worker that dies is replaced. The case it was running is retried once (the death may have
# had another cause) and then recorded as failed. Workers that keep dying with no case finished
# anywhere in between cannot start at all: stop rather than blame every case.
MAX_ATTEMPTS = 2
MAX_DEATHS_WITHOUT_PROGRESS = 3


class WorkersDying(EyelensError):
    """Worker processes die before finishing any case (e.g. they cannot import __main__)."""


def _drive(lanes, pending, case_fn, folder, rows, bar, table_every_s, write_table) -> int:
    """Feed the lanes, commit rows as futures finish, steal work for idle lanes."""
    for lane, q in zip(lanes, plan(pending, len(lanes))):
        lane.queue = q
    futures: dict[Future, tuple[Lane, Case]] = {}
    out = str(folder.out)
    computed, last_table = 0, time.perf_counter()
    attempts: dict[str, int] = {}
    deaths = 0  # consecutive worker deaths with no case finished in between

    def submit(lane: Lane, case: Case):
        f = lane.executor.submit(execute_case, case_fn, _task(case), out)
        lane.in_flight.append(case)
        futures[f] = (lane, case)

    while True:
        for lane in lanes:
            while len(lane.in_flight) < lane.depth:
                case = lane.queue.popleft() if lane.queue else _steal(lanes)
                if case is None:
                    break
                submit(lane, case)
        if not futures:
            return computed
        done, _ = wait(list(futures), timeout=1.0, return_when=FIRST_COMPLETED)
        if not done:
            bar.draw()
        for f in done:
            entry = futures.pop(f, None)
            if entry is None:  # a casualty of a broken lane, already requeued
                continue
            lane, case = entry
            err = f.exception()
            if isinstance(err, BrokenExecutor) and lane.factory is not None:
                deaths += 1
                if deaths >= MAX_DEATHS_WITHOUT_PROGRESS:
                    raise WorkersDying(
                        f"worker processes died {deaths} times in a row without finishing a case; they may "
                        "not start at all (spawned workers re-import the main script: it must be a file, "
                        "not stdin) - run with --workers 0 to see the error")
                culprit = _lane_broke(lane, futures)
                attempts[culprit.id] = attempts.get(culprit.id, 0) + 1
                if attempts[culprit.id] < MAX_ATTEMPTS:
                    lane.queue.appendleft(culprit)
                    continue
                case = culprit
                row = _infrastructure_failure(case, RuntimeError(
                    f"the worker process died while running this case, {MAX_ATTEMPTS} times (a crash in "
                    "native code, or killed, e.g. out of memory)"), folder, kind="WorkerDied")
            else:
                deaths = 0
                lane.in_flight.remove(case)
                row = f.result() if err is None else _infrastructure_failure(case, err, folder)
            rows[case.id] = row
            computed += 1
            bar.update(row["status"] != "failed")
        if time.perf_counter() - last_table >= table_every_s:
            write_table()
            last_table = time.perf_counter()


def _task(case: Case) -> dict:
    return {"index": case.index, "id": case.id, "params": case.params, "scene": case.scene}


def _steal(lanes: list[Lane]) -> Case | None:
    """The last case of the longest queue: the end furthest from what its lane is running."""
    victim = max(lanes, key=lambda ln: len(ln.queue))
    return victim.queue.pop() if victim.queue else None


def _lane_broke(lane: Lane, futures: dict) -> Case:
    """The lane's worker process died: forget its futures, requeue all but its oldest in-flight
    case (the one that was running, returned), start a new worker."""
    culprit = lane.in_flight[0]
    for f, (ln, _) in list(futures.items()):
        if ln is lane:
            del futures[f]
    lane.queue.extendleft(reversed(lane.in_flight[1:]))
    lane.in_flight.clear()
    lane.executor.shutdown(wait=False, cancel_futures=True)
    lane.executor = lane.factory()
    return culprit


def _infrastructure_failure(case: Case, err: BaseException, folder: SweepFolder, kind: str | None = None) -> dict:
    row = {**new_row(_task(case)), "status": "failed", "error_type": kind or type(err).__name__,
           "error": str(err).splitlines()[0] if str(err) else "", "time_s": None}
    commit_case(folder.out, case.id, row, tb="".join(traceback.format_exception(err)))
    return row


# -- reading an output folder -----------------------------------------------------------------
def load_output(out) -> tuple[dict, list[dict]]:
    """(sweep.json, the table's rows: the complete case folders, in case order) of an output
    folder; rewrites the table from them, so it is current even after a crash."""
    folder = SweepFolder(out)
    meta = folder.read_sweep()
    cases = [Case(c["index"], c["id"], c["params"], {}) for c in meta["cases"]]
    return meta, folder.write_table(meta["params"], cases, folder.scan(cases).rows, parquet=True)


@contextmanager
def executor_for(dask: str | None, workers: int | None):
    """What :func:`run_sweep` takes as ``executor``: None (local processes) or, with ``dask``,
    one lane per Dask worker. ``dask`` is a scheduler address, ``"local"`` (start a
    ``distributed.LocalCluster`` of ``workers`` single-threaded processes) or ``"local-threads"``
    (a LocalCluster of threads in this process, for machines where processes cannot be started:
    the solves overlap in the C++ core, which releases the GIL, but not in their Python parts)."""
    if not dask:
        yield None
        return
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise ParameterError("--dask: the distributed package is not installed (pip install 'dask[distributed]')") from None
    cluster = None
    if dask in ("local", "local-threads"):
        n = workers or os.cpu_count() or 1
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=dask == "local",
                               dashboard_address=None)
        client = Client(cluster)
    else:
        client = Client(dask)
    try:
        yield dask_lanes(client)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
