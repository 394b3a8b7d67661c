"""`eyelens geometry SCENE` draws that scene (its eye, lens, thickness), in true position; the
sweep plots carry units and go log-log where a power law can show. Read from the artists."""
from __future__ import annotations

import numpy as np
import pytest

from eyelens import cli, units
from eyelens.plots import geometry as pg, sweep as ps
from eyelens.scene import Scene


@pytest.fixture
def drawn(monkeypatch, tmp_path):
    """Run `eyelens geometry` with --set pairs; return its figures by file name."""
    figs = {}

    def keep(fig, path):
        figs[path.name] = fig
        return path
    monkeypatch.setattr(pg, "_save", keep)

    def run(*sets):
        figs.clear()
        args = ["geometry", "--overwrite", "--out", str(tmp_path / "g"), "--set", "mesh.size=0.03"]
        assert cli.main(args + [x for s in sets for x in ("--set", s)]) == 0
        return dict(figs)
    return run


def _line(fig, gid):
    return next(line for ax in fig.axes for line in ax.get_lines() if line.get_gid() == gid)


def test_thickness_drawn_is_the_scenes(drawn):
    tau = _line(drawn("lens.thickness.tau=50")["thickness.png"], "tau")
    assert np.all(tau.get_ydata() == 50.0)
    paper = _line(drawn('lens.thickness.profile="paper"')["thickness.png"], "tau")
    assert np.ptp(paper.get_ydata()) > 100  # the varying profile: 35 µm to ~270 µm


def test_eye_and_lens_drawn_are_the_scenes_in_true_position(drawn):
    for shape in ("average", "steep_cornea"):
        figs = drawn(f'eye.shape="{shape}"', "lens.K=0.8")
        assert sorted(figs) == ["eye_geometry.png", "mesh.png", "modulus.png", "thickness.png"]
        fig = figs["eye_geometry.png"]
        geo = Scene({"eye": {"shape": shape}, "lens": {"K": 0.8}}).geometry
        ax_a = fig.axes[0]
        eye_line = ax_a.get_lines()[0]
        r, z = eye_line.get_data()
        np.testing.assert_array_equal(z, geo.eye.h(r))  # no vertical shift
        assert ax_a.get_aspect() == 1.0 and fig.axes[1].get_aspect() == 1.0
        clearance = _line(fig, "clearance")
        rr, c = clearance.get_data()
        np.testing.assert_allclose(c, (geo.lens.g(rr) - geo.eye.h(rr)) * 1e4, rtol=1e-12)
        assert "K = 0.8 cm" in fig.axes[1].get_legend().get_texts()[1].get_text()


def test_a_changed_eye_shape_changes_the_geometry_drawn(drawn):
    a = drawn('eye.shape="average"')["eye_geometry.png"].axes[0].get_lines()[0].get_ydata()
    b = drawn('eye.shape="flat_sclera"')["eye_geometry.png"].axes[0].get_lines()[0].get_ydata()
    assert np.abs(a - b).max() > 0.1  # cm: the flat sclera drops far less at R_eye


def test_modulus_figure_uses_the_scenes_heterogeneous_keys(drawn, monkeypatch):
    seen = []
    monkeypatch.setattr(pg, "_draw_modulus", lambda ax, E, *a: seen.append(E) or ax.imshow(np.ones((2, 2))))
    drawn("eye.heterogeneous.E_cornea=0.3")
    assert seen and all(E.E_cornea == 0.3 for E in seen)


# -- sweep plots -------------------------------------------------------------------------------------
def _sweep_axes(monkeypatch, tmp_path, values, outputs):
    figs = []
    save = ps.save
    monkeypatch.setattr(ps, "save", lambda fig, path, **kw: figs.append(fig) or save(fig, path, **kw))
    meta = {"params": ["lens.E"], "cases": [{"params": {"lens.E": v}} for v in values]}
    rows = [{"lens.E": v, **{k: f(v) for k, f in outputs.items()}} for v in values]
    ps.plot_sweep(meta, rows, tmp_path, outputs=list(outputs))
    return {ax.get_ylabel(): ax for ax in figs[0].axes if ax.get_ylabel()}


def test_sweep_axes_carry_units_and_log_log_for_a_power_law(monkeypatch, tmp_path):
    axes = _sweep_axes(monkeypatch, tmp_path, [0.1, 0.3, 1.0, 3.0, 10.0],
                       {"S_eff_max": lambda e: 4e-5 * e ** 0.8, "p_min": lambda e: -3e-5 * e,
                        "un_max_inward_center": lambda e: 5e-5 * (1 + 0.01 * e)})
    s = axes["max effective stress [Pa]"]
    assert s.get_xscale() == "log" and s.get_yscale() == "log" and s.get_xlabel() == "lens.E [MPa]"
    np.testing.assert_allclose(s.get_lines()[0].get_ydata(), 40 * np.array([0.1, 0.3, 1, 3, 10]) ** 0.8)
    assert axes["min p [Pa]"].get_yscale() == "linear"  # negative
    label = units.QUANTITIES["un_max_inward_center"].label  # the label's owner spells it
    assert axes[f"{label} [µm]"].get_yscale() == "linear"  # spans < a decade


def test_sweep_axes_stay_linear_below_a_decade(monkeypatch, tmp_path):
    axes = _sweep_axes(monkeypatch, tmp_path, [0.2, 0.5, 1.0], {"S_eff_max": lambda e: 1e-5 * e})
    ax = axes["max effective stress [Pa]"]
    assert ax.get_xscale() == "linear" and ax.get_yscale() == "linear"
