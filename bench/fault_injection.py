"""Hostile cases against eyelens: bad folders, threads, damaged sweeps, unbounded input, bad
values, kills at random moments, full and read-only disks.

    python bench/fault_injection.py [--seed 1] [--only FAMILY ...] [--out bench/results/fault_injection.md]

Each case is classified by what a user would see:

* correct     the right answer (a result that verifies and matches the serial/undamaged one)
* clear error one line naming the parameter (exit status 2 / ParameterError), nothing changed
* silent wrong an answer that is wrong, or a damaged state accepted as good
* crash       a traceback, a signal, an unexpected exception
* hang        no answer within the time limit
* data lost   a file eyelens did not write changed or vanished, or a committed result was lost

The command line runs in subprocesses (as a user runs it); threads and sweeps run in process.
The full and read-only file systems are small tmpfs mounts (root only; else those cases are
listed as not run).
"""
from __future__ import annotations

import argparse
import collections
import contextlib
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

OUTCOMES = ("correct", "clear error", "silent wrong", "crash", "hang", "data lost")
TIMEOUT = 120  # s for one command; the slowest legitimate case here takes ~5 s
RIGID = ["--set", 'eye.model="rigid"']
FAST = ["--accuracy", "fast", "--set", "output.strip=false"]


class Case:
    def __init__(self, family: str, name: str, fn):
        self.family, self.name, self.fn = family, name, fn


CASES: list[Case] = []


def case(family: str, name: str):
    def deco(fn):
        CASES.append(Case(family, name, fn))
        return fn
    return deco


# -- helpers ----------------------------------------------------------------------------------
def cli(*args, cwd=None, timeout=TIMEOUT, stdin=None):
    env = {**os.environ, "MPLBACKEND": "Agg"}
    try:
        return subprocess.run([sys.executable, "-m", "eyelens.cli", *args], capture_output=True, text=True,
                              cwd=cwd, timeout=timeout, env=env, stdin=stdin or subprocess.DEVNULL)
    except subprocess.TimeoutExpired:
        return None


def classify_cli(p, *, expect_ok: bool) -> str:
    if p is None:
        return "hang"
    if p.returncode < 0 or "Traceback" in p.stderr:
        return "crash"
    if p.returncode == 2 and _one_error_line(p.stderr):
        return "clear error"
    if p.returncode in (0, 3) and expect_ok:
        return "correct"
    if p.returncode in (0, 3):
        return "silent wrong"  # accepted what should have been refused
    return "crash"


def _one_error_line(stderr: str) -> bool:
    """Exactly one error line, the last; before it only the command's banner and progress lines
    (a failure found after the work started, e.g. a full disk, follows them)."""
    lines = stderr.strip().splitlines()
    errors = [ln for ln in lines if ln.startswith("eyelens: error:")]
    chatter = ("eyelens run:", "eyelens sweep:", "eyelens paper:", "eyelens fit:", "sweep:", "  ")
    return (len(errors) == 1 and lines[-1] == errors[0]
            and all(ln.startswith(chatter) for ln in lines[:-1]))


def snapshot(root: Path) -> dict:
    return {str(f.relative_to(root)): f.read_bytes() for f in sorted(root.rglob("*")) if f.is_file()}


def user_folder(p: Path) -> Path:
    (p / "sub" / "deeper").mkdir(parents=True, exist_ok=True)
    (p / "thesis.txt").write_text("three years of work")
    (p / ".hidden").write_text("settings")
    (p / "sub" / "data.csv").write_text("1,2,3\n")
    (p / "sub" / "deeper" / "fig.png").write_bytes(b"\x89PNG not really")
    return p


def verified(folder: Path) -> bool:
    from eyelens import folders

    return folders.verify(folder) is None


# -- 1. output folders ------------------------------------------------------------------------
def _refuses_user_folder(cmd_args, make_target):
    def run(tmp: Path):
        target = make_target(tmp)
        args = cmd_args(target)  # writes its input files (a sweep file, a catalogue) first
        before = snapshot(tmp)
        p = cli(*args, cwd=tmp)
        if snapshot(tmp) != before:
            return "data lost"
        return classify_cli(p, expect_ok=False)
    return run


