"""Record, or compare, every solve of `eyelens paper` bit for bit.

A restructuring that must not change behaviour is checked with it: record before, record
after, compare.

    python scripts/paper_summaries.py record before.json
    python scripts/paper_summaries.py record after.json
    python scripts/paper_summaries.py compare before.json after.json   # exit 1 on any difference

Each solve is kept as its resolved scene, its summary (less the wall times and the provenance,
which change from run to run) and a SHA-256 of each result array, so a change in any bit of
any profile or field shows, not only in the headline numbers.
"""
from __future__ import annotations

import hashlib
import json
import math
import sys
import tempfile
from pathlib import Path

VOLATILE = ("wall_s", "stages_s", "provenance")  # differ between two runs of the same code


def _digests(result) -> dict:
    out = {}
    for group in ("lens", "surface", "fields", "strip", "history"):
        for k, v in getattr(result, group).items():
            import numpy as np

            a = np.ascontiguousarray(np.asarray(v))
            out[f"{group}/{k}"] = hashlib.sha256(a.dtype.str.encode() + str(a.shape).encode() + a.tobytes()).hexdigest()
    return out


def record(path: str):
    from eyelens import paper, pipeline

    solves = []
    real = pipeline.solve

    def spy(scene=None, **kw):
        r = real(scene, **kw)
        summary = {k: v for k, v in r.summary.items() if k not in VOLATILE}
        solves.append({"scenario": current[0], "scene": r.scene, "summary": summary, "arrays": _digests(r)})
        return r

    pipeline.solve = spy
    current = [""]
    with tempfile.TemporaryDirectory() as tmp:
        for name, runner in paper.RUNNERS.items():
            current[0] = name
            print(f"  {name}", file=sys.stderr, flush=True)
            runner(Path(tmp) / name)
    Path(path).write_text(json.dumps(solves, indent=1, sort_keys=True, default=_json) + "\n")
    print(f"{len(solves)} solves recorded in {path}")


def _json(o):
    return o.item() if hasattr(o, "item") else o.tolist()


def _rel(a, b) -> float:
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        if a == b:
            return 0.0
        scale = max(abs(a), abs(b))
        return abs(a - b) / scale if scale and math.isfinite(scale) else math.inf
    return 0.0 if a == b else math.inf


def compare(path_a: str, path_b: str) -> int:
    a, b = (json.loads(Path(p).read_text()) for p in (path_a, path_b))
    if len(a) != len(b):
        print(f"different numbers of solves: {len(a)} and {len(b)}")
        return 1
    n_diff, worst = 0, 0.0
    for i, (x, y) in enumerate(zip(a, b)):
        where = f"solve {i} ({x['scenario']})"
        if x["scene"] != y["scene"]:
            print(f"{where}: the scenes differ")
            n_diff += 1
            continue
        for k in sorted(set(x["summary"]) | set(y["summary"])):
            va, vb = x["summary"].get(k), y["summary"].get(k)
            if va != vb:
                rel = _rel(va, vb)
                worst = max(worst, rel)
                print(f"{where}: summary {k}: {va!r} -> {vb!r} (rel {rel:.3g})")
                n_diff += 1
        for k in sorted(set(x["arrays"]) | set(y["arrays"])):
            if x["arrays"].get(k) != y["arrays"].get(k):
                print(f"{where}: array {k} differs")
                n_diff += 1
    print(f"{len(a)} solves compared: {n_diff} differences" + (f", worst summary change {worst:.3g} relative"
                                                              if n_diff else ", bit-identical"))
    return 1 if n_diff else 0


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "record":
        record(sys.argv[2])
    elif len(sys.argv) == 4 and sys.argv[1] == "compare":
        sys.exit(compare(sys.argv[2], sys.argv[3]))
    else:
        sys.exit(__doc__)
