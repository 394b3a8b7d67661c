"""Lens fitting: catalogue parsing, weights, the ranking formula, the report.

The ranking is checked against hand-computed scores; the report end to end with a cheap case
function and, for real, with the shipped catalogue on the rigid eye (the lens solver only).
"""
from __future__ import annotations

import math
import os
import shutil
import textwrap
from pathlib import Path

import numpy as np
import pytest

from eyelens import folders
from eyelens.errors import ParameterError
from eyelens.fit import (CRITERIA, catalogue_from_dict, eye_scene, fit, fit_sweep, load_catalogue,
                         parse_weights, rank)
from eyelens.result import Result
from eyelens.scene import Scene
from eyelens.units import name_of

ROOT = Path(__file__).resolve().parents[1]
CATALOGUE = ROOT / "scenes" / "catalogues" / "paper_and_custom.toml"


def fake_fit_case(scene: Scene) -> Result:
    """Criteria that grow with E_lens * tau, so the ranking order is known: softer and thinner first."""
    k = scene["lens.E"] * scene["lens.thickness.tau"] / 100
    s = np.linspace(0, scene["lens.R_lens"], 50)
    r = np.linspace(0, 1.2, 60)
    summary = {"converged": True, "iterations": 4, "S_eff_max": 2e-5 * k, "p_min": -4e-5 * k,
               "p_max": 3e-5 * k, "p_edge": 2.5e-5 * k, "un_max_outward_limbus": 1e-5 * k,
               "un_max_inward_center": 2e-5 * k}
    return Result(scene=scene.to_dict(), summary=summary,
                  lens={"s": s, "R": 1.01 * s, "p": -4e-5 * k * np.sin(4 * s)},
                  surface={"r": r, "u_n": -2e-5 * k * np.cos(5 * r)})


# -- catalogue and weights -------------------------------------------------------------------
def test_shipped_catalogue_has_the_paper_lenses_and_custom_designs():
    cat = load_catalogue(CATALOGUE)
    names = [c.name for c in cat.lenses]
    assert names[:3] == ["paper_flat", "paper_average", "paper_steep"]
    assert len(names) - 3 >= 5
    sw = fit_sweep(eye_scene("average"), cat)
    for case in sw.cases[3:]:  # the ranges the custom designs are asked to span
        s = Scene(case.scene)
        assert 0.80 <= s.lens_shape().K <= 0.95 and 0.65 <= s["lens.R_lens"] <= 0.75
        assert 0.2 <= s["lens.E"] <= 1.5
        assert s["lens.thickness.profile"] == "paper" or 70 <= s["lens.thickness.tau"] <= 150


def test_fit_scene_replaces_the_eye_scenes_lens():
    eye = Scene({"eye": {"shape": "flat_cornea", "E": 0.5}, "lens": {"E": 3.0, "R_lens": 0.72}})
    cat = catalogue_from_dict({"lenses": {"a": {"shape": "steep"}}})
    s = Scene(fit_sweep(eye, cat).cases[0].scene)
    assert s["eye.shape"] == "flat_cornea" and s["eye.E"] == 0.5
    assert s["lens.shape"] == "steep" and s["lens.E"] == Scene()["lens.E"] and s["lens.R_lens"] == 0.7


@pytest.mark.parametrize("data, names", [
    ({"lenses": {"a": {"EE": 0.1}}}, ["lenses.a.EE", "not a lens key"]),
    ({"lenses": {"a": {"eye": {"E": 0.1}}}}, ["lenses.a.eye.E"]),
    ({"lenses": {"a": {"E": -1.0}}}, ["lenses.a", "lens.E = -1.0"]),
    ({"lenses": {}}, ["no lenses"]),
    ({"lense": {"a": {}}}, ["unknown entry 'lense'"]),
    ({"lenses": {"a": {"E": 0.2}}, "weights": {"S_eff": 1}}, ["unknown criterion 'S_eff'"]),
    ({"lenses": {"a": {"E": 0.2}, "b": {"E": 0.2}}}, ["'a' and 'b' are the same lens"]),
])
def test_bad_catalogues_name_the_entry(data, names):
    with pytest.raises(ParameterError) as e:
        fit_sweep(eye_scene("average"), catalogue_from_dict(data))
    for n in names:
        assert n in str(e.value)