for cmd, args in (("run", lambda t: ["run", "--quiet", *RIGID, "--out", str(t)]),
                  ("run --overwrite", lambda t: ["run", "--quiet", *RIGID, "--overwrite", "--out", str(t)]),
                  ("geometry", lambda t: ["geometry", "--out", str(t)]),
                  ("paper", lambda t: ["paper", "--only", "geometry", "--out", str(t)]),
                  ("sweep", lambda t: ["sweep", str(_sweep_file(t.parent)), "--workers", "0", "--out", str(t)]),
                  ("fit", lambda t: ["fit", "--eye", "average", "--lenses", str(_catalogue(t.parent)),
                                     "--workers", "0", "--out", str(t)])):
    case("output folders", f"{cmd} --out at a user's folder")(
        _refuses_user_folder(args, lambda tmp: user_folder(tmp / "mydocs")))

for spelling in (".", "./", "..", "a/b/..", "", "mydocs/sub/..", "mydocs/", "{cwd}"):
    def _args(t, s=spelling):
        return ["run", "--quiet", *RIGID, "--out", s.format(cwd=str(t))]

    def _mk(tmp):
        user_folder(tmp / "mydocs")
        (tmp / "a" / "b").mkdir(parents=True, exist_ok=True)
        return tmp
    case("output folders", f"run --out {spelling!r}")(_refuses_user_folder(_args, _mk))


@case("output folders", "run --out at a regular file")
def _(tmp):
    f = tmp / "notes.txt"
    f.write_text("keep")
    return _refuses_user_folder(lambda t: ["run", "--quiet", *RIGID, "--overwrite", "--out", str(t)],
                                lambda _: f)(tmp)


@case("output folders", "run --out at a dangling symlink")
def _(tmp):
    (tmp / "link").symlink_to(tmp / "nowhere")
    r = _refuses_user_folder(lambda t: ["run", "--quiet", *RIGID, "--out", str(t)], lambda _: tmp / "link")(tmp)
    return r if os.path.islink(tmp / "link") and not (tmp / "nowhere").exists() else "data lost"


@case("output folders", "run --out at a symlink to a user's folder")
def _(tmp):
    user_folder(tmp / "mydocs")
    (tmp / "link").symlink_to(tmp / "mydocs")
    r = _refuses_user_folder(lambda t: ["run", "--quiet", *RIGID, "--overwrite", "--out", str(t)],
                             lambda _: tmp / "link")(tmp)
    return r if os.path.islink(tmp / "link") else "data lost"


@case("output folders", "run --out at a symlink to an empty folder: written through, link kept")
def _(tmp):
    (tmp / "real").mkdir()
    (tmp / "link").symlink_to(tmp / "real")
    p = cli("run", "--quiet", *RIGID, "--out", str(tmp / "link"))
    if not os.path.islink(tmp / "link"):
        return "data lost"
    return classify_cli(p, expect_ok=True) if verified(tmp / "real") else "silent wrong"


@case("output folders", "run over an earlier result without --overwrite")
def _(tmp):
    cli("run", "--quiet", *RIGID, "--out", str(tmp / "r"))
    before = snapshot(tmp)
    p = cli("run", "--quiet", *RIGID, "--set", "lens.E=0.3", "--out", str(tmp / "r"))
    return "data lost" if snapshot(tmp) != before else classify_cli(p, expect_ok=False)


@case("output folders", "run over an earlier result with --overwrite")
def _(tmp):
    cli("run", "--quiet", *RIGID, "--out", str(tmp / "r"))
    p = cli("run", "--quiet", *RIGID, "--set", "lens.E=0.3", "--overwrite", "--out", str(tmp / "r"))
    from eyelens.result import Result

    ok = verified(tmp / "r") and Result.load(tmp / "r").scene["lens"]["E"] == 0.3
    return classify_cli(p, expect_ok=True) if ok else "silent wrong"


