"""The command line from any folder: --version, python -m eyelens, shipped scenes by name,
scene --list, scene --check by kind, paper --only's names. The subprocesses run in a temporary
folder outside the checkout, so nothing is found through the working directory."""
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import eyelens
from eyelens import cli, scene_files
from eyelens._version import __version__
from eyelens.errors import ParameterError
from eyelens.paper import SCENARIOS
from eyelens.scene import scenes_dir

PACKAGE = Path(eyelens.__file__).resolve().parent  # the checkout's or the installed one
ROOT = Path(__file__).resolve().parents[1]  # the checkout: docs/ and scenes/
RIGID = ["--quiet", "--accuracy", "fast", "--set", "eye.model=rigid", "--set", "output.figures=false"]


def _eyelens(*args, cwd, path=PACKAGE.parent):
    env = {**os.environ, "PYTHONPATH": str(path), "MPLBACKEND": "Agg"}
    return subprocess.run([sys.executable, "-m", "eyelens", *args], capture_output=True, text=True, cwd=cwd,
                          env=env, timeout=120)


def _one_line_error(p, *fragments):
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2 and len(lines) == 1 and lines[0].startswith("eyelens: error: "), p.stderr
    for f in fragments:
        assert f in lines[0], (f, lines[0])
    return lines[0]


def test_version_names_the_package_version_and_the_core_commit(tmp_path):
    p = _eyelens("--version", cwd=tmp_path)
    assert p.returncode == 0 and p.stdout.startswith(f"eyelens {__version__}"), p
    commit = eyelens._core.build_info()["git_commit"]
    assert (commit[:12] in p.stdout) == bool(commit), p.stdout
    assert p.stdout.strip() == cli.version_text()


def test_python_dash_m_eyelens_is_the_command(tmp_path):
    p = _eyelens("scene", cwd=tmp_path)
    assert p.returncode == 0 and p.stdout == (ROOT / "docs" / "scene.md").read_text()
    p = _eyelens(cwd=tmp_path)  # no command: argparse's usage, as `eyelens` alone gives
    assert p.returncode == 2 and "usage: eyelens" in p.stderr


def test_run_and_sweep_take_shipped_names_from_any_folder(tmp_path):
    p = _eyelens("run", "baseline", *RIGID, "--set", "lens.base_curve_mm=8.4", "--out", "o", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    scene = json.loads((tmp_path / "o" / "summary.json").read_text())["scene"]
    assert scene["accuracy"] == "fast" and scene["lens"]["K"] == 0.84  # the key an alias sets is recorded
    assert "base_curve_mm" not in json.dumps(scene)
    p = _eyelens("sweep", "sweeps/rigid_E_lens.toml", "--workers", "0", cwd=tmp_path)  # .toml optional
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "out" / "sweeps" / "rigid_E_lens" / "table.csv").is_file()


