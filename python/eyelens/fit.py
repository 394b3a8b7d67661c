"""Lens fitting: run a catalogue of candidate lenses on one eye and rank them.

A catalogue (TOML) names the lenses; each entry holds lens keys of the scene (without the
``lens.`` prefix) and an optional label::

    description = "the paper's lenses and five custom designs"
    [weights]                      # optional; --weights overrides it
    S_eff_max = 2

    [lenses.paper_average]
    label = "paper: average lens"
    shape = "average"
    E = 0.1
    thickness = {profile = "constant", tau = 100}

The lenses run as one sweep (resumable, parallel, see :mod:`eyelens.sweep`) on the eye scene;
the lens keys of the eye scene are replaced by the candidate's (unset ones take the scene
defaults). Each lens is scored on the criteria below. With ``v_c`` the value of criterion c
(a magnitude, >= 0), ``best_c`` its smallest value among the ranked lenses and ``f_c`` a floor
below which differences are not resolved by the model::

    n_c = max(v_c, f_c) / max(best_c, f_c)          (1 for the best lens, 2 for twice as much)
    score = sum_c w_c n_c / sum_c w_c                (1 = best in every criterion)

Lenses are ranked by increasing score. Only converged lenses are ranked; criteria that the
run cannot give (the rigid eye has no stresses or displacements) are dropped and said so.
"""
from __future__ import annotations

import csv
import functools
import io
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import geometry
from .errors import ParameterError
from .files import read_toml
from .scene import KEYS_BY_NAME, Scene, _flatten
from .sweep import Case, Sweep, case_id, case_limit, check_case_count, run_sweep, solve_case

UM = 1e4


@dataclass(frozen=True)
class Criterion:
    key: str
    meaning: str
    unit: str
    scale: float  # to the report's unit
    floor: float  # in the summary's unit: differences below this are below the model's resolution
    elastic_only: bool


CRITERIA = {c.key: c for c in (
    Criterion("S_eff_max", "maximum effective (von Mises) stress in the eye", "MPa", 1.0, 1e-9, True),
    Criterion("p_abs_max", "peak suction pressure |p| under the lens", "MPa", 1.0, 1e-9, False),
    Criterion("un_max_outward_limbus", "limbal displacement: max outward u_n for 0.4 < r < 0.65 cm", "µm", UM, 1e-7, True),
    Criterion("un_max_inward_center", "central displacement: max inward u_n for r <= 0.4 cm", "µm", UM, 1e-7, True),
    Criterion("p_edge", "|p| at the lens edge", "MPa", 1.0, 1e-9, False),
)}
DEFAULT_WEIGHTS = {k: 1.0 for k in CRITERIA}
# The criteria need neither the surface-strip stresses (most of a baseline solve's time) nor the
# VTU; the eye scene can still ask for them.
FIT_OUTPUTS = {"output.strip": False, "output.vtu": False}
LENS_EXTRA = ("label",)
CATALOGUE_TOP_LEVEL = ("description", "weights", "lenses", "max_cases")


@dataclass(frozen=True)
class Candidate:
    name: str
    label: str
    lens: dict  # dotted scene keys, all under "lens."


@dataclass
class Catalogue:
    lenses: list[Candidate]
    weights: dict = field(default_factory=dict)
    description: str = ""
    source: str = ""
    max_cases: int | None = None  # the catalogue's limit on its number of lenses (checked by fit_sweep)


def load_catalogue(path) -> Catalogue:
    data = read_toml(path, "--lenses")
    return catalogue_from_dict(data, source=str(path))


