"""The figures of one result: what they draw (read from the artists, not the pixels), their
units, and that drawing them leaves the user's matplotlib backend alone."""
from __future__ import annotations

import subprocess
import sys
import textwrap

import matplotlib.tri as mtri
from matplotlib.lines import Line2D
import numpy as np
import pytest

import eyelens
from eyelens import units
from eyelens.plots import deformed, results
from eyelens.plots.raster import Raster, sub_triangles
from eyelens.plots.style import stress_unit


@pytest.fixture(scope="module")
def result():
    return eyelens.solve({"accuracy": "fast"})  # 233 vertices: every field and the strip, in ~0.1 s


def capture(monkeypatch, module):
    """The figures ``module`` saves, kept (still written) for their artists to be read."""
    figs, save = [], module.save

    def keep(fig, path, **kw):
        figs.append(fig)
        return save(fig, path, **kw)
    monkeypatch.setattr(module, "save", keep)
    return figs


def _images(fig):
    return [im for ax in fig.axes for im in ax.get_images()]


def test_backend_and_pyplot_untouched_by_importing_and_drawing(tmp_path):
    code = textwrap.dedent(f"""
        import importlib, pkgutil, sys
        import matplotlib
        matplotlib.use("svg")  # the user's choice, not Agg
        before, rc = matplotlib.get_backend(), dict(matplotlib.rcParams)
        import eyelens, eyelens.plots
        for m in pkgutil.walk_packages(eyelens.plots.__path__, "eyelens.plots."):
            importlib.import_module(m.name)
        from eyelens.plots.results import write_run_figures
        from eyelens.plots.geometry import eye_geometry_figure
        from eyelens.plots.sweep import plot_sweep
        paths = write_run_figures(eyelens.solve({{"accuracy": "fast"}}), {str(tmp_path)!r})
        paths.append(eye_geometry_figure({str(tmp_path / "g.png")!r}))
        meta = {{"params": ["lens.E"], "cases": [{{"params": {{"lens.E": e}}}} for e in (0.1, 1.0, 10.0)]}}
        paths += plot_sweep(meta, [{{"lens.E": e, "p_max": e}} for e in (0.1, 1.0, 10.0)], {str(tmp_path)!r})
        assert all(p.read_bytes()[:4] == b"\\x89PNG" for p in paths), paths
        assert matplotlib.get_backend() == before, matplotlib.get_backend()
        assert dict(matplotlib.rcParams) == rc
        assert "matplotlib.pyplot" not in sys.modules
        print(len(paths))
    """)
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert int(p.stdout) == 5  # standard, stresses, deformed, eye_geometry, one sweep figure


def test_standard_figure_states_units_scene_edge_and_sign(result, tmp_path, monkeypatch):
    figs = capture(monkeypatch, results)
    results.standard_figure(result, tmp_path / "s.png")
    fig = figs[0]
    caption = " ".join(t.get_text() for t in fig.texts)
    assert "E_lens/E_eye = 0.5" in caption and "τ = 100 µm" in caption and "eye average" in caption
    ax_a, ax_b, ax_c = fig.axes[:3]
    assert ax_b.get_ylabel() == "p [Pa]"
    p_line = ax_b.get_lines()[0]
    np.testing.assert_array_equal(p_line.get_ydata(), units.pa(result.lens["p"]))
    # the tick labels read as the values (no "1e-5" or "+30" above the axis), inside the view
    labels = [t for t in ax_b.texts if t.get_gid() == "yticklabel"]
    ticks = next(c for c in ax_b.get_children() if isinstance(c, Line2D) and c.get_gid() == "ytick")
    assert len(labels) >= 3
    np.testing.assert_array_equal([float(t.get_text().replace("\u2212", "-")) for t in labels], ticks.get_ydata())
    edge = [line.get_xdata()[0] for line in ax_c.get_lines() if line.get_linestyle() == "--"
            and np.ptp(line.get_xdata()) == 0]
    assert result.summary["R_lens_edge"] in edge
    assert "u_n < 0: inward" in ax_c.get_ylabel()
    assert len(_images(fig)) == 3


def test_stresses_figure_has_one_symmetric_scale_per_component(result, tmp_path, monkeypatch):
    figs = capture(monkeypatch, results)
    results.stresses_figure(result, tmp_path / "t.png")
    images = _images(figs[0])
    assert len(images) == 6  # 4 fields, 2 strip panels
    unit, f = stress_unit(result.fields["S"])
    assert unit == "Pa"  # the baseline's stresses are tens of Pa
    for i, im in enumerate(images[:4]):
        lim = np.abs(result.fields["S"][:, i]).max() * f
        assert im.get_clim() == pytest.approx((-lim, lim), rel=1e-12)
    assert len({im.get_clim() for im in images[:4]}) == 4
    strip_tn, strip_eff = images[4:]
    assert strip_tn.get_interpolation() == "bilinear"  # no flat cells: the banding of the strip grid
    assert strip_eff.get_clim()[0] == 0.0
    assert max(strip_tn.get_extent()[2:]) == pytest.approx(units.um(result.strip["d"][-1]))
    assert "µm" in strip_tn.axes.get_ylabel()


def test_stress_unit_switches_to_kpa_from_1000_pa():
    assert stress_unit(np.array([-9.99e-4]))[0] == "Pa"
    assert stress_unit(np.array([1e-3])) == ("kPa", 1e3)