def test_the_catalogue_size_is_bounded_before_any_scene_is_built(monkeypatch):
    lenses = {f"l{i}": {"E": 0.1 + 0.01 * i} for i in range(4)}
    monkeypatch.setenv("EYELENS_MAX_CASES", "3")
    with pytest.raises(ParameterError, match=r"catalogue: 4 cases \(one per lens\) exceed the limit of 3 \(EYELENS_MAX_CASES\)"):
        fit_sweep(eye_scene("average"), catalogue_from_dict({"lenses": lenses}))
    assert len(fit_sweep(eye_scene("average"), catalogue_from_dict({"lenses": lenses, "max_cases": 4})).cases) == 4
    with pytest.raises(ParameterError, match=r"limit of 2 \(--max-cases\)"):
        fit_sweep(eye_scene("average"), catalogue_from_dict({"lenses": lenses, "max_cases": 4}), max_cases=2)


def test_weights():
    assert parse_weights("S_eff_max=2, p_edge=0") == {"S_eff_max": 2.0, "p_edge": 0.0}
    for bad, msg in (("S=1", "unknown criterion 'S'"), ("p_edge=-1", ">= 0"), ("p_edge", "NAME=WEIGHT"),
                     ("p_edge=x", "must be a number")):
        with pytest.raises(ParameterError, match=msg):
            parse_weights(bad)
    with pytest.raises(ParameterError, match="eye preset"):
        eye_scene("no_such_eye")


# -- ranking ---------------------------------------------------------------------------------
def _row(name, status="ok", **v):
    return {"lens": name, "status": status, **v}


def test_score_is_the_weighted_mean_of_values_over_the_best():
    rows = [_row("a", S_eff_max=1e-4, p_abs_max=4e-5, p_edge=-1e-5),
            _row("b", S_eff_max=2e-4, p_abs_max=2e-5, p_edge=3e-5),
            _row("c", S_eff_max=3e-4, p_abs_max=8e-5, p_edge=2e-5),
            _row("d", status="failed")]
    w = {"S_eff_max": 3.0, "p_abs_max": 1.0, "p_edge": 0.0}
    ranked, used, notes = rank(rows, w)
    assert used == {"S_eff_max": 3.0, "p_abs_max": 1.0} and not notes  # weight 0 drops p_edge
    # a: (3*1 + 1*2)/4 = 1.25; b: (3*2 + 1*1)/4 = 1.75; c: (3*3 + 1*4)/4 = 3.25; d is not ranked.
    assert [r.name for r in ranked] == ["a", "b", "c"]
    for r, expect in zip(ranked, (1.25, 1.75, 3.25)):
        assert r.score == pytest.approx(expect, rel=1e-14)  # exact ratios up to rounding
    assert ranked[0].values["p_edge"] == 1e-5  # a magnitude


def test_best_in_everything_scores_one_and_floors_cap_tiny_values():
    rows = [_row("zero", un_max_outward_limbus=-3e-6, un_max_inward_center=1e-12),
            _row("small", un_max_outward_limbus=2e-7, un_max_inward_center=4e-7)]
    ranked, _, _ = rank(rows, {"un_max_outward_limbus": 1.0, "un_max_inward_center": 1.0})
    floor = CRITERIA["un_max_inward_center"].floor
    assert ranked[0].name == "zero" and ranked[0].score == 1.0
    # No outward displacement counts as 0 and values below the floor as the floor.
    assert ranked[1].score == pytest.approx((2e-7 / floor + 4e-7 / floor) / 2, rel=1e-14)


def test_criteria_missing_on_the_rigid_eye_are_dropped_and_said_so():
    rows = [_row("a", p_abs_max=4e-5, p_edge=1e-5), _row("b", p_abs_max=2e-5, p_edge=2e-5)]
    ranked, used, notes = rank(rows, {k: 1.0 for k in CRITERIA})
    assert set(used) == {"p_abs_max", "p_edge"}
    assert len(notes) == 3 and all("rigid eye" in n for n in notes)
    assert [r.score for r in ranked] == [pytest.approx(1.5, rel=1e-14)] * 2  # (2 + 1)/2 and (1 + 2)/2
    with pytest.raises(ParameterError, match="no criterion"):
        rank(rows, {"S_eff_max": 1.0})


