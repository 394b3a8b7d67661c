"""Files of a sweep's folder replaced whole (``table.csv``, ``table.parquet``, ``sweep.json``):
written to a temporary file beside them, then renamed over them, so a reader or a kill sees
the old file or the new one. A killed writer leaves its temporary file; the next lock holder
removes it once the writer's process is gone."""
from __future__ import annotations

import os
import re
import threading
from pathlib import Path

from .. import folders


def temp_path(path: Path) -> Path:
    """The temporary file beside ``path`` (the pid tells the next locker whether it is stale)."""
    return path.with_name(f".{path.name}.{os.getpid()}.{threading.get_ident()}.tmp")


def write_atomic(path: Path, text: str):
    tmp = temp_path(path)
    with open(tmp, "w") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def remove_stale_temps(folder: Path, names: tuple[str, ...]):
    """The temporary files of ``names`` in ``folder`` left by processes that are gone; nothing
    else (a user's own ``.x.1.2.tmp`` stays)."""
    pattern = re.compile(rf"^\.(?:{'|'.join(map(re.escape, names))})\.(?P<pid>\d+)\.\d+\.tmp$")
    for e in os.scandir(folder):
        m = pattern.match(e.name)
        if m and e.is_file(follow_symlinks=False) and not folders._alive(int(m["pid"])):
            Path(e.path).unlink(missing_ok=True)
