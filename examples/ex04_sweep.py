"""Example 4: a sweep — the lens modulus from 0.1 to 10 MPa, in parallel and resumable.

Steps: (1) a sweep over lens.E on the baseline, (2) run it (cases already in the folder are
not recomputed), (3) read the table, (4) the suction pressure grows with the lens stiffness.
"""
from pathlib import Path

from eyelens import sweep

UM = 1e4  # cm -> um


def main(out="out/ex04_sweep", workers=None):
    # 1. The same definition a sweep file holds ([grid] "lens.E" = {logspace = [0.1, 10, 5]}).
    spec = sweep.sweep_from_dict({"base": {"accuracy": "fast", "output": {"strip": False, "fields": False}},
                                  "grid": {"lens.E": {"logspace": [0.1, 10.0, 5]}}})
    # 2. Run: local worker processes (workers=0: this process); one row per case.
    run = sweep.run_sweep(spec, Path(out), workers=workers, progress=False)
    # 3. The table as written to table.csv.
    rows = sweep.read_table(Path(out) / "table.csv")
    for r in rows:
        print(f"lens.E = {r['lens.E']:7.3f} MPa: p(0) = {r['p0']:.4e} MPa, "
              f"u_n centre = {r['un_max_inward_center'] * UM:.4f} um ({r['status']})")
    # 4. A check a user would make.
    p0 = [r["p0"] for r in rows]
    print("p(0) increases with lens.E:", all(a < b for a, b in zip(p0, p0[1:])))
    return run, rows


if __name__ == "__main__":
    main()