def catalogue_from_dict(data: dict, source: str = "") -> Catalogue:
    unknown = sorted(set(data) - set(CATALOGUE_TOP_LEVEL))
    if unknown:
        raise ParameterError(f"catalogue: unknown entry {unknown[0]!r}; allowed: {', '.join(CATALOGUE_TOP_LEVEL)}")
    lenses = data.get("lenses")
    if not isinstance(lenses, dict) or not lenses:
        raise ParameterError("catalogue: no lenses; add [lenses.NAME] tables")
    out = []
    for name, entry in lenses.items():
        if not isinstance(entry, dict):
            raise ParameterError(f"catalogue lenses.{name}: expected a table of lens keys")
        flat = _flatten({k: v for k, v in entry.items() if k not in LENS_EXTRA})
        keys = {}
        for k, v in flat.items():
            if f"lens.{k}" not in KEYS_BY_NAME:
                raise ParameterError(f"catalogue lenses.{name}.{k}: not a lens key (see the lens.* keys in docs/scene.md)")
            keys[f"lens.{k}"] = v
        out.append(Candidate(name, str(entry.get("label", name)), keys))
    weights = parse_weights(data.get("weights", {}), where="catalogue [weights]")
    return Catalogue(out, weights, str(data.get("description", "")), source, data.get("max_cases"))


def parse_weights(spec, where: str = "--weights") -> dict:
    """``"S_eff_max=1,p_abs_max=2"`` or a dict; names must be criteria, weights >= 0."""
    if isinstance(spec, str):
        d = {}
        for item in filter(None, (s.strip() for s in spec.split(","))):
            if "=" not in item:
                raise ParameterError(f"{where} {item!r}: expected NAME=WEIGHT")
            k, v = item.split("=", 1)
            try:
                d[k.strip()] = float(v)
            except ValueError:
                raise ParameterError(f"{where} {item!r}: the weight must be a number") from None
        spec = d
    if not isinstance(spec, dict):
        raise ParameterError(f"{where} = {spec!r}: expected NAME = WEIGHT pairs")
    for k, v in spec.items():
        if k not in CRITERIA:
            raise ParameterError(f"{where}: unknown criterion {k!r}; allowed: {', '.join(CRITERIA)}")
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
            raise ParameterError(f"{where}: {k} = {v!r}: a weight must be a finite number >= 0")
    return {k: float(v) for k, v in spec.items()}


def eye_scene(eye: str, overrides: dict | None = None) -> Scene:
    """``eye`` is an eye preset name (flat_cornea, average, ...) or a scene file."""
    if eye in geometry.EYE_PRESETS:
        s = Scene({"eye": {"shape": eye}})
    elif Path(eye).suffix == ".toml" or Path(eye).exists():
        s = Scene.from_toml(eye)
    else:
        raise ParameterError(f"--eye {eye!r}: not an eye preset ({', '.join(geometry.EYE_PRESETS)}) nor a scene file")
    return s.replace(**overrides) if overrides else s


def fit_sweep(eye: Scene, catalogue: Catalogue, max_cases: int | None = None) -> Sweep:
    """One case per lens: the eye scene without its lens keys, plus the candidate's (and
    :data:`FIT_OUTPUTS` unless the eye scene sets those keys). The number of lenses is checked
    first against ``max_cases``, else the catalogue's, else :func:`~eyelens.sweep.case_limit`'s."""
    check_case_count(len(catalogue.lenses), case_limit(("--max-cases", max_cases),
                                                       ("catalogue max_cases", catalogue.max_cases)), "catalogue", "one per lens")
    given = _flatten(eye.to_dict(resolved=False))
    common = {**FIT_OUTPUTS, **{k: v for k, v in given.items() if not k.startswith("lens.")}}
    cases, seen = [], {}
    for i, c in enumerate(catalogue.lenses):
        try:
            scene = Scene({}, **common, **c.lens)
        except ParameterError as e:
            raise ParameterError(f"catalogue lenses.{c.name}: {e}") from None
        d = scene.to_dict()
        cid = case_id(d)
        if cid in seen:
            raise ParameterError(f"catalogue: lenses {seen[cid]!r} and {c.name!r} are the same lens")
        seen[cid] = c.name
        cases.append(Case(i, cid, {"lens": c.name}, d))
    return Sweep(Scene({}, **common), ["lens"], cases, catalogue.description, [], catalogue.source)


