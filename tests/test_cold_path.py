"""Nothing imported or written that the scene does not ask for: no matplotlib for `eyelens run`
without figures, result.npz uncompressed unless output.npz_compress."""
from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import numpy as np
import pytest

import eyelens
from eyelens.result import Result

SRC = str(Path(eyelens.__file__).resolve().parents[1])  # the eyelens under test: checkout or venv

RUN = textwrap.dedent("""
    import sys
    from eyelens.cli import main
    rc = main(["run", "--quiet", "--set", "accuracy=fast", "--set", "output.figures=false",
               "--set", "output.vtu=false", "--out", sys.argv[1]])
    print(rc, "matplotlib" in sys.modules)
""")


def test_run_without_figures_does_not_import_matplotlib(tmp_path):
    out = subprocess.run([sys.executable, "-c", RUN, str(tmp_path / "out")], capture_output=True, text=True,
                         timeout=120, env={**os.environ, "PYTHONPATH": SRC, "MPLBACKEND": "Agg"})
    assert out.stdout.split()[-2:] == ["0", "False"], out.stderr
    assert not (tmp_path / "out" / "standard.png").exists() and (tmp_path / "out" / "result.npz").exists()


@pytest.fixture(scope="module")
def fast():
    return eyelens.solve({"accuracy": "fast", "output": {"strip": False}})


@pytest.mark.parametrize("compress, method", [(None, zipfile.ZIP_STORED), (False, zipfile.ZIP_STORED),
                                              (True, zipfile.ZIP_DEFLATED)])
def test_npz_is_stored_unless_compression_is_asked_for(tmp_path, fast, compress, method):
    scene = dict(fast.scene)
    if compress is not None:
        scene["output"] = {**scene.get("output", {}), "npz_compress": compress}
    r = Result(scene=scene, summary=fast.summary, lens=fast.lens, surface=fast.surface, fields=fast.fields,
               strip=fast.strip, history=fast.history)
    folder = r.save(tmp_path / "r", vtu=False)
    with zipfile.ZipFile(folder / "result.npz") as z:
        assert {i.compress_type for i in z.infolist()} == {method}
    back = Result.load(folder)
    for g in ("lens", "surface", "fields"):
        for k, v in getattr(fast, g).items():
            np.testing.assert_array_equal(getattr(back, g)[k], v)
