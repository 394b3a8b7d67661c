"""Scenes: defaults are the paper's baseline, every bad key is named, files round-trip."""
import math
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from eyelens.errors import ParameterError
from eyelens.scene import KEYS, KEYS_BY_NAME, PRESETS, Scene
from eyelens.scene_reference import reference_markdown

ROOT = Path(__file__).resolve().parents[1]


def test_defaults_are_the_paper_baseline():
    s = Scene()
    assert (s["eye.shape"], s["lens.shape"]) == ("average", "average")
    assert s["lens.thickness.tau"] == 100.0
    assert (s["eye.E"], s["lens.E"], s["eye.nu"], s["lens.nu"]) == (0.2, 0.1, 0.49, 0.49)
    assert s["solver.eps"] == 1e-6
    assert Scene.from_toml(ROOT / "scenes" / "baseline.toml") == s


@pytest.mark.parametrize("data, key", [
    ({"lens": {"E": -1.0}}, "lens.E"),
    ({"lens": {"E": float("nan")}}, "lens.E"),
    ({"lens": {"E": float("inf")}}, "lens.E"),
    ({"lens": {"E": "stiff"}}, "lens.E"),
    ({"eye": {"nu": 0.5}}, "eye.nu"),
    ({"eye": {"e2": 1.0}}, "eye.e2"),
    ({"eye": {"shape": "round"}}, "eye.shape"),
    ({"lens": {"R_lens": 1.2}}, "lens.R_lens"),
    ({"lens": {"R_lens": 0.86}}, "lens.R_lens"),          # wider than its own ellipse
    ({"eye": {"r_cornea": 0.75, "r_sclera": 0.7}}, "eye.r_sclera"),  # limbus bounds reversed
    ({"eye": {"shape": "flat_sclera", "E": "heterogeneous"}}, "heterogeneous"),
    ({"lens": {"thickness": {"profile": "tabulated"}}}, "lens.thickness.r"),
    ({"lens": {"thickness": {"profile": "tabulated", "r": [0, 0.4, 0.3], "tau_um": [50, 60, 70]}}}, "lens.thickness.r"),
    ({"lens": {"thickness": {"profile": "tabulated", "r": [0, 0.3, 0.5], "tau_um": [50, 60, 70]}}}, "lens.thickness.r"),
    ({"solver": {"max_iterations": 2.5}}, "solver.max_iterations"),
    ({"output": {"vtu": "yes"}}, "output.vtu"),
    ({"mesh": {"size": 0.0}}, "mesh.size"),
    ({"colour": "blue"}, "colour"),
    ({"lens": {"Young": 0.1}}, "lens.Young"),
])
def test_bad_input_names_the_key(data, key):
    with pytest.raises(ParameterError, match=key.replace(".", r"\.")):
        Scene(data)


def test_presets_fill_only_unset_keys():
    s = Scene({"accuracy": "fast", "mesh": {"size": 0.01}})
    assert s["mesh.size"] == 0.01
    assert s["solver.rtol"] == PRESETS["fast"]["solver.rtol"]
    assert set(PRESETS["fast"]) == set(PRESETS["balanced"]) == set(PRESETS["accurate"])


def test_replace_and_to_dict_round_trip():
    s = Scene({"lens": {"E": 0.4}}).replace(**{"eye.shape": "steep_cornea"})
    assert s["lens.E"] == 0.4 and s["eye.shape"] == "steep_cornea"
    assert Scene(s.to_dict()) == s
    assert Scene(s.to_dict(resolved=False)) == s


def test_docs_scene_reference_is_current():
    # docs/scene.md is generated from the schema; regenerate it when a key changes.
    assert (ROOT / "docs" / "scene.md").read_text() == reference_markdown()


_values = st.one_of(st.none(), st.booleans(), st.integers(-10, 10), st.text(max_size=5),
                    st.floats(allow_nan=True, allow_infinity=True), st.lists(st.floats(), max_size=4))


@settings(max_examples=300, deadline=None)
@given(st.dictionaries(st.sampled_from([k.name for k in KEYS]), _values, max_size=4))
def test_loader_never_crashes_or_yields_nan(flat):
    """Any value for any key: either a valid scene with finite numbers, or a ParameterError."""
    try:
        s = Scene(**{})  if not flat else Scene({}, **flat)
    except ParameterError:
        return
    for k in KEYS_BY_NAME:
        v = s[k]
        if isinstance(v, float):
            assert math.isfinite(v), k