@case("output folders", "an unconverged run over a converged result with --overwrite")
def _(tmp):
    cli("run", "--quiet", *FAST, "--set", "output.figures=false", "--out", str(tmp / "r"))
    before = snapshot(tmp / "r")
    p = cli("run", "--quiet", *FAST, "--set", "output.figures=false", "--set", "solver.max_iterations=1",
            "--overwrite", "--out", str(tmp / "r"))
    if snapshot(tmp / "r") != before:
        return "data lost"
    kept_aside = verified(tmp / "r.not-converged")
    return ("correct" if p.returncode == 3 else classify_cli(p, expect_ok=True)) if kept_aside else "data lost"


@case("output folders", "Result.save into a user's folder from Python")
def _(tmp):
    import eyelens
    from eyelens.errors import ParameterError

    user_folder(tmp / "mydocs")
    before = snapshot(tmp)
    r = eyelens.solve({"eye": {"model": "rigid"}})
    try:
        r.save(tmp / "mydocs", overwrite=True)
        outcome = "silent wrong"
    except ParameterError:
        outcome = "clear error"
    return "data lost" if snapshot(tmp) != before else outcome


@case("output folders", "a truncated figure in a result is detected by Result.load")
def _(tmp):
    from eyelens.errors import ParameterError
    from eyelens.result import Result

    cli("run", "--quiet", *RIGID, "--out", str(tmp / "r"))
    png = tmp / "r" / "standard.png"
    png.write_bytes(png.read_bytes()[:64])
    try:
        Result.load(tmp / "r")
        return "silent wrong"
    except ParameterError:
        return "clear error"


@case("output folders", "umask 077 and 022 are followed")
def _(tmp):
    import eyelens

    r = eyelens.solve({"eye": {"model": "rigid"}})
    modes = []
    for mask in (0o077, 0o022):
        old = os.umask(mask)
        try:
            modes.append(r.save(tmp / f"m{mask:o}").stat().st_mode & 0o777)
        finally:
            os.umask(old)
    return "correct" if modes == [0o700, 0o755] else "silent wrong"


# -- 2. threads -------------------------------------------------------------------------------
def _thread_family(scenes: list[dict], n_threads=4, per_thread=15):
    """Every threaded solve against the serial answer of its scene, one case per solve."""
    import eyelens

    def key(r):
        return (r.summary["p0"], r.summary["un_max_inward_center"], r.summary["iterations"],
                np.asarray(r.surface["u_n"]).tobytes(), np.asarray(r.lens["p"]).tobytes())

    serial = [key(eyelens.solve(s)) for s in scenes]
    results: list[str] = []
    lock = threading.Lock()

    def work(t):
        for i in range(per_thread):
            j = (t + i) % len(scenes)
            try:
                out = "correct" if key(eyelens.solve(scenes[j])) == serial[j] else "silent wrong"
            except Exception:  # noqa: BLE001 - any exception is a crash here
                out = "crash"
            with lock:
                results.append(out)

    threads = [threading.Thread(target=work, args=(t,)) for t in range(n_threads)]
    for th in threads:
        th.start()
    for th in threads:
        th.join(TIMEOUT)
    results += ["hang"] * (n_threads * per_thread - len(results))
    return results


THREAD_SCENES = [
    {"accuracy": "fast", "output": {"strip": False, "fields": False}, "eye": {"E": E}, "lens": {"shape": lens}}
    for E in (0.2, 2.0) for lens in ("average", "steep")] + [
    {"accuracy": "fast", "output": {"strip": False, "fields": False}, "eye": {"shape": "steep_cornea", "E": 0.5}},
    {"accuracy": "fast", "output": {"strip": False, "fields": False}, "lens": {"E": 1.0, "thickness": {"tau": 60.0}}},
]


# -- 3. sweep state ---------------------------------------------------------------------------
def _sweep_file(d: Path, values=(0.1, 0.2, 0.3), key="lens.E") -> Path:
    p = d / f"sweep_{key}_{len(values)}.toml"
    base = '[base]\naccuracy = "fast"\n[base.output]\nstrip = false\nfields = false\nfigures = false\n'
    p.write_text(base + f'[grid]\n"{key}" = [{", ".join(map(str, values))}]\n')
    return p