# -- the report ------------------------------------------------------------------------------
def test_fit_writes_a_ranked_report(tmp_path):
    rep = fit("average", CATALOGUE, tmp_path / "fit", case_fn=fake_fit_case, workers=0, progress=False,
              weights="p_edge=2")
    cat = load_catalogue(CATALOGUE)
    assert len(rep.ranked) == len(cat.lenses) and not rep.unranked
    scenes = {c.params["lens"]: Scene(c.scene) for c in fit_sweep(eye_scene("average"), cat).cases}
    k = {n: s["lens.E"] * s["lens.thickness.tau"] for n, s in scenes.items()}
    assert [r.name for r in rep.ranked] == sorted(k, key=lambda n: (k[n], n))  # every criterion grows with k
    best = rep.ranked[0]
    assert best.score == 1.0 and rep.weights["p_edge"] == 2.0
    text = rep.report.read_text()
    for c in cat.lenses:
        assert f"`{c.name}`" in text
    for must in ("## Ranking", "## Criteria and weights", "max(v, f) / max(best, f)", "axisymmetric",
                 "tear film", "eyelid", "conforms fully", "fit_criteria.png", "fit_profiles.png"):
        assert must in text
    report = tmp_path / "fit" / "report"
    assert rep.report == report / "report.md"
    for png in ("fit_criteria.png", "fit_profiles.png"):
        assert (report / png).stat().st_size > 10_000
    assert folders.verify(report) is None and folders.read_manifest(report)["kind"] == "fit-report"
    lines = (report / "ranking.csv").read_text().splitlines()
    assert len(lines) == 1 + len(cat.lenses) and lines[1].startswith(f"1,{best.name},")
    # ranking.csv in the model's units, named; report.md in µm and Pa (mmHg), as people read them
    assert lines[0].split(",")[:8] == ["rank", "lens", "score", "S_eff_max_MPa", "p_abs_max_MPa",
                                       "un_max_outward_limbus_cm", "un_max_inward_center_cm", "p_edge_MPa"]
    head = next(line for line in text.splitlines() if line.startswith("| rank |"))
    assert "| p_edge [Pa (mmHg)] |" in head and "| un_max_inward_center [µm] |" in head and "MPa" not in head
    p_edge = best.values["p_edge"] * 1e6  # Pa
    assert f"| {p_edge:#.4g} ({p_edge / 133.322387415:#.2g}) (best) |" in text
    # The peak |p| and where it acts come from the lens profile.
    s = np.linspace(0, 0.7, 50)
    assert best.row["R_p_abs_max"] == pytest.approx(1.01 * s[np.argmax(np.abs(np.sin(4 * s)))], rel=1e-14)


def test_a_changed_catalogue_is_refused_unless_extended(tmp_path):
    lenses = {"soft": {"E": 0.1}, "mid": {"E": 0.3}, "stiff": {"E": 1.0}}
    out = tmp_path / "fit"
    fit("average", catalogue_from_dict({"lenses": lenses}), out, case_fn=fake_fit_case, workers=0, progress=False)
    changed = catalogue_from_dict({"lenses": {**lenses, "mid": {"E": 0.4}}})
    with pytest.raises(ParameterError, match=r"holds another sweep \(3 cases there, 3 here, 2 of them the same scene\)"):
        fit("average", changed, out, case_fn=fake_fit_case, workers=0, progress=False)
    rep = fit("average", changed, out, case_fn=fake_fit_case, workers=0, progress=False, extend=True)
    assert [r.name for r in rep.ranked] == ["soft", "mid", "stiff"]
    assert rep.ranked[1].row["S_eff_max"] == pytest.approx(2e-5 * 0.4, rel=1e-12)  # the new mid lens


