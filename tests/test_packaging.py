"""The project's packaging: LICENSE, CITATION.cff, CHANGELOG, the version's fallback, the Debian
package list of scripts/install-deps.sh (run against fake dpkg/apt-get), the Makefile's install
stamp, and one BLAS thread in a worker process."""
import importlib.util
import os
import shutil
import subprocess
import sys
import textwrap
import tomllib
import types
from pathlib import Path

import pytest

import eyelens
from eyelens import _version

ROOT = Path(__file__).resolve().parents[1]
PAPER = "Quantifying Ocular Surface Changes with Contact Lens Wear"
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())


def test_license_is_the_bsd_3_clause_text_pyproject_names():
    text = (ROOT / "LICENSE").read_text()
    assert PYPROJECT["project"]["license"] == {"text": "BSD-3-Clause"}
    assert text.startswith("BSD 3-Clause License") and "the eyelens developers" in text
    assert "3. Neither the name of the copyright holder" in text


def test_citation_parses_and_cites_the_software_and_the_paper():
    yaml = pytest.importorskip("yaml")  # PyYAML comes with dask (the test extra)
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    assert cff["cff-version"] == "1.2.0" and cff["type"] == "software"
    assert cff["version"] == _version.FALLBACK and cff["license"] == "BSD-3-Clause"
    paper = cff["preferred-citation"]
    assert paper["type"] == "article" and paper["title"] == PAPER
    assert [a["family-names"] for a in paper["authors"]] == ["Carichino", "Maki", "Ross", "Supple", "Rysdam"]
    assert PAPER in (ROOT / "README.md").read_text()  # the README names the same paper


def test_changelog_has_an_unreleased_section_and_the_fallback_version():
    text = (ROOT / "CHANGELOG.md").read_text()
    assert "## [Unreleased]" in text and f"## [{_version.FALLBACK}]" in text


def _load_version_module(monkeypatch, build_version: str | None):
    """_version.py loaded afresh, with or without the _build_version a wheel carries."""
    if build_version is None:
        monkeypatch.setitem(sys.modules, "eyelens._build_version", None)  # import fails
    else:
        monkeypatch.setitem(sys.modules, "eyelens._build_version", types.SimpleNamespace(__version__=build_version))
    spec = importlib.util.spec_from_file_location("eyelens._version_probe", Path(_version.__file__))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.__version__


def test_the_version_is_the_builds_else_the_fallback_pyproject_names(monkeypatch):
    assert "version" not in PYPROJECT["project"]  # (test_layout: the two fallbacks agree)
    assert _load_version_module(monkeypatch, None) == _version.FALLBACK
    assert _load_version_module(monkeypatch, "0.2.dev7") == "0.2.dev7"


@pytest.mark.skipif(shutil.which("git") is None, reason="no git")
def test_the_build_version_is_the_last_tag_else_the_fallback(tmp_path):
    pytest.importorskip("setuptools_scm")  # the build backend's (make installs it into .venv)
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    env = {**os.environ, "GIT_AUTHOR_NAME": "t", "GIT_AUTHOR_EMAIL": "t@t", "GIT_COMMITTER_NAME": "t",
           "GIT_COMMITTER_EMAIL": "t@t"}
    env = {k: v for k, v in env.items() if not k.startswith(("SETUPTOOLS_SCM", "VCS_VERSIONING"))}

    def run(*cmd):
        return subprocess.run(cmd, cwd=tmp_path, env=env, check=True, capture_output=True, text=True).stdout.strip()

    def version():
        return run(sys.executable, "-m", "setuptools_scm").splitlines()[-1]

    assert version() == _version.FALLBACK  # no git at all (an unpacked archive)
    run("git", "init", "-q")
    run("git", "add", "pyproject.toml")
    run("git", "commit", "-q", "-m", "one")
    assert version() == _version.FALLBACK  # no tag
    run("git", "tag", "v9.8.7")
    (tmp_path / "x").write_text("")
    run("git", "add", "x")
    run("git", "commit", "-q", "-m", "two")
    assert version() == "9.8.7"  # a commit after the tag keeps its version (SOLVER_REVISION tells fixes)


def test_an_installed_eyelens_reports_its_metadata_version():
    from importlib import metadata

    if Path(eyelens.__file__).resolve().is_relative_to(ROOT / "python"):
        pytest.skip("eyelens imported from the source tree (PYTHONPATH=python): no build version")
    assert eyelens.__version__ == metadata.version("eyelens")


# -- scripts/install-deps.sh, with fake dpkg, apt-get, id and sudo on PATH ----------------------
FRESH = ["python3", "python3-venv", "python3-dev", "build-essential", "ca-certificates", "libeigen3-dev",
         "libsuitesparse-dev", "libsundials-dev", "libgtest-dev", "libopenblas0-pthread", "cmake"]


def _fake_bin(tmp_path, *, installed: bool, uid: int, sudo: bool) -> Path:
    b = tmp_path / "bin"
    b.mkdir()
    log = tmp_path / "calls"
    scripts = {"dpkg": f"exit {0 if installed else 1}", "id": f"echo {uid}",
               "apt-get": f'echo "apt-get $*" >> {log}'}
    if sudo:
        scripts["sudo"] = f'echo "sudo $1" >> {log}; "$@"'
    for name, body in scripts.items():
        (b / name).write_text(f"#!/bin/sh\n{body}\n")
        (b / name).chmod(0o755)
    (b / "env").symlink_to(shutil.which("env"))
    return b