def test_raster_samples_the_linear_interpolant_of_the_sub_triangles(result):
    f = result.fields
    ras = Raster.of(f)
    tri = mtri.Triangulation(f["points"][:, 0], f["points"][:, 1], sub_triangles(f["triangles"]))
    v = f["u_n"]
    r0, r1, z0, z1 = ras.extent
    nz, nr = ras.shape
    R, Z = np.meshgrid(r0 + (r1 - r0) / nr * (np.arange(nr) + 0.5), z0 + (z1 - z0) / nz * (np.arange(nz) + 0.5))
    ref = mtri.LinearTriInterpolator(tri, v)(R, Z)
    got = ras.sample(v)
    # pixel centres exactly on an outer edge may fall either way in the two point locations
    assert (ref.mask != got.mask).mean() < 1e-3
    both = ~ref.mask & ~got.mask
    np.testing.assert_allclose(got[both], ref[both], rtol=0, atol=1e-12 * np.abs(v).max())  # rounding only
    lin = 2.0 * f["points"][:, 0] - 3.0 * f["points"][:, 1]
    np.testing.assert_allclose(ras.sample(lin)[~got.mask], (2.0 * R - 3.0 * Z)[~got.mask], atol=1e-12)


def test_deformed_figure_states_its_factor_and_puts_the_lens_on_the_eye(result, tmp_path, monkeypatch):
    figs = capture(monkeypatch, deformed)
    deformed.deformed_figure(result, tmp_path / "d.png")
    fig = figs[0]
    factor = deformed.exaggeration(result.summary["u_max"], 1.2)
    assert factor >= 100 and f"× {factor:g}" in fig.get_suptitle()
    ax = fig.axes[0]
    eye_line = next(line for line in ax.get_lines() if line.get_label().startswith("deformed eye"))
    lens_poly = next(c for c in ax.collections if c.get_label().startswith("deformed lens"))
    post = lens_poly.get_paths()[0].vertices[: len(result.lens["s"])]
    np.testing.assert_allclose(post[:, 1], np.interp(post[:, 0], *eye_line.get_data()), atol=1e-12)
    assert post[-1, 0] == pytest.approx(result.summary["R_lens_edge"])


@pytest.mark.parametrize("u, size, want", [(0.54e-4, 1.2, 500.0), (1e-6, 1.0, 20000.0), (0.1, 1.2, 1.0),
                                           (0.0, 1.2, 1.0), (float("nan"), 1.2, 1.0)])
def test_exaggeration_is_round_and_makes_the_largest_displacement_visible(u, size, want):
    f = deformed.exaggeration(u, size)
    assert f == want
    if want > 1:
        assert 0.4 * deformed.VISIBLE * size <= f * u <= deformed.VISIBLE * size  # a 1-2-5 step below


def test_run_writes_the_deformed_figure(result, tmp_path):
    names = [p.name for p in results.write_run_figures(result, tmp_path)]
    assert names == ["standard.png", "stresses.png", "deformed.png"]


def test_run_figures_follow_what_the_result_holds(tmp_path):
    rigid = eyelens.solve({"eye": {"model": "rigid"}})  # no eye fields, no surface displacement
    assert [p.name for p in results.write_run_figures(rigid, tmp_path)] == ["standard.png"]


def test_zero_lines_are_matplotlibs_contour_of_the_same_grid(result, tmp_path, monkeypatch):
    from matplotlib.figure import Figure

    ras = Raster.of(result.fields)
    img = ras.sample(result.fields["u_n"])
    assert img.min() < 0 < img.max()  # the baseline's u_n changes sign: there is a line to compare
    r0, r1, z0, z1 = ras.extent
    nz, nr = ras.shape
    rr, zz = r0 + (r1 - r0) / nr * (np.arange(nr) + 0.5), z0 + (z1 - z0) / nz * (np.arange(nz) + 0.5)
    ref = Figure().subplots().contour(rr, zz, img, levels=[0.0]).get_paths()[0]
    got = ras.zero_lines(img)
    # the same generator and options: the same vertices, to rounding in the last bits (matplotlib
    # converts the coordinates on its way to contourpy; 1e-12 cm is ~1e-10 of a pixel)
    np.testing.assert_allclose(np.concatenate([p.vertices for p in got]), ref.vertices, rtol=0, atol=1e-12)
    figs = capture(monkeypatch, results)
    results.standard_figure(result, tmp_path / "s.png", ras)
    drawn = [c for ax in figs[0].axes[3:] for c in ax.collections if c.get_gid() == "zero"]
    assert len(drawn) == 3 and all(c.get_paths() for c in drawn)  # u_r, u_z, u_n all change sign


def test_field_panels_keep_their_frame_and_draw_their_own_ticks(result, tmp_path, monkeypatch):
    figs = capture(monkeypatch, results)
    results.stresses_figure(result, tmp_path / "t.png")  # saved: every artist has its final place
    for ax in figs[0].axes:
        box = ax.get_window_extent()
        # matplotlib sets a spine's position when it builds the first Tick; these axes build none,
        # so a spine left unset would be drawn in data coordinates (x = 1 cm), not on the frame
        right = ax.spines.right.get_transform().transform(ax.spines.right.get_path().vertices)
        assert np.allclose(right[:, 0], box.x1)
        assert ax.xaxis.majorTicks == [] and ax.yaxis.minorTicks == []  # no Tick objects built
        for name, axis in (("x", ax.xaxis), ("y", ax.yaxis)):
            marks = [c for c in ax.get_children() if isinstance(c, Line2D) and c.get_gid() == name + "tick"]
            labels = [t.get_text() for t in ax.texts if t.get_gid() == name + "ticklabel"]
            lo, hi = sorted(axis.get_view_interval())
            locs = marks[0].get_xdata() if name == "x" else marks[0].get_ydata()
            eps = 1e-9 * (hi - lo)  # an end tick may be rounded past the view: 1.2000000000000002
            assert 3 <= len(labels) == len(locs) <= 5 and all(lo - eps <= v <= hi + eps for v in locs)