def _files(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def _snapshot(path: Path):
    return path.read_bytes() if path.is_file() else {**_files(path), "mtime": path.stat().st_mtime_ns}


def _remove(path: Path):
    if path.is_dir():
        shutil.rmtree(path)
    elif path.exists():
        path.unlink()


def test_the_report_is_committed_as_one_unit(tmp_path, monkeypatch):
    """report.md, ranking.csv and the figures are one committed folder: a report that fails
    half-way (here: in its second figure) leaves the old report whole, and no staging folder."""
    import eyelens.plots.fit as plots_fit

    out = tmp_path / "fit"
    fit("average", CATALOGUE, out, case_fn=fake_fit_case, workers=0, progress=False)
    old = _files(out / "report")
    assert set(old) == {"report.md", "ranking.csv", "fit_criteria.png", "fit_profiles.png", "manifest.json"}

    def broken(*a, **k):
        raise RuntimeError("killed while drawing")
    monkeypatch.setattr(plots_fit, "fit_profiles_figure", broken)
    with pytest.raises(RuntimeError, match="killed while drawing"):
        fit("average", CATALOGUE, out, case_fn=fake_fit_case, workers=0, progress=False, weights="p_edge=5")
    assert _files(out / "report") == old
    assert not [p.name for p in out.iterdir() if ".stage-" in p.name]
    monkeypatch.undo()
    fit("average", CATALOGUE, out, case_fn=fake_fit_case, workers=0, progress=False, weights="p_edge=5")
    new = _files(out / "report")
    assert new["ranking.csv"] != old["ranking.csv"] and folders.verify(out / "report") is None


def test_a_report_folder_eyelens_fit_did_not_write_is_refused_before_any_lens_runs(tmp_path, capsys):
    from eyelens.cli import main

    lenses = {"soft": {"E": 0.1}, "stiff": {"E": 1.0}}
    more = catalogue_from_dict({"lenses": {**lenses, "mid": {"E": 0.3}}})
    out = tmp_path / "fit"
    fit("average", catalogue_from_dict({"lenses": lenses}), out, case_fn=fake_fit_case, workers=0, progress=False)
    (out / "report.md").write_text("my notes")  # where an older eyelens wrote its report: left alone
    mid = next(c.id for c in fit_sweep(eye_scene("average"), more).cases if c.params["lens"] == "mid")
    Result(scene={}, summary={}).save(tmp_path / "result")  # an eyelens folder, but not a fit report
    for kind in ("user folder", "file", "other eyelens folder"):
        _remove(out / "report")
        if kind == "user folder":
            (out / "report").mkdir()
            (out / "report" / "mine.txt").write_text("mine")
        elif kind == "file":
            (out / "report").write_text("mine")
        else:
            shutil.copytree(tmp_path / "result", out / "report")
        before = _snapshot(out / "report")
        with pytest.raises(ParameterError, match="is not a report of eyelens fit: refused"):
            fit("average", more, out, case_fn=fake_fit_case, workers=0, progress=False, extend=True)
        assert not (out / "cases" / mid).exists(), kind  # refused before the new lens ran
        assert _snapshot(out / "report") == before, kind
    catalogue = tmp_path / "more.toml"
    catalogue.write_text('[lenses.soft]\nE = 0.1\n[lenses.stiff]\nE = 1.0\n[lenses.mid]\nE = 0.3\n')
    capsys.readouterr()
    assert main(["fit", "--eye", "average", "--lenses", str(catalogue), "--out", str(out), "--extend",
                 "--workers", "0"]) == 2  # the command line refuses it too, in one line, before the banner
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("eyelens: error: ") and "not a report of eyelens fit" in err[0]
    _remove(out / "report")
    (out / "report").mkdir()  # an empty folder is taken
    rep = fit("average", more, out, case_fn=fake_fit_case, workers=0, progress=False, extend=True)
    assert [r.name for r in rep.ranked] == ["soft", "mid", "stiff"] and (out / "report" / "report.md").exists()
    assert (out / "report.md").read_text() == "my notes"


def _ranking(out: Path) -> dict[str, dict]:
    lines = (out / "report" / "ranking.csv").read_text().splitlines()
    head = [name_of(h) for h in lines[0].split(",")]  # p_abs_max_MPa -> p_abs_max
    return {r[1]: {k: float(v) if v else None for k, v in zip(head, r) if k not in ("lens",)}
            for r in (line.split(",") for line in lines[1:])}


@pytest.mark.parametrize("model", ["rigid", "elastic"])
def test_fit_cli_every_catalogue_lens_conforms(tmp_path, model):
    from eyelens.cli import main

    out = tmp_path / "fit"
    code = main(["fit", "--eye", "average", "--lenses", str(CATALOGUE), "--out", str(out),
                 "--set", f"eye.model={model}", "--workers", "2"])
    assert code == 0
    text = (out / "report" / "report.md").read_text()
    assert "## Not ranked" not in text  # every lens conformed and converged
    assert ("rigid eye has no FE solution" in text) == (model == "rigid")
    rows = _ranking(out)
    assert len(rows) == len(load_catalogue(CATALOGUE).lenses)
    for r in rows.values():
        # Discussion: suction pressures of soft lenses lie in [0.04, 4]e-3 MPa at most, and the
        # paper's lenses at E = 1/2 reach about 4e-5 MPa; a factor 2 either way is still that order.
        assert 2e-5 < r["p_abs_max"] < 4e-3
    if model == "elastic":
        for r in rows.values():  # Conclusions: max effective stress from 0.02e-3 to 2e-3 MPa
            assert 1e-5 < r["S_eff_max"] < 2e-3
        # "A steeper contact lens resulted in a reduction of the ocular displacement at the
        # center of the eye": flat > average > steep.
        c = [rows[f"paper_{s}"]["un_max_inward_center"] for s in ("flat", "average", "steep")]
        assert c[0] > c[1] > c[2]
        assert rows["paper_average"]["un_max_inward_center"] < 0.6e-4  # "less than 0.6 um" [cm]
