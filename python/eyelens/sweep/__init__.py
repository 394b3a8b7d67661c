"""Parameter sweeps: many scenes, run in parallel, resumable, one table row per case.

The sweep file and its cases are :mod:`.spec` (see there for the format). The output folder
holds ``sweep.json`` (the definition), one folder ``cases/<id>/`` per finished case (the result
folder of :meth:`Result.save` plus ``row.json``; a failed case has ``row.json`` and
``traceback.txt`` only) and ``table.csv`` (``table.parquet`` too when pyarrow is importable).

Modules, each one job:

* :mod:`.spec`: the sweep file, ranges, the case count limit, :class:`Sweep`, :class:`Case`, case ids.
* :mod:`.case`: running one case in a worker and committing its folder (there, or here from the
  files a worker returned); its row from its summary.
* :mod:`.rows`: a case's row (``row.json``) and the checks of a row read back.
* :mod:`.folder`: :class:`SweepFolder`: whose folder, the lock, the definition, verified case folders.
* :mod:`.table`: the table's columns (named with their units), ``table.csv`` / ``table.parquet``
  written, ``table.csv`` read, the table as a DataFrame or (a grid) an xarray Dataset.
* :mod:`.atomic`: files replaced whole, and the temporary files killed writers left.
* :mod:`.lanes`: where cases run (local processes, Dask, this process) and the plan of who runs what.
* :mod:`.progress`: the progress bars (:mod:`eyelens.progress`).
* :mod:`.run`: :func:`run_sweep`, the driver, :func:`load_output`.

Everything a user (and the command line, the fit, the examples) calls is importable from here.
"""
from .case import commit_case, commit_returned, compute_case, execute_case, flatten_summary, solve_case
from .folder import Scan, SweepFolder, definition_difference
from .lanes import InlineExecutor, Lane, cache_key, dask_lanes, executor_for, local_lanes, plan
from .progress import CheckProgress, Progress
from .rows import STATUSES, new_row
from .run import MAX_ATTEMPTS, SweepRun, WorkersDying, check_out, load_output, run_sweep
from .spec import (CASE_FILES, DEFAULT_MAX_CASES, MAX_CASES_ENV, Case, Sweep, case_id, case_limit,
                   check_case_count, load_sweep, sweep_from_dict)
from .table import (HEADLINE, LEAD_COLUMNS, STATUS_COLUMNS, TEXT_COLUMNS, column_name, read_table, table_columns,
                    table_dataset, table_frame)

__all__ = [
    "Case", "Sweep", "case_id", "case_limit", "check_case_count", "load_sweep", "sweep_from_dict",
    "DEFAULT_MAX_CASES", "MAX_CASES_ENV", "CASE_FILES",
    "solve_case", "execute_case", "commit_case", "compute_case", "commit_returned", "flatten_summary", "new_row",
    "STATUSES",
    "SweepFolder", "Scan", "definition_difference",
    "read_table", "table_columns", "table_frame", "table_dataset", "column_name", "HEADLINE", "LEAD_COLUMNS", "STATUS_COLUMNS", "TEXT_COLUMNS",
    "Lane", "InlineExecutor", "local_lanes", "dask_lanes", "plan", "cache_key", "executor_for",
    "Progress", "CheckProgress",
    "run_sweep", "SweepRun", "check_out", "load_output", "WorkersDying", "MAX_ATTEMPTS",
]