def _catalogue(d: Path) -> Path:
    p = d / "catalogue.toml"
    p.write_text('[lenses.a]\nshape = "average"\n[lenses.b]\nshape = "steep"\n')
    return p


def _sweep(tmp: Path, *extra, values=(0.1, 0.2, 0.3), key="lens.E"):
    return cli("sweep", str(_sweep_file(tmp, values, key)), "--workers", "0", "--out", str(tmp / "sw"), *extra)


def _table_consistent(out: Path) -> bool:
    from eyelens import sweep as sw

    meta = json.loads((out / "sweep.json").read_text())
    rows = sw.read_table(out / "table.csv")
    ids = [c["id"] for c in meta["cases"]]
    if [r["id"] for r in rows] != ids or [r["index"] for r in rows] != list(range(len(ids))):
        return False
    return all(verified(out / "cases" / i) for i in ids)


def _damage_case(name, damage):
    def run(tmp):
        _sweep(tmp)
        cases = sorted((tmp / "sw" / "cases").iterdir())
        damage(cases[1])
        before = snapshot(tmp / "sw" / "cases")
        p = _sweep(tmp)
        if p is None:
            return "hang"
        if p.returncode < 0 or "Traceback" in p.stderr:
            return "crash"
        if p.returncode == 2 and p.stderr.strip().splitlines()[-1].startswith("eyelens: error:"):
            # refused to replace what is not an eyelens folder (a file in a case's place)
            kept = all(snapshot(tmp / "sw" / "cases").get(k) == v for k, v in before.items())
            return "clear error" if kept else "data lost"
        return "correct" if p.returncode == 0 and _table_consistent(tmp / "sw") else "silent wrong"
    case("sweep state", f"resume after {name}")(run)


def _trunc(name, n=100):
    def f(d):
        p = d / name
        p.write_bytes(p.read_bytes()[:n])
    return f


_damage_case("a truncated result.npz", _trunc("result.npz"))
_damage_case("a deleted summary.json", lambda d: (d / "summary.json").unlink())
_damage_case("a deleted manifest", lambda d: (d / "manifest.json").unlink())
_damage_case("a garbage manifest", lambda d: (d / "manifest.json").write_bytes(b"\x00\xff{"))
_damage_case("an edited summary.json", lambda d: (d / "summary.json").write_text("{}"))
for text in ("[]", "{}", "1", '{"index": 0}', "", "null", '"row"', "{bad json"):
    _damage_case(f"row.json = {text!r}", lambda d, t=text: (d / "row.json").write_text(t))
_damage_case("an empty case folder", lambda d: [f.unlink() for f in d.iterdir()])
_damage_case("a case folder replaced by a file", lambda d: (shutil.rmtree(d), d.write_text("x")))


def _changed_definition(name, **sweep_args):
    def run(tmp):
        _sweep(tmp)
        before = snapshot(tmp / "sw")
        p = _sweep(tmp, **sweep_args)
        if p is not None and p.returncode == 0:
            return "correct" if _table_consistent(tmp / "sw") else "silent wrong"
        return "data lost" if snapshot(tmp / "sw") != before else classify_cli(p, expect_ok=False)
    case("sweep state", name)(run)


_changed_definition("a reordered sweep definition on an old folder", values=(0.3, 0.1, 0.2))
_changed_definition("another swept key on an old folder", values=(80.0, 100.0), key="lens.thickness.tau")


@case("sweep state", "cases from another eyelens version are not silently reused")
def _(tmp):
    from eyelens import folders

    _sweep(tmp)
    for row in (tmp / "sw" / "cases").glob("*/row.json"):  # as an older eyelens would have left them
        d = json.loads(row.read_text())
        d["version"] = {"eyelens": "0.0.9", "solver_revision": 0}
        row.write_text(json.dumps(d))
        folders.write_manifest(row.parent, folders.read_manifest(row.parent)["kind"])
    p = _sweep(tmp)
    if p is None or p.returncode < 0 or "Traceback" in p.stderr:
        return "hang" if p is None else "crash"
    said = "version" in p.stderr.lower()
    recomputed = all(json.loads(r.read_text())["version"]["solver_revision"] != 0
                     for r in (tmp / "sw" / "cases").glob("*/row.json"))
    return "correct" if said and recomputed and _table_consistent(tmp / "sw") else "silent wrong"