def fit_case(scene: Scene, inner=solve_case):
    """Solve one lens and add the peak |p| and where it acts to the summary."""
    result = inner(scene)
    lens = result.lens
    if "p" in lens and len(lens["p"]):
        p = np.asarray(lens["p"])
        i = int(np.argmax(np.abs(p)))
        result.summary.update(p_abs_max=float(abs(p[i])), s_p_abs_max=float(lens["s"][i]),
                              R_p_abs_max=float(lens["R"][i]))
    return result


# -- ranking -----------------------------------------------------------------------------------
@dataclass
class Ranked:
    name: str
    values: dict  # criterion -> magnitude in summary units
    normalised: dict
    score: float
    row: dict


def criterion_value(key: str, row: dict) -> float | None:
    v = row.get(key)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        return None
    # Magnitudes: no outward (inward) displacement at all counts as 0, the best possible.
    return abs(v) if key in ("p_edge", "p_abs_max") else max(float(v), 0.0)


def rank(rows: list[dict], weights: dict) -> tuple[list[Ranked], dict, list[str]]:
    """(ranked lenses, the weights used, notes). Only rows with status "ok" are ranked."""
    ok = [r for r in rows if r.get("status") == "ok"]
    notes = []
    used = {}
    for k, w in weights.items():
        if w <= 0:
            continue
        if ok and all(criterion_value(k, r) is not None for r in ok):
            used[k] = w
        elif ok:
            notes.append(f"`{k}` is not available for every lens "
                         f"({'the rigid eye has no FE solution' if CRITERIA[k].elastic_only else 'missing'}); "
                         "left out of the score")
    if ok and not used:
        raise ParameterError("--weights: no criterion with a positive weight is available for these runs")
    best = {k: min(criterion_value(k, r) for r in ok) for k in used}
    ranked = []
    for r in ok:
        vals = {k: criterion_value(k, r) for k in CRITERIA if criterion_value(k, r) is not None}
        norm = {k: max(vals[k], CRITERIA[k].floor) / max(best[k], CRITERIA[k].floor) for k in used}
        score = sum(used[k] * norm[k] for k in used) / sum(used.values())
        ranked.append(Ranked(r["lens"], vals, norm, score, r))
    ranked.sort(key=lambda x: (x.score, x.name))
    return ranked, used, notes


# -- the command ------------------------------------------------------------------------------
@dataclass
class FitReport:
    out: Path
    report: Path
    ranked: list[Ranked]
    unranked: list[dict]
    weights: dict


def fit(eye: str | Scene, catalogue, out, *, weights=None, overrides: dict | None = None,
        case_fn=None, executor=None, workers: int | None = None, progress: bool = True,
        max_cases: int | None = None, extend: bool = False, restart: bool = False,
        reuse_other_versions: bool = False) -> FitReport:
    """Run every lens of ``catalogue`` (a path or :class:`Catalogue`) on ``eye`` and write
    ``report.md``, ``ranking.csv`` and the figures into ``out`` (beside the sweep's cases).
    ``max_cases``: the largest number of lenses (see :func:`fit_sweep`); ``extend``, ``restart``,
    ``reuse_other_versions``: how to reuse ``out`` (see :func:`~eyelens.sweep.run_sweep`)."""
    cat = catalogue if isinstance(catalogue, Catalogue) else load_catalogue(catalogue)
    scene = eye if isinstance(eye, Scene) else eye_scene(eye, overrides)
    w = {**DEFAULT_WEIGHTS, **cat.weights, **(parse_weights(weights) if weights is not None else {})}
    sweep = fit_sweep(scene, cat, max_cases)
    fn = functools.partial(fit_case, inner=case_fn) if case_fn else fit_case
    run = run_sweep(sweep, out, case_fn=fn, executor=executor, workers=workers, progress=progress,
                    extend=extend, restart=restart, reuse_other_versions=reuse_other_versions)
    ranked, used, notes = rank(run.rows, w)
    unranked = [r for r in run.rows if r.get("status") != "ok"]
    report = write_report(Path(out), eye if isinstance(eye, str) else "scene", scene, cat, sweep,
                          ranked, unranked, w, used, notes)
    _write_ranking_csv(Path(out) / "ranking.csv", ranked, used)
    return FitReport(Path(out), report, ranked, unranked, used)


