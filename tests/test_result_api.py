"""Result in a notebook: a short repr and an HTML table, a read-only Mapping of its summary,
identity equality, the profiles as DataFrames, and one clear line when pandas is missing."""
from __future__ import annotations

import sys
from collections.abc import Mapping

import numpy as np
import pytest

import eyelens
from eyelens.result import Result, scene_changes

REPR_MAX = 400  # "a few hundred characters at most": the flood was 217,202


def g3(x: float) -> str:
    """Three significant digits, trailing zeros kept (0.540, 30.3, 109)."""
    return f"{x:#.3g}".rstrip(".")


@pytest.fixture(scope="module")
def fast():
    """The baseline on the fast preset (233 vertices, ~0.1 s), a few keys changed."""
    return eyelens.solve({"accuracy": "fast", "lens": {"E": 0.4}, "output": {"vtu": False}})


@pytest.fixture(scope="module")
def rigid():
    return eyelens.solve({"eye": {"model": "rigid"}})


def test_repr_is_short_and_gives_the_headline_numbers_in_um_and_pa(fast):
    text = repr(fast)
    assert len(text) <= REPR_MAX, len(text)
    s = fast.summary
    # The numbers, converted independently of eyelens.units: cm -> µm x 1e4, MPa -> Pa x 1e6.
    assert f"inward {g3(1e4 * s['un_max_inward_center'])} µm" in text
    assert f"outward {g3(1e4 * s['un_max_outward_limbus'])} µm" in text
    assert f"p(0) {g3(1e6 * s['p0'])} Pa" in text and "MPa" not in text
    assert text.startswith(f"<Result converged, {s['iterations']} iterations")
    assert text.endswith("scene: baseline + accuracy='fast', lens.E=0.4, output.vtu=False>")


def test_repr_lists_few_changed_keys_and_counts_the_rest():
    changed = {f"eye.{k}": v for k, v in (("nu", 0.45), ("R_eye", 1.15), ("sag", 0.38), ("r_cornea", 0.51))}
    changed |= {"lens.nu": 0.45, "lens.R_lens": 0.69, "solver.omega": 0.9, "solver.max_iterations": 77,
                "solver.knot_spacing": 0.041, "mesh.growth": 1.3, "output.strip": False, "output.figures": False}
    r = Result(scene=eyelens.Scene(changed).to_dict(), summary={"converged": True, "iterations": 3})
    text = repr(r)
    assert len(text) <= REPR_MAX and "more)" in text and "eye.nu=0.45" in text


def test_repr_of_a_long_scene_value_counts_it():
    r_tab = [i / 200 for i in range(200)] + [1.0]
    scene = eyelens.Scene({"lens": {"thickness": {"profile": "tabulated", "r": r_tab, "tau_um": [100.0] * 201}}})
    text = repr(Result(scene=scene.to_dict(), summary={"converged": True}))
    assert text.endswith("scene: baseline + lens.thickness.profile='tabulated' (+2 more)>") and len(text) <= REPR_MAX


def test_repr_of_a_hand_made_or_empty_result():
    assert repr(Result(scene={}, summary={})) == "<Result NOT converged; scene: baseline>"
    # a scene an eyelens of another version wrote (an unknown key): no scene list, no error
    assert repr(Result(scene={"lens": {"colour": "blue"}}, summary={"converged": True})).endswith("scene: baseline>")


def test_html_repr_is_a_small_table_of_the_headline_numbers(fast):
    h = fast._repr_html_()
    assert h.startswith("<table>") and h.endswith("</table>") and len(h) < 4000
    assert h.count("<tr>") == 1 + sum(k in fast.summary for k in eyelens.units.QUANTITIES if k != "iterations")
    assert "accuracy=&#x27;fast&#x27;" in h  # escaped
    assert f"{g3(1e6 * fast['S_eff_max'])} Pa</td>" in h