# -- 4. bounds ----------------------------------------------------------------------------------
def _bounded(args_fn, timeout=60):
    def run(tmp):
        return classify_cli(cli(*args_fn(tmp), timeout=timeout), expect_ok=False)
    return run


case("bounds", "a sweep of 1e6 cases")(_bounded(lambda t: ["sweep", str(_write(
    t / "big.toml", '[grid]\n"lens.E" = {linspace = [0.1, 1, 1000]}\n"lens.thickness.tau" = {linspace = [50, 150, 1000]}\n')),
    "--out", str(t / "o")]))
case("bounds", "linspace of 1e9 values")(_bounded(lambda t: ["sweep", str(_write(
    t / "big.toml", '[grid]\n"lens.E" = {linspace = [0.1, 1, 1000000000]}\n')), "--out", str(t / "o")]))
case("bounds", "a mesh of ~2e6 vertices")(_bounded(lambda t: [
    "run", "--quiet", "--set", "mesh.size=0.0002", "--set", "mesh.surface_size=0.0002", "--set",
    "mesh.interior_size=0.001", "--set", "mesh.growth=1.02", "--out", str(t / "o")]))
case("bounds", "/dev/zero as the scene file")(_bounded(lambda t: ["run", "/dev/zero", "--out", str(t / "o")]))
case("bounds", "/dev/zero for scene --check")(_bounded(lambda t: ["scene", "--check", "/dev/zero"]))
case("bounds", "a 64 MB scene file")(_bounded(lambda t: ["scene", "--check", str(_big(t / "big.toml"))]))
case("bounds", "a directory as the scene file")(_bounded(lambda t: ["run", str(t), "--out", str(t / "o")]))
case("bounds", "a named pipe as the scene file")(_bounded(lambda t: ["scene", "--check", str(_fifo(t / "p.toml"))],
                                                           timeout=30))
case("bounds", "a named pipe as the sweep file")(_bounded(lambda t: ["sweep", str(_fifo(t / "s.toml")),
                                                                     "--out", str(t / "o")], timeout=30))
case("bounds", "a symlink loop as the scene file")(_bounded(lambda t: ["run", str(_loop(t)), "--out", str(t / "o")]))


def _write(p: Path, text: str) -> Path:
    p.write_text(text)
    return p


def _big(p: Path) -> Path:
    with open(p, "w") as f:
        f.write("# " + "x" * (64 << 20) + "\n")
    return p


def _fifo(p: Path) -> Path:
    os.mkfifo(p)
    return p


def _loop(t: Path) -> Path:
    (t / "l1").symlink_to(t / "l2")
    (t / "l2").symlink_to(t / "l1")
    return t / "l1"


# -- 5. input values ------------------------------------------------------------------------------
BAD_SETS = [
    ["lens.E=" + "9" * 400], ["solver.max_iterations=" + "9" * 400], ["lens=3", "lens.E=0.3"],
    ["lens.E=0.3", "lens.E.x=1"], ['solver.relaxation="fixed"', "solver.omega=2.5"], ["lens.E=nan"],
    ["lens.E=inf"], ["lens.E=-inf"], ["lens.E=1e400"], ["lens.E=-0.0"], ["=1"], [".=1"], ["lens.=1"],
    ["lens..E=1"], ["lénś.E=1"], ["lens.E"], ["lens.E=[1, 2]"], ["lens.E={a = 1}"], ["lens.E=1979-05-27"],
    ["eye.shape=3"], ['eye.shape="round"'], ["eye.shape=[1, 2]"], ["mesh.size=0"], ["mesh.size=-1"],
    ["solver.max_iterations=2.5"], ["solver.max_iterations=true"], ["output.vtu=1"], ['accuracy="best"'],
    ["lens.thickness.tau=0"], ["eye.nu=0.5"], ['lens.thickness.profile="tabulated"'],
    ["lens.R_lens=1.5"], ["mesh.lens_zone=0.5"], ["lens.K=0.2"], ["solver.eps=0"],
]
for sets in BAD_SETS:
    case("input values", "--set " + " --set ".join(s[:40] for s in sets))(
        _bounded(lambda t, s=sets: ["run", "--quiet", *[x for kv in s for x in ("--set", kv)], "--out", str(t / "o")]))