def _write_ranking_csv(path: Path, ranked: list[Ranked], used: dict):
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["rank", "lens", "score"] + list(CRITERIA) + [f"n_{k}" for k in used])
    for i, r in enumerate(ranked, 1):
        w.writerow([i, r.name, repr(r.score)] + [repr(r.values[k]) if k in r.values else "" for k in CRITERIA]
                   + [repr(r.normalised[k]) for k in used])
    path.write_text(buf.getvalue())


# -- the report --------------------------------------------------------------------------------
MEANING = """\
**What the ranking means.** Among the lenses of this catalogue, on this eye, it orders the
designs by how gently they load the ocular surface in the model: lower stresses in the eye,
lower suction pressure, smaller limbal and central displacements, each relative to the best
design of the catalogue and combined with the weights above. A score of 1.3 means "on
weighted average 30 % above the catalogue's best value per criterion". It is relative: adding or
removing a lens changes the normalisation, and the scores of two catalogues cannot be compared.

**What it does not mean.** It is not a clinical fit assessment. The model (Carichino, Maki,
Ross et al.; see their Discussion) is axisymmetric (no toric lenses, no nasal/temporal
difference of the limbus), treats the eye as isotropic linear elastic (no nonlinear,
anisotropic or poro-viscoelastic tissue, no intraocular pressure), has no tear film between
lens and eye, no eyelid and no blinking, and assumes that the lens conforms fully to the eye
(no vaulting over the limbus: a design that would vault is still computed as conforming).
A lower score says nothing about centration, movement on blinking, comfort, vision, oxygen
transmissibility or a lens that is too loose: the model has no criterion for any of these,
and some suction is needed to hold a real lens in place. Differences smaller than the
accuracy of the run (see docs/outputs.md) are not meaningful, and the model's distance from a
real eye is larger than that accuracy: read the ranking as a comparison of designs under the
model's assumptions, not as a prediction for a patient.
"""


def _design(scene_dict: dict) -> dict:
    s = Scene(scene_dict)
    ls, prof = s.lens_shape(), s["lens.thickness.profile"]
    tau = {"constant": f"{s['lens.thickness.tau']:g} µm", "paper": "paper profile (35-269 µm)"}.get(prof, prof)
    return {"K": ls.K, "z_lens": ls.z_lens, "R_lens": ls.R_lens, "thickness": tau,
            "E": s["lens.E"], "nu": s["lens.nu"]}


def _fmt(key: str, v) -> str:
    if v is None:
        return "—"
    return f"{v * CRITERIA[key].scale:.4g}"