def test_result_is_a_read_only_mapping_of_its_summary(rigid):
    assert isinstance(rigid, Mapping)
    assert "p0" in rigid and 0 not in rigid and "no such key" not in rigid  # was KeyError: 0
    assert list(rigid) == list(rigid.keys()) == list(rigid.summary)
    assert len(rigid) == len(rigid.summary) and dict(rigid) == rigid.summary
    assert rigid.get("p0") == rigid["p0"] and rigid.get("nope", 7) == 7
    assert dict(rigid.items())["converged"] is True
    with pytest.raises(TypeError):
        rigid["p0"] = 1.0
    with pytest.raises(KeyError):
        rigid["nope"]


def test_equality_is_identity(rigid, tmp_path):
    back = Result.load(rigid.save(tmp_path / "r"))
    assert rigid == rigid and back != rigid  # loaded back: equal numbers, another result
    assert back["p0"] == rigid["p0"] and np.array_equal(back.lens["p"], rigid.lens["p"])
    assert len({rigid, back, rigid}) == 2  # hashable, by identity


def test_scene_changes_compare_with_the_chosen_preset():
    assert scene_changes(eyelens.Scene().to_dict()) == {}
    # mesh.size 0.03 is the fast preset's own value: not a change; accuracy is
    assert scene_changes({"accuracy": "fast", "mesh": {"size": 0.03}}) == {"accuracy": "fast"}
    assert scene_changes({"mesh": {"size": 0.03}}) == {"mesh.size": 0.03}


def test_profile_frames_have_the_csv_columns(fast, tmp_path):
    pd = pytest.importorskip("pandas")
    folder = fast.save(tmp_path / "r", vtu=False)
    for frame, csv, first in ((fast.lens_frame(), "lens_profile.csv", "s"),
                              (fast.surface_frame(), "surface_profile.csv", "r")):
        from_file = pd.read_csv(folder / csv)
        assert list(frame.columns) == list(from_file.columns) and frame.columns[0] == f"{first}_cm"
        # the file keeps 10 significant digits (fmt %.10g): the frame is the arrays themselves
        np.testing.assert_allclose(from_file.to_numpy(), frame.to_numpy(), rtol=1e-9, atol=0)
    assert np.array_equal(fast.surface_frame()["u_n_cm"].to_numpy(), fast.surface["u_n"])
    assert np.array_equal(fast.lens_frame()["p_MPa"].to_numpy(), fast.lens["p"])


def test_a_rigid_eye_has_an_empty_surface_frame(rigid):
    pytest.importorskip("pandas")
    assert rigid.surface_frame().empty and not rigid.lens_frame().empty


def test_without_pandas_one_line_names_the_extra(rigid, monkeypatch):
    monkeypatch.setitem(sys.modules, "pandas", None)  # import pandas now raises ImportError
    with pytest.raises(ImportError) as e:
        rigid.lens_frame()
    msg = str(e.value)
    assert "\n" not in msg and "pandas" in msg and "pip install 'eyelens[frames]'" in msg


@pytest.mark.parametrize("name", ["solve", "sweep.run_sweep", "sweep.load_output", "sweep.table_frame",
                                  "sweep.table_dataset", "fit.fit"])
def test_public_functions_have_full_docstrings(name):
    """help() shows parameters, returns, raises (and, but for load_output, a doctested example)."""
    import importlib
    import inspect

    mod, _, attr = ("eyelens." + name).rpartition(".")
    doc = inspect.getdoc(getattr(importlib.import_module(mod), attr))
    sections = ["Parameters", "Returns", "Raises"] + ([] if attr == "load_output" else ["Examples"])
    for s in sections:
        assert f"\n{s}\n{'-' * len(s)}\n" in doc, (name, s)


def test_eyelens_solve_is_the_pipelines_and_import_eyelens_does_not_load_it():
    import subprocess

    code = ("import sys, eyelens; before = 'eyelens.pipeline' in sys.modules; "
            "from eyelens import pipeline; print(before, eyelens.solve is pipeline.solve, 'solve' in dir(eyelens))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["False", "True", "True"]
