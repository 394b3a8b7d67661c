"""Example 6: save a result, read it back, and use its arrays.

Steps: (1) solve and save, (2) load the folder (every file is checked against its manifest),
(3) the arrays come back bit for bit, (4) find where the eye moves inward most, and where the
suction pressure is lowest.
"""
from pathlib import Path

import numpy as np

import eyelens
from eyelens.result import Result

UM = 1e4  # cm -> um


def main(out="out/ex06_read_back"):
    # 1. Solve and save.
    result = eyelens.solve({"accuracy": "fast", "output": {"strip": False}})
    folder = result.save(Path(out), overwrite=True)
    # 2. Load.
    back = Result.load(folder)
    # 3. Bit for bit, and where it came from.
    same = all(np.array_equal(result.surface[k], back.surface[k]) for k in result.surface)
    print(f"surface profiles identical after the round trip: {same}")
    print(f"computed by eyelens {back.provenance['eyelens']} at {back.provenance['utc']}")
    # 4. Use the arrays: u_n on the ocular surface against the reference radius r.
    r, un = back.surface["r"], back.surface["u_n"]
    k = int(np.argmin(un))
    print(f"largest inward displacement {-un[k] * UM:.4f} um at r = {r[k]:.4f} cm")
    s, p = back.lens["s"], back.lens["p"]
    print(f"lowest suction pressure {p.min():.4e} MPa at lens radius s = {s[np.argmin(p)]:.4f} cm")
    return result, back


if __name__ == "__main__":
    main()