def write_report(out: Path, eye_name: str, scene: Scene, cat: Catalogue, sweep: Sweep,
                 ranked: list[Ranked], unranked: list[dict], weights: dict, used: dict,
                 notes: list[str]) -> Path:
    """report.md, fit_criteria.png and fit_profiles.png in ``out``."""
    from . import __version__
    from .plots.fit import fit_criteria_figure, fit_profiles_figure
    from .result import Result

    by_name = {c.params["lens"]: c for c in sweep.cases}
    labels = {c.name: c.label for c in cat.lenses}
    figs = []
    if ranked:
        figs.append(fit_criteria_figure(ranked, list(used), out / "fit_criteria.png").name)
        profiles = {}
        for r in ranked:
            res = Result.load(out / "cases" / by_name[r.name].id)
            profiles[r.name] = (res.lens, res.surface)
        figs.append(fit_profiles_figure(profiles, out / "fit_profiles.png").name)
    model = scene["eye.model"]
    L = [f"# Lens fit: {cat.description or Path(cat.source).stem or 'catalogue'}", "",
         f"Eye `{eye_name}` ({model} eye, shape `{scene['eye.shape']}`, E_eye = {scene['eye.E']} MPa, "
         f"accuracy `{scene['accuracy']}`); catalogue `{cat.source or '(in memory)'}`, {len(cat.lenses)} lenses; "
         f"eyelens {__version__}.", "",
         "## Ranking (lower score is better)", "",
         "| rank | lens | score | " + " | ".join(f"{k} [{CRITERIA[k].unit}]" for k in CRITERIA)
         + r" | peak \|p\| at R [cm] |", "|---" * (4 + len(CRITERIA)) + "|"]
    for i, r in enumerate(ranked, 1):
        L.append(f"| {i} | `{r.name}` | {r.score:.3f} | "
                 + " | ".join(_fmt(k, r.values.get(k)) + (" (best)" if k in used and r.normalised[k] == 1.0 else "")
                              for k in CRITERIA)
                 + f" | {r.row.get('R_p_abs_max', float('nan')):.3f} |")
    if not ranked:
        L.append("| — | no lens converged | | " + " | " * len(CRITERIA) + " |")
    L += ["", "## Criteria and weights", "",
          "| criterion | meaning | unit | weight | in the score | catalogue best |", "|---|---|---|---|---|---|"]
    for k, c in CRITERIA.items():
        best = min((r.values[k] for r in ranked if k in r.values), default=None)
        L.append(f"| `{k}` | {c.meaning.replace('|', chr(92) + '|')} | {c.unit} | {weights.get(k, 0):g} | {'yes' if k in used else 'no'} | "
                 f"{_fmt(k, best)} |")
    L += ["", "Each criterion is a magnitude v ≥ 0 (no outward or inward displacement counts as 0). "
          "With best = its smallest value among the ranked lenses and a floor f below which the model "
          "does not resolve differences (1e-9 MPa for stresses and pressures, 1e-3 µm for displacements):",
          "", "    n = max(v, f) / max(best, f)        score = Σ w n / Σ w   (over the criteria in the score)",
          "", "so the best lens in every criterion scores 1, and a lens twice the best in every criterion "
          "scores 2. Set weights with `--weights NAME=W,...` or a `[weights]` table in the catalogue "
          "(a weight of 0 drops a criterion). Only converged lenses are ranked.", ""]
    L += [f"* {n}" for n in notes] + ([""] if notes else [])
    L += ["## Designs", "", "| lens | label | K [cm] | z_lens [cm] | R_lens [cm] | thickness | E [MPa] | ν |",
          "|---|---|---|---|---|---|---|---|"]
    for c in sweep.cases:
        d = _design(c.scene)
        L.append(f"| `{c.params['lens']}` | {labels[c.params['lens']]} | {d['K']:g} | {d['z_lens']:g} | "
                 f"{d['R_lens']:g} | {d['thickness']} | {d['E']:g} | {d['nu']:g} |")
    if unranked:
        L += ["", "## Not ranked", "", "| lens | status | error |", "|---|---|---|"]
        L += [f"| `{r['lens']}` | {r['status']} | {r.get('error_type') or ''}: {r.get('error') or ''} |"
              for r in unranked]
    if figs:
        L += ["", "## Figures", ""] + [f"![{f}]({f})" for f in figs]
        L += ["", "`fit_criteria.png`: each criterion divided by the catalogue's best (1 = best), and the score. "
              "`fit_profiles.png`: the suction pressure under each lens against the deformed radial position"
              + (", and the normal displacement of the ocular surface." if model == "elastic" else ".")]
    L += ["", "## How to read it", "", MEANING]
    path = out / "report.md"
    path.write_text("\n".join(L))
    return path
