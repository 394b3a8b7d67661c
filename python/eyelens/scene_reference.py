"""The scene-key reference, written from the key table (``eyelens scene`` prints it; docs/scene.md
is this text, and a test keeps them equal)."""
from __future__ import annotations

from .scene import ACCURACY, ALIASES, KEYS, PRESETS


def _fmt(v) -> str:
    return str(v).lower() if isinstance(v, bool) else f"{v:g}"


def reference_markdown() -> str:
    """The scene-key reference (docs/scene.md is this text; a test keeps them equal)."""
    lines = ["# Scene keys", "",
             "Generated from `eyelens.scene.KEYS` (`eyelens scene > docs/scene.md`).",
             "A scene file is TOML; dotted keys are TOML tables (`[lens]` then `E = 0.4`).",
             "A key is given once: a quoted `\"lens.E\" = 0.4` is the same key as `[lens] E = 0.3`, and a file "
             "(or dict) with both is refused. `--set` on the command line overrides the file; of two `--set` "
             "with the same key the last wins.",
             "Python callers may pass NumPy scalars, 0-d arrays and (for lists) arrays; they are checked as "
             "the Python values they hold. Input files: docs/robustness.md (input limits).",
             "Keys marked *preset* take their value from `accuracy` when not set.",
             "The scene files shipped with eyelens are reached by name from any folder (`eyelens run baseline`, "
             "`eyelens run paper/heterogeneous`, `eyelens sweep sweeps/E_lens`); `eyelens scene --list` lists "
             "them, `eyelens scene --check FILE` validates a scene, sweep or catalogue file.", "",
             "| key | default | unit | meaning |", "|---|---|---|---|"]
    for k in KEYS:
        d = k.default
        if d is None and k.name in PRESETS["balanced"]:
            d = "preset: " + " / ".join(_fmt(PRESETS[a][k.name]) for a in ACCURACY)
        lines.append(f"| `{k.name}` | {d if d is not None else '—'} | {k.unit} | {k.doc} |")
    lines += ["", "Presets (fast / balanced / accurate) fill `" + "`, `".join(PRESETS["balanced"]) + "`."]
    return "\n".join(lines + _aliases()) + "\n"


def _aliases() -> list[str]:
    lines = ["", "## Clinical aliases", "",
             "Keys in the units lens fitters use, accepted wherever scene keys are (files, dicts, `--set`, "
             "sweep grids, catalogues). Each sets the key it names, which the resolved scene (summary.json) "
             "and the case ids record; its range is that key's, converted. A quantity given under both names "
             "in one scene, `--set` list, sweep or catalogue entry is refused; `--set` overrides a file "
             "whichever names the two use.", "",
             "| alias | unit | is | range | meaning |", "|---|---|---|---|---|"]
    for a in ALIASES.values():
        (lo, _), (hi, _) = a.bounds()
        lines.append(f"| `{a.name}` | {a.unit} | {_fmt(a.factor)} × `{a.key}` | [{_fmt(lo)}, {_fmt(hi)}] | {a.doc} |")
    return lines
