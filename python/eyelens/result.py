"""The result of one scene: numbers, profiles, fields; saved to and loaded from a folder.

A result folder holds ``summary.json`` (headline numbers and the scene that ran),
``lens_profile.csv``, ``surface_profile.csv``, ``result.npz`` (everything) and, when the
fields were kept, ``fields.vtu`` for ParaView. Lengths in cm, stresses and pressures in MPa.
Folders are written to a temporary sibling and renamed, so a crash never leaves half a result.
"""
from __future__ import annotations

import json
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .files import commit_folder, json_default

GROUPS = ("lens", "surface", "fields", "strip", "history")


@dataclass
class Result:
    """Everything one run produced.

    Attributes
    ----------
    scene : the resolved scene (nested dict) that ran.
    summary : headline numbers (see ``docs/outputs.md``).
    lens : lens profiles on the lens reference grid ``s``: R, T, eta_r, eta_z, eta_n, eta_abs, p, p_fd.
    surface : ocular-surface profiles on the Gamma_out nodes ``r``: u_r, u_z, u_n, u_abs (and stresses).
    fields : mesh ``points``, ``triangles`` and nodal ``u``, ``S`` (S_rr, S_zz, S_tt, S_rz), ``S_eff``, ``u_n``.
    strip : stresses in the surface strip on a grid ``r`` x ``d``: S_tn, S_tt, S_eff.
    history : coupling history ``du``, ``dp``, ``omega``.
    """

    scene: dict
    summary: dict
    lens: dict = field(default_factory=dict)
    surface: dict = field(default_factory=dict)
    fields: dict = field(default_factory=dict)
    strip: dict = field(default_factory=dict)
    history: dict = field(default_factory=dict)

    @property
    def converged(self) -> bool:
        return bool(self.summary.get("converged", False))

    def __getitem__(self, key):
        return self.summary[key]

    # -- persistence ---------------------------------------------------------------------------
    def save(self, folder, *, vtu: bool | None = None) -> Path:
        """Write the result folder atomically and return its path."""
        folder = Path(folder)
        folder.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{folder.name}.", dir=folder.parent))
        try:
            self._write(tmp, vtu=self.scene.get("output", {}).get("vtu", True) if vtu is None else vtu)
            commit_folder(tmp, folder)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        return folder

    def _write(self, d: Path, vtu: bool):
        (d / "summary.json").write_text(json.dumps({**self.summary, "scene": self.scene}, indent=2,
                                                   default=json_default) + "\n")
        _write_csv(d / "lens_profile.csv", self.lens, "s")
        _write_csv(d / "surface_profile.csv", self.surface, "r")
        arrays = {f"{g}/{k}": np.asarray(v) for g in GROUPS for k, v in getattr(self, g).items()}
        np.savez_compressed(d / "result.npz", **arrays)
        if vtu and "points" in self.fields:
            self.to_meshio().write(d / "fields.vtu")

    @staticmethod
    def load(folder) -> "Result":
        folder = Path(folder)
        summary = json.loads((folder / "summary.json").read_text())
        scene = summary.pop("scene")
        groups: dict = {g: {} for g in GROUPS}
        with np.load(folder / "result.npz") as z:
            for key in z.files:
                g, k = key.split("/", 1)
                groups[g][k] = z[key]
        return Result(scene=scene, summary=summary, **groups)

    def to_meshio(self):
        """The fields as a ``meshio.Mesh`` of 6-node triangles (z = 0 plane, r -> x, z -> y)."""
        import meshio

        f = self.fields
        pts = np.column_stack([f["points"], np.zeros(len(f["points"]))])
        data = {}
        if "u" in f:
            data["u"] = np.column_stack([f["u"], np.zeros(len(f["u"]))])
        for i, name in enumerate(("S_rr", "S_zz", "S_tt", "S_rz")):
            if "S" in f:
                data[name] = f["S"][:, i]
        for name in ("S_eff", "u_n", "E"):
            if name in f and len(f[name]) == len(pts):
                data[name] = f[name]
        return meshio.Mesh(pts, [("triangle6", f["triangles"])], point_data=data)


def _write_csv(path: Path, cols: dict, first: str):
    cols = {k: v for k, v in cols.items() if np.ndim(v) == 1}  # profiles only, not scalars
    if first not in cols:
        return
    names = [first] + [k for k in cols if k != first]
    arr = np.column_stack([np.asarray(cols[k], dtype=float) for k in names])
    np.savetxt(path, arr, delimiter=",", header=",".join(names), comments="", fmt="%.10g")