def test_fit_takes_a_shipped_eye_scene_and_catalogue_by_name(tmp_path):
    p = _eyelens("fit", "--eye", "paper/heterogeneous", "--lenses", "catalogues/paper_and_custom", "--set",
                 "eye.model=rigid", "--set", "eye.E=0.2", "--workers", "0", "--out", "f", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert json.loads((tmp_path / "f" / "sweep.json").read_text())["base"]["eye"]["limbus"] == "paper"  # that scene's


def test_a_path_that_exists_wins_over_a_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert cli.load_scene("baseline", [])["lens.E"] == 0.1  # the shipped one
    (tmp_path / "baseline").write_text("[lens]\nE = 0.4\n")
    assert cli.load_scene("baseline", [])["lens.E"] == 0.4
    assert scene_files.find("baseline.toml") == scenes_dir() / "baseline.toml"
    assert scene_files.find("paper/heterogeneous") == scenes_dir() / "paper" / "heterogeneous.toml"


def test_an_unknown_name_lists_the_shipped_files_of_its_kind(tmp_path):
    line = _one_line_error(_eyelens("run", "basline", cwd=tmp_path), "scene file 'basline' does not exist",
                           "baseline, paper/baseline, paper/heterogeneous, paper/varying_thickness")
    assert "sweeps/" not in line  # a run lists scenes only
    _one_line_error(_eyelens("sweep", "sweeps/E_len", cwd=tmp_path), "sweeps/E_lens, sweeps/lens_design")
    _one_line_error(_eyelens("scene", "--check", "nope", cwd=tmp_path), "baseline", "sweeps/E_lens",
                    "catalogues/paper_and_custom")


@pytest.mark.parametrize("args, fragment", [
    (["run", "sweeps/E_lens"], "is a sweep file, not a scene file; use it with `eyelens sweep`"),
    (["sweep", "baseline"], "is a scene file, not a sweep file; use it with `eyelens run`"),
    (["fit", "--eye", "average", "--lenses", "sweeps/shapes"], "is a sweep file, not a catalogue file"),
])
def test_a_file_of_another_kind_is_named_as_such(tmp_path, args, fragment):
    _one_line_error(_eyelens(*args, cwd=tmp_path), fragment)


def test_scene_list_names_every_shipped_file_with_its_kind_and_description(tmp_path):
    p = _eyelens("scene", "--list", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    rows = {line.split()[0]: line.split()[1] for line in p.stdout.splitlines()[1:]}
    assert rows == {n: k for n, (k, _) in scene_files.listing().items()}
    assert rows["baseline"] == "scene" and rows["sweeps/E_lens"] == "sweep"
    assert rows["catalogues/paper_and_custom"] == "catalogue"
    assert "E_lens from 0.1 to 10 MPa" in p.stdout  # a sweep's description
    assert "The paper's baseline: average eye" in p.stdout  # a scene's opening comment


def test_an_installed_package_finds_the_scenes_beside_it(tmp_path):
    """The wheel's layout (eyelens/scenes/, cpp/CMakeLists.txt installs it), away from the checkout."""
    site = tmp_path / "site"
    shutil.copytree(PACKAGE, site / "eyelens", ignore=shutil.ignore_patterns("__pycache__", "scenes"))
    shutil.copytree(ROOT / "scenes", site / "eyelens" / "scenes")
    (tmp_path / "work").mkdir()
    p = _eyelens("scene", "--list", cwd=tmp_path / "work", path=site)
    assert p.returncode == 0 and str(site / "eyelens" / "scenes") in p.stdout.splitlines()[0], p
    p = _eyelens("scene", "--check", "paper/heterogeneous", cwd=tmp_path / "work", path=site)
    assert p.returncode == 0 and p.stdout.strip() == "paper/heterogeneous (scene): ok", p


def test_missing_shipped_scenes_are_one_line(tmp_path):
    site = tmp_path / "site"
    shutil.copytree(PACKAGE, site / "eyelens", ignore=shutil.ignore_patterns("__pycache__", "scenes"))
    p = _eyelens("scene", "--list", cwd=tmp_path, path=site)
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 4 and len(lines) == 1 and "scene files shipped with eyelens are missing" in lines[0], p


# -- scene --check: the kind from the file, each checked by its own reader --------------------------
def _write(tmp_path, name, text):
    (tmp_path / name).write_text(text)
    return str(tmp_path / name)


def test_check_reads_the_kind_of_each_file(tmp_path, capsys):
    files = [_write(tmp_path, "s.toml", "[lens]\nbase_curve_mm = 8.6\n"),
             _write(tmp_path, "w.toml", 'description = "d"\nbase = "s.toml"\n[grid]\n"lens.E" = [0.1, 0.2]\n'),
             _write(tmp_path, "c.toml", "[lenses.a]\nE = 0.3\n[lenses.b]\nbase_curve_mm = 8.8\n")]
    assert cli.main(["scene", "--check", *files]) == 0
    assert capsys.readouterr().out.splitlines() == [
        f"{files[0]} (scene): ok", f"{files[1]} (sweep of 2 cases over lens.E): ok",
        f"{files[2]} (catalogue of 2 lenses): ok"]


@pytest.mark.parametrize("text, fragments", [
    ('[grid]\n"lens.E" = [0.1]\n[lenses.a]\nE = 0.3\n', ["mixes a sweep (grid) and a catalogue (lenses)"]),
    ("[lens]\nE = 0.3\n[grid]\n\"lens.E\" = [0.1]\n", ["mixes a scene (lens) and a sweep (grid)"]),
    ('description = "no cases"\n', ["has no [grid] or [zip] (a sweep) nor [lenses.NAME] (a catalogue)"]),
    ('[grid]\n"lens.thikness.tau" = [50]\n', ["grid.lens.thikness.tau", "did you mean 'lens.thickness.tau'"]),
    ('[grid]\n"lens.E" = [-1]\n', ["lens.E = -1"]),  # the sweep's reader builds its cases
    ("[lenses.a]\nE = -1\n", ["lenses.a", "lens.E = -1"]),  # a catalogue's values, not only its names
    ("[lenses.a]\nthickness = 50\n", ["lenses.a.thickness", "a section: it holds", "tau"]),
    ("[lens]\nthickness = 50\n", ["lens.thickness", "a section: it holds c_inc, profile, r, tau, tau_um"]),
])
def test_check_refuses_each_kind_with_its_own_message(tmp_path, capsys, text, fragments):
    assert cli.main(["scene", "--check", _write(tmp_path, "f.toml", text)]) == 2
    err = capsys.readouterr().err
    for f in fragments:
        assert f in err, (f, err)


# -- paper --only ----------------------------------------------------------------------------------
def test_paper_only_lists_its_names_in_help_and_error(capsys):
    with pytest.raises(SystemExit):
        cli.main(["paper", "--help"])
    assert " ".join(capsys.readouterr().out.split()).count(", ".join(SCENARIOS)) == 1
    assert cli.main(["paper", "--only", "baseline", "shape"]) == 2
    assert capsys.readouterr().err.strip() == f"eyelens: error: --only shape: allowed scenarios are {', '.join(SCENARIOS)}"


def test_parsing_does_not_import_the_paper_module(tmp_path):
    code = "import sys, eyelens.cli as c; c.build_parser().parse_args(['scene']); print('eyelens.paper' in sys.modules)"
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, timeout=60,
                       env={**os.environ, "PYTHONPATH": str(PACKAGE.parent)})
    assert p.stdout.strip() == "False", p


def test_errors_point_to_eyelens_scene_not_to_a_docs_file():
    """A pip user has no docs/ folder: the key errors name the command that prints the reference."""
    from eyelens.fit import catalogue_from_dict
    from eyelens.scene import Scene
    from eyelens.sweep import sweep_from_dict

    for make in (lambda: Scene({"lens": {"EE": 1}}), lambda: sweep_from_dict({"grid": {"lens.EE": [1]}}),
                 lambda: catalogue_from_dict({"lenses": {"a": {"EE": 1}}})):
        with pytest.raises(ParameterError) as e:
            make()
        assert "`eyelens scene`" in str(e.value) and "docs/" not in str(e.value), e.value