def _install_deps(tmp_path, **kw):
    b = _fake_bin(tmp_path, **kw)  # PATH holds only the fakes: no cmake, so it is installed too
    r = subprocess.run(["/bin/bash", str(ROOT / "scripts/install-deps.sh")], env={"PATH": str(b)},
                       capture_output=True, text=True)
    calls = (tmp_path / "calls").read_text().splitlines() if (tmp_path / "calls").exists() else []
    return r, calls


def test_install_deps_installs_what_a_fresh_debian_lacks(tmp_path):
    r, calls = _install_deps(tmp_path, installed=False, uid=0, sudo=False)
    assert r.returncode == 0, r.stderr
    assert calls[0] == "apt-get update -q"
    assert set(FRESH) <= set(calls[1].split()) and calls[1].startswith("apt-get install -y")


def test_install_deps_does_nothing_when_everything_is_there(tmp_path):
    r, calls = _install_deps(tmp_path, installed=True, uid=1000, sudo=False)
    assert r.returncode == 0 and calls == [] and "all Debian packages present" in r.stdout


def test_install_deps_uses_sudo_when_not_root_and_says_so_without_it(tmp_path):
    r, calls = _install_deps(tmp_path, installed=False, uid=1000, sudo=True)
    assert r.returncode == 0 and calls[:2] == ["sudo apt-get", "apt-get update -q"]
    shutil.rmtree(tmp_path / "bin")
    (tmp_path / "calls").unlink()
    r, calls = _install_deps(tmp_path, installed=False, uid=1000, sudo=False)
    assert r.returncode == 1 and calls == []
    assert len(r.stderr.splitlines()) == 1 and "no sudo" in r.stderr and "python3-venv" in r.stderr


# -- the Makefile -------------------------------------------------------------------------------
@pytest.mark.skipif(shutil.which("make") is None, reason="no make")
def test_a_second_make_demo_does_not_rerun_pip_until_a_source_changes(tmp_path):
    for p in ("Makefile", "CMakeLists.txt", "pyproject.toml"):
        shutil.copy(ROOT / p, tmp_path / p)
    (tmp_path / "cpp").mkdir()
    (tmp_path / "cpp" / "core.cpp").write_text("")
    (tmp_path / "python" / "eyelens").mkdir(parents=True)
    (tmp_path / "python" / "eyelens" / "cli.py").write_text("")
    (tmp_path / "python" / "eyelens" / "_core.so").write_text("")  # a dev build's module is not a source
    venv = tmp_path / ".venv"
    venv.mkdir()
    for stamp in (".stamp-build-deps", ".stamp-install"):
        (venv / stamp).write_text("")
    os.utime(venv / ".stamp-install", (2e9, 2e9))  # newer than every source
    os.utime(tmp_path / "python" / "eyelens" / "_core.so", (3e9, 3e9))

    def dry_run():
        return subprocess.run(["make", "-n", "demo"], cwd=tmp_path, capture_output=True, text=True, check=True).stdout

    out = dry_run()
    assert "pip install" not in out and "eyelens run" in out
    os.utime(tmp_path / "cpp" / "core.cpp", (3e9, 3e9))
    out = dry_run()
    assert "-Cbuild-dir=build/wheel ." in out and ".[test]" not in out  # the runtime set only


@pytest.mark.skipif(shutil.which("make") is None, reason="no make")
def test_make_clean_removes_only_what_make_created(tmp_path):
    shutil.copy(ROOT / "Makefile", tmp_path / "Makefile")
    made = ["build/wheel", "build/asan", "build/dev", "out/geometry", "out/baseline", ".venv"]
    mine = ["build/cp311-cp311-linux_x86_64", "out/steep"]  # a plain `pip install .`, an `eyelens run --out`
    for d in made + mine:
        (tmp_path / d).mkdir(parents=True)
        (tmp_path / d / "f").write_text("")
    subprocess.run(["make", "clean"], cwd=tmp_path, check=True, capture_output=True)
    assert [d for d in made if (tmp_path / d).exists()] == []
    assert all((tmp_path / d / "f").exists() for d in mine)


# -- one BLAS thread per worker -----------------------------------------------------------------
def _openblas_threads(info) -> list[int]:
    """Threads of the system's OpenBLAS, CHOLMOD's (not one bundled in a numpy or scipy wheel)."""
    return [d["num_threads"] for d in info if d["internal_api"] == "openblas" and ".libs/" not in d["filepath"]]


def test_a_worker_process_uses_one_blas_thread():
    from threadpoolctl import threadpool_info

    from eyelens import _core  # noqa: F401  (loads CHOLMOD's BLAS here too)
    from eyelens.pool import spawn_pool

    here = _openblas_threads(threadpool_info())
    if not here:
        pytest.skip("CHOLMOD's libblas.so.3 is not OpenBLAS here (scripts/install-deps.sh installs it)")
    if here == [1]:
        pytest.skip("OpenBLAS has one thread in this process already (one core, or OPENBLAS_NUM_THREADS=1)")
    with spawn_pool(1) as ex:
        worker = ex.submit(threadpool_info).result()
    assert _openblas_threads(worker) == [1]
    assert all(d["num_threads"] == 1 for d in worker)  # numpy's OpenBLAS and OpenMP too
    assert _openblas_threads(threadpool_info()) == here  # this process keeps every core
