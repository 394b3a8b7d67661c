"""Example 5: the rigid eye — the lens alone, on the undeformed ocular surface.

Steps: (1) solve the baseline lens on a rigid eye (no finite elements: milliseconds), (2) the
same lens on the elastic eye, (3) how much the eye's compliance changes the suction pressure.
"""
import eyelens


def main():
    # 1. eye.model = "rigid": the lens ODE on h, no mesh, no coupling.
    rigid = eyelens.solve({"eye": {"model": "rigid"}})
    # 2. The elastic eye (fast preset is plenty for a pressure comparison).
    elastic = eyelens.solve({"accuracy": "fast", "output": {"strip": False}})
    # 3. Compare the apex pressure and the lens stretch Sigma = R'(0).
    for name, r in (("rigid", rigid), ("elastic", elastic)):
        print(f"{name:<8s} p(0) = {r['p0']:.6e} MPa, Sigma = {r['Sigma']:.8f}, "
              f"mesh vertices {r['n_vertices']}")
    rel = (elastic["p0"] - rigid["p0"]) / rigid["p0"]
    print(f"the elastic eye changes p(0) by {rel:+.2%}")
    return rigid, elastic


if __name__ == "__main__":
    main()