OK_SETS = [[f'solver.relaxation="{m}"', "solver.omega=1.5"] for m in ("fixed", "aitken", "none")]
for sets in OK_SETS:
    case("input values", "accepted: --set " + " --set ".join(sets))(
        lambda t, s=sets: classify_cli(cli("run", "--quiet", *FAST, "--set", "output.figures=false",
                                           *[x for kv in s for x in ("--set", kv)], "--out", str(t / "o")),
                                       expect_ok=True))

BAD_TOML = {
    "conflicting duplicate spellings": '"lens.E" = 5.0\n[lens]\nE = 0.3\n',
    "nested 5000 deep": "a = " + "[" * 5000 + "]" * 5000 + "\n",
    "tables nested 5000 deep": "[" + ".".join(["a"] * 5000) + "]\nx = 1\n",
    "a NUL byte": "[lens]\nE = 0.1\x00\n",
    "not UTF-8": None,
    "an empty key": '"" = 1\n',
    "unknown key": "[lens]\nEE = 0.1\n",
    "a 400-digit integer": "[lens]\nE = " + "9" * 400 + "\n",
}
for name, text in BAD_TOML.items():
    def _toml(t, text=text):
        p = t / "s.toml"
        p.write_bytes(b"\xff\xfe\x00" if text is None else text.encode())
        return ["scene", "--check", str(p)]
    case("input values", f"scene file with {name}")(_bounded(_toml))

PY_DICTS = {
    "nested and dotted spellings, both orders": [{"lens": {"E": 0.3}, "lens.E": 7.0}, {"lens.E": 7.0, "lens": {"E": 0.3}}],
}


@case("input values", "Python dict with conflicting spellings (both orders)")
def _(tmp):
    from eyelens.errors import ParameterError
    from eyelens.scene import Scene

    outs = []
    for d in PY_DICTS["nested and dotted spellings, both orders"]:
        try:
            Scene(d)
            outs.append("silent wrong")
        except ParameterError as e:
            outs.append("clear error" if "lens.E" in str(e) else "silent wrong")
    return outs[0] if len(set(outs)) == 1 else "silent wrong"


NUMPY_VALUES = {"np.float64": lambda: np.float64(0.3), "np.float32": lambda: np.float32(0.25),
                "0-d array": lambda: np.array(0.3), "np.int64 (max_iterations)": lambda: np.int64(50),
                "np.bool_ (output.vtu)": lambda: np.bool_(False)}
for name, make in NUMPY_VALUES.items():
    def _np(tmp, name=name, make=make):
        from eyelens.scene import Scene

        key = "solver.max_iterations" if "int64" in name else "output.vtu" if "bool" in name else "lens.E"
        v = make()
        try:
            s = Scene({key: v})
        except Exception:  # noqa: BLE001
            return "crash"
        return "correct" if s[key] == v.item() and type(s[key]) in (int, float, bool) else "silent wrong"
    case("input values", f"numpy value accepted: {name}")(_np)


@case("input values", "numpy arrays for a tabulated thickness")
def _(tmp):
    from eyelens.scene import Scene

    r = np.linspace(0, 0.75, 10)
    try:
        s = Scene({"lens": {"thickness": {"profile": "tabulated", "r": r, "tau_um": np.full(10, 100.0)}}})
    except Exception:  # noqa: BLE001
        return "crash"
    return "correct" if s["lens.thickness.r"] == r.tolist() else "silent wrong"


