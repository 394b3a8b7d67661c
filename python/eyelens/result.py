"""The result of one scene: numbers, profiles, fields; saved to and loaded from a folder.

A result folder holds ``summary.json`` (headline numbers and the scene that ran),
``lens_profile.csv``, ``surface_profile.csv``, ``result.npz`` (everything) and, when the
fields were kept, ``fields.vtu`` for ParaView, the figures when asked, and ``manifest.json``
(the checksum of every file; :mod:`eyelens.folders`). Lengths in cm, stresses and pressures in MPa.
A folder is committed whole (a kill leaves the old one or the new one), replaces only an
earlier eyelens folder and only when asked, and is verified when loaded.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import folders
from .errors import ParameterError
from .files import json_default

GROUPS = ("lens", "surface", "fields", "strip", "history")
RESULT_KINDS = ("result", "case")  # folders that may hold a result: eyelens run's, a sweep case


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

    @property
    def provenance(self) -> dict:
        """What produced this result: versions, git commit, platform, UTC time."""
        return self.summary.get("provenance", {})

    # -- persistence ---------------------------------------------------------------------------
    def save(self, folder, *, overwrite: bool = False, replace_converged: bool = False,
             vtu: bool | None = None, extras=None) -> Path:
        """Write the result folder in one commit and return its path.

        Parameters
        ----------
        folder : a new folder, an empty one, or (with ``overwrite``) an earlier eyelens folder.
            Anything else raises :class:`~eyelens.errors.ParameterError` and is left untouched.
        overwrite : replace an earlier eyelens folder (atomically: it stays complete until the
            new one is).
        replace_converged : let a result that did not converge replace a converged one (else
            :class:`KeptConverged` is raised and nothing changes, even with ``overwrite``).
        vtu : write ``fields.vtu`` (default: the scene's ``output.vtu``).
        extras : ``extras(result, folder)`` writes more files (the figures) into the folder
            before it is committed, so they belong to the same commit.
        """
        path = folders.check_target(folder, overwrite=overwrite)
        old = folders.read_manifest(path) if path.is_dir() else None
        if old and old.get("converged") and not self.converged and not replace_converged:
            raise KeptConverged(f"{str(folder)!r} holds a converged result and this one did not converge: "
                                "kept the old one (replace_converged=True replaces it)")
        vtu = self.scene.get("output", {}).get("vtu", True) if vtu is None else vtu
        with folders.staged(path, "result", overwrite=overwrite, meta={"converged": self.converged}) as d:
            self.write_files(d, vtu=vtu)
            if extras is not None:
                extras(self, d)
        return path

    def write_files(self, d: Path, vtu: bool):
        """The result's files into the folder ``d`` (no manifest: :meth:`save` commits)."""
        (d / "summary.json").write_text(json.dumps({**self.summary, "scene": self.scene}, indent=2,
                                                   default=json_default) + "\n")
        _write_csv(d / "lens_profile.csv", self.lens, "s")
        _write_csv(d / "surface_profile.csv", self.surface, "r")
        arrays = {f"{g}/{k}": np.asarray(v) for g in GROUPS for k, v in getattr(self, g).items()}
        from .scene import default

        compress = self.scene.get("output", {}).get("npz_compress", default("output.npz_compress"))
        (np.savez_compressed if compress else np.savez)(d / "result.npz", **arrays)
        if vtu and "points" in self.fields:
            self.to_meshio().write(d / "fields.vtu")

    @staticmethod
    def load(folder) -> "Result":
        """Read a result folder back; a folder that is not one, or is damaged, raises ParameterError.

        >>> import tempfile, eyelens
        >>> r = eyelens.solve({"eye": {"model": "rigid"}})      # the lens alone: milliseconds
        >>> folder = r.save(tempfile.mkdtemp() + "/rigid")
        >>> back = Result.load(folder)
        >>> back["p0"] == r["p0"], back.converged
        (True, True)
        """
        folder = Path(folder)
        problem = folders.verify(folder)
        if problem is not None:
            raise ParameterError(f"not a complete eyelens result: {problem}")
        m = folders.read_manifest(folder)
        if m.get("kind") not in RESULT_KINDS or "summary.json" not in m["files"]:
            raise ParameterError(f"{str(folder)!r} is an eyelens {m.get('kind')} folder without a result")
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


class KeptConverged(ParameterError):
    """Saving a result that did not converge would have replaced a converged one."""


def _write_csv(path: Path, cols: dict, first: str):
    cols = {k: v for k, v in cols.items() if np.ndim(v) == 1}  # profiles only, not scalars
    if first not in cols:
        return
    names = [first] + [k for k in cols if k != first]
    arr = np.column_stack([np.asarray(cols[k], dtype=float) for k in names])
    np.savetxt(path, arr, delimiter=",", header=",".join(names), comments="", fmt="%.10g")
