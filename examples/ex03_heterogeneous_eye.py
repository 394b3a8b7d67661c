"""Example 3: the heterogeneous eye — a stiff outer shell around a nearly void centre.

Steps: (1) the homogeneous baseline, (2) the same scene with the paper's spatial modulus
(E_cornea = 0.2 MPa, a sclera 5 times stiffer, a vitreous centre of 1.17e-6 MPa), (3) compare
the displacement at the centre, which the soft interior lets grow several-fold.
"""
import eyelens

UM = 1e4  # cm -> um


def main():
    common = {"accuracy": "fast", "eye": {"limbus": "paper"}, "output": {"strip": False}}
    # 1. Homogeneous eye, E_eye = 0.2 MPa.
    hom = eyelens.solve(common)
    # 2. The heterogeneous field (docs/model.md); its keys are eye.heterogeneous.*.
    het = eyelens.solve({**common, "eye": {**common["eye"], "E": "heterogeneous",
                                           "heterogeneous": {"E_cornea": 0.2, "sclera_ratio": 5.0,
                                                             "E_cent": 1.17e-6}}})
    # 3. Compare.
    for name, r in (("homogeneous", hom), ("heterogeneous", het)):
        print(f"{name:<14s} inward u_n at the centre {r['un_max_inward_center'] * UM:7.3f} um, "
              f"max |u| {r['u_max'] * UM:7.3f} um, {r['iterations']} iterations")
    ratio = het["un_max_inward_center"] / hom["un_max_inward_center"]
    print(f"the soft interior multiplies the central displacement by {ratio:.2f}")
    return hom, het


if __name__ == "__main__":
    main()