@case("input values", "an array for eye.shape")
def _(tmp):
    from eyelens.errors import ParameterError
    from eyelens.scene import Scene

    try:
        Scene({"eye": {"shape": np.array(["average", "flat_cornea"])}})
        return "silent wrong"
    except ParameterError as e:
        return "clear error" if "eye.shape" in str(e) and len(str(e).splitlines()) == 1 else "crash"
    except Exception:  # noqa: BLE001
        return "crash"


# -- 6. kills -------------------------------------------------------------------------------------
def _kill_run(delay: float):
    def run(tmp):
        out = tmp / "r"
        cli("run", "--quiet", *RIGID, "--out", str(out))
        user_folder(tmp / "mine")
        mine = snapshot(tmp / "mine")
        env = {**os.environ, "MPLBACKEND": "Agg"}
        p = subprocess.Popen([sys.executable, "-m", "eyelens.cli", "run", "--quiet", *FAST, "--overwrite",
                              "--out", str(out)], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(delay)
        p.send_signal(signal.SIGKILL)
        p.wait()
        if snapshot(tmp / "mine") != mine or not out.is_dir():
            return "data lost"
        if not verified(out):
            return "silent wrong"
        again = cli("run", "--quiet", *RIGID, "--overwrite", "--out", str(out))
        leftovers = [x.name for x in tmp.iterdir() if x.name.startswith(".")]
        return "correct" if again and again.returncode == 0 and not leftovers else "silent wrong"
    return run


def _kill_sweep(delay: float):
    def run(tmp):
        spec = _sweep_file(tmp, values=tuple(round(0.1 + 0.05 * i, 3) for i in range(16)))
        env = {**os.environ, "MPLBACKEND": "Agg"}
        p = subprocess.Popen([sys.executable, "-m", "eyelens.cli", "sweep", str(spec), "--workers", "2",
                              "--out", str(tmp / "sw")], env=env, stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL, start_new_session=True)
        time.sleep(delay)
        with contextlib.suppress(ProcessLookupError):
            os.killpg(p.pid, signal.SIGKILL)
        p.wait()
        done = {d.name for d in (tmp / "sw" / "cases").glob("*") if verified(d)} if (tmp / "sw" / "cases").is_dir() else set()
        r = cli("sweep", str(spec), "--workers", "2", "--out", str(tmp / "sw"))
        if r is None:
            return "hang"
        if r.returncode != 0 or "Traceback" in r.stderr:
            return "crash"
        still = {d.name for d in (tmp / "sw" / "cases").glob("*") if verified(d)}
        if not done <= still:
            return "data lost"
        return "correct" if _table_consistent(tmp / "sw") else "silent wrong"
    return run


# -- 7. disks -------------------------------------------------------------------------------------
@contextlib.contextmanager
def tmpfs(size: str, readonly=False):
    d = Path(tempfile.mkdtemp(prefix="eyelens-fs-"))
    opts = f"size={size}" + (",ro" if readonly else "")
    if subprocess.run(["mount", "-t", "tmpfs", "-o", opts, "tmpfs", str(d)], capture_output=True).returncode:
        d.rmdir()
        yield None
        return
    try:
        yield d
    finally:
        subprocess.run(["umount", "-l", str(d)], capture_output=True)
        d.rmdir()


def _disk_case(name, size, readonly, args_fn, prefill=None):
    def run(tmp):
        with tmpfs(size, readonly) as d:
            if d is None:
                return None  # not run: no mount (not root)
            if prefill:
                prefill(d)
            before = snapshot(d)
            p = cli(*args_fn(d, tmp))
            after = snapshot(d)
            if any(after.get(k) != v for k, v in before.items()):
                return "data lost"
            return classify_cli(p, expect_ok=False)
    case("disks", name)(run)


def _prefilled_result(d):
    subprocess.run(["mount", "-o", "remount,size=4m", str(d)], capture_output=True)
    cli("run", "--quiet", *RIGID, "--out", str(d / "r"))
    subprocess.run(["mount", "-o", f"remount,size={_used_kb(d) + 24}k", str(d)], capture_output=True)


def _used_kb(d):
    return sum(f.stat().st_size for f in d.rglob("*") if f.is_file()) // 1024 + 16


_disk_case("run --out on a full disk", "64k", False, lambda d, t: ["run", "--quiet", *RIGID, "--out", str(d / "r")])
_disk_case("run --overwrite of a result on a full disk", "64k", False,
           lambda d, t: ["run", "--quiet", *RIGID, "--overwrite", "--out", str(d / "r")], _prefilled_result)
_disk_case("run --out on a read-only disk", "1m", True, lambda d, t: ["run", "--quiet", *RIGID, "--out", str(d / "r")])
_disk_case("geometry --out on a full disk", "64k", False, lambda d, t: ["geometry", "--out", str(d / "g")])
_disk_case("sweep --out on a full disk", "64k", False,
           lambda d, t: ["sweep", str(_sweep_file(t)), "--workers", "0", "--out", str(d / "sw")])
_disk_case("sweep --out on a read-only disk", "1m", True,
           lambda d, t: ["sweep", str(_sweep_file(t)), "--workers", "0", "--out", str(d / "sw")])
_disk_case("paper --out on a read-only disk", "1m", True,
           lambda d, t: ["paper", "--only", "geometry", "--out", str(d / "p")])


# -- driver ----------------------------------------------------------------------------------------
def register_random(seed: int):
    rng = random.Random(seed)
    for i in range(25):  # a cold fast run takes ~2-3 s: kills from start-up to the commit
        case("kills", f"SIGKILL during eyelens run --overwrite #{i + 1}")(_kill_run(rng.uniform(0.05, 3.5)))
    for i in range(25):
        case("kills", f"SIGKILL during eyelens sweep #{i + 1}")(_kill_sweep(rng.uniform(0.3, 6.0)))


def run_threads(table):
    outs = _thread_family(THREAD_SCENES)
    for o in outs:
        table["threads (4 x 15 solves, 6 scenes)"][o] += 1


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--only", nargs="+", metavar="FAMILY")
    ap.add_argument("--out", default=str(Path(__file__).resolve().parent / "results" / "fault_injection.md"))
    a = ap.parse_args(argv)
    register_random(a.seed)
    table = collections.defaultdict(lambda: collections.Counter())
    details = []
    t0 = time.perf_counter()
    for c in CASES:
        if a.only and c.family not in a.only:
            continue
        with tempfile.TemporaryDirectory() as d:
            try:
                out = c.fn(Path(d))
            except Exception as e:  # noqa: BLE001 - the harness records, never stops
                out = "crash"
                details.append(f"{c.family}: {c.name}: {type(e).__name__}: {e}")
        if out is None:
            details.append(f"{c.family}: {c.name}: not run (needs root for tmpfs mounts)")
            continue
        table[c.family][out] += 1
        if out not in ("correct", "clear error"):
            details.append(f"{c.family}: {c.name}: {out}")
        print(f"  {out:<12s} {c.family}: {c.name}", file=sys.stderr, flush=True)
    if not a.only or "threads" in a.only:
        run_threads(table)
    write_report(table, details, a, time.perf_counter() - t0)


def write_report(table, details, a, seconds):
    lines = ["# Fault injection", "",
             f"`python bench/fault_injection.py --seed {a.seed}` on {os.cpu_count()} cores, {seconds:.0f} s. "
             "Outcomes as defined in the script's docstring; every column right of *clear error* must be 0.", "",
             "| family | cases | " + " | ".join(OUTCOMES) + " |", "|---|---:|" + "---:|" * len(OUTCOMES)]
    total = collections.Counter()
    for fam, cnt in table.items():
        total.update(cnt)
        lines.append(f"| {fam} | {sum(cnt.values())} | " + " | ".join(str(cnt[o]) for o in OUTCOMES) + " |")
    lines.append(f"| **all** | **{sum(total.values())}** | " + " | ".join(f"**{total[o]}**" for o in OUTCOMES) + " |")
    if details:
        lines += ["", "Cases not in the first two columns, and cases not run:", ""] + [f"* {d}" for d in details]
    text = "\n".join(lines) + "\n"
    print(text)
    Path(a.out).write_text(text)
    bad = sum(total[o] for o in OUTCOMES[2:])
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
