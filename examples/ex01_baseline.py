"""Example 1: the paper's baseline — an average lens on an average eye.

Steps: (1) describe the scene, (2) solve it, (3) read the headline numbers, (4) save the
result folder. Golden output (balanced preset, the paper's mesh; tests/test_examples.py):

    converged in 4 iterations
    inward displacement at the centre   0.5400 um
    outward displacement in the limbus  0.2565 um
    suction pressure at the apex        3.0267e-05 MPa
"""
from pathlib import Path

import eyelens

UM = 1e4  # cm -> um


def main(out="out/ex01_baseline"):
    # 1. The scene: every key left out takes the paper's baseline value (docs/scene.md).
    scene = eyelens.Scene({"eye": {"shape": "average"}, "lens": {"shape": "average", "E": 0.1}})
    # 2. Solve: the lens and the eye are coupled until u and p change by less than solver.eps.
    result = eyelens.solve(scene)
    # 3. Headline numbers (cm and MPa at the boundary).
    print(f"converged in {result['iterations']} iterations")
    print(f"inward displacement at the centre   {result['un_max_inward_center'] * UM:.4f} um")
    print(f"outward displacement in the limbus  {result['un_max_outward_limbus'] * UM:.4f} um")
    print(f"suction pressure at the apex        {result['p0']:.4e} MPa")
    # 4. The folder: summary.json, profiles as CSV, every array in result.npz, fields.vtu.
    folder = result.save(Path(out), overwrite=True)
    print(f"wrote {folder}")
    return result


if __name__ == "__main__":
    main()
