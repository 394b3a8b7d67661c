"""Regression against the paper: `eyelens paper` runs whole (about half a minute on 2 cores) and its
comparison rows are checked. Statements the paper gets wrong are tested against our documented value
(docs/paper-comparison.md), not skipped."""
import csv
import re
from pathlib import Path

import pytest

from eyelens import paper

DOC = Path(__file__).resolve().parents[1] / "docs" / "paper-comparison.md"


@pytest.fixture(scope="module")
def rows(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    rows = paper.run(out, workers=2, log=lambda m: None)
    return out, {r.id: r for r in rows}


def value(row) -> float:
    return float(row.ours.split()[0])


def test_every_scenario_writes_its_figures_and_table(rows):
    out, r = rows
    for name in ("eye_geometry", "thickness_profile", "standard", "stresses", "standard_c2", "material_props",
                 "thickness", "shapes", "modulus", "standard_YM", "stresses_YM", "grid_refinement",
                 "grid_refinement_profiles"):
        assert (out / f"{name}.png").stat().st_size > 10_000, name
    with open(out / "comparison.csv") as f:
        assert len(list(csv.DictReader(f))) == len(r)
    assert {row.scenario for row in r.values()} >= set(paper.SCENARIOS) - {"geometry"}


def test_every_difference_is_explained(rows):
    _, r = rows
    anchors = set(re.findall(r'<a id="([\w-]+)"></a>', DOC.read_text()))
    for row in r.values():
        if row.verdict == "differs":
            assert row.note in anchors, f"{row.id} differs without an explanation"


@pytest.mark.parametrize("rid", [
    "un_center_paper", "un_limbus_paper", "un_center_c2", "un_limbus_c2", "doubling_small", "doubling_25_50",
    "relS_50", "relS_soft", "relS_doubling_small", "het_u_ratio", "het_S_ratio", "het_peak_cornea",
    "het_peak_limbus", "p_signs", "shapes_p_range", "edge_stretch", "lens_trend", "cornea_trend", "sclera_edge",
    "thick_p_centre", "thick_p_edge", "thick_un_centre", "u_max", "p_abs_max", "mesh_2806", "seff_largest"])
def test_reproduced_statements_agree(rows, rid):
    # "agrees" means within the paper's printed precision or 2 % (the limbus-mode spread), or the
    # looser band the row states where the paper says "about" (paper.py, _num_row).
    assert rows[1][rid].verdict == "agrees", rows[1][rid]


@pytest.mark.parametrize("rid, ours, rel", [
    # Our documented values where the paper's do not reproduce (docs/paper-comparison.md); the
    # independent cross-check of docs/derivations.md D16.3 found the same within 3 %, so 3 % is the band.
    ("un_edge_paper", 0.0274, 0.03),     # paper 0.048 um
    ("relp_centre_50", 57.6, 0.03),      # paper 86
    ("relp_limbus_50", 85.2, 0.03),      # paper 109
    ("pmax_50", 3.44e-3, 0.03),          # paper 4e-3 MPa
    ("het_p_rel", 1.97, 0.03),           # paper 0.02 %
    ("tau_edge", 37.11, 1e-3),           # paper 35 um; a closed-form number
])
def test_documented_differences_stay_put(rows, rid, ours, rel):
    assert value(rows[1][rid]) == pytest.approx(ours, rel=rel)


def test_stiff_lens_iterations_with_the_papers_iteration(rows):
    # 4, 4, 5, 5, 6, 6, 9, 16 for E = 1/2 ... 50 with the 0.04 cm LSQ spline (docs/derivations.md D16.3: 4/4/5/5/6/7/9/16 (see D10.3)).
    its = [int(x) for x in rows[1]["iter_range"].ours.split(", ")]
    assert its[:4] == [4, 4, 5, 5] and 14 <= its[-1] <= 18 and its == sorted(its)
