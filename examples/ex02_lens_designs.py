"""Example 2: three lens designs on one eye — which base curve loads the eye least?

Steps: (1) one eye, (2) the flat, average and steep lens posteriors of the paper, (3) solve
each, (4) compare the suction pressure and the stresses.
"""
import eyelens

UM = 1e4  # cm -> um


def main():
    # 1. The eye, and a fast preset: enough to rank designs (docs/accuracy.md gives its errors).
    base = {"accuracy": "fast", "eye": {"shape": "average"}, "output": {"strip": False}}
    rows = {}
    # 2.-3. One solve per design; the mesh and its factorization are built once and reused.
    for design in ("flat", "average", "steep"):
        r = eyelens.solve({**base, "lens": {"shape": design}})
        rows[design] = r
    # 4. Compare.
    print(f"{'lens':<8s} {'p(0) [MPa]':>12s} {'min p [MPa]':>12s} {'u_n centre [um]':>16s} {'max S_eff [MPa]':>16s}")
    for design, r in rows.items():
        print(f"{design:<8s} {r['p0']:12.4e} {r['p_min']:12.4e} {r['un_max_inward_center'] * UM:16.4f} "
              f"{r['S_eff_max']:16.4e}")
    return rows


if __name__ == "__main__":
    main()
