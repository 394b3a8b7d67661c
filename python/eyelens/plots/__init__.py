"""Figures (matplotlib, rendered off-screen to PNG).

Each figure function takes model objects and an output path, writes one PNG and returns the
path. The figures are built on ``matplotlib.figure.Figure`` objects and saved through their own
Agg canvas, so importing this package or drawing never selects a backend, never imports
pyplot and never changes ``matplotlib.rcParams`` (settings are applied with ``rc_context``).

* :mod:`eyelens.plots.geometry`: ocular surfaces and lenses, thickness profile, mesh,
  heterogeneous Young's modulus.
* :mod:`eyelens.plots.results`: the paper's Figures "standard" and "stresses" of one result,
  and the figures `eyelens run` writes.
* :mod:`eyelens.plots.deformed`: the deformed lens on the deformed eye (exaggerated).
* :mod:`eyelens.plots.raster`: fields of the eye as images, the mesh located once per result.
* :mod:`eyelens.plots.style`: units, colour keys, fixed label positions, ticks drawn without
  matplotlib's Tick objects, the scene caption.
* :mod:`eyelens.plots.paper`: the paper's parameter studies (material, thickness, shapes, mesh).
* :mod:`eyelens.plots.sweep`: a sweep's headline outputs against each swept parameter.
* :mod:`eyelens.plots.fit`: a lens fit's normalised criteria and the profiles under each lens.
"""
from pathlib import Path


def save(fig, path, dpi: int = 120, layout: bool = True, fast: bool = False) -> Path:
    """Lay out and write ``fig`` (a ``matplotlib.figure.Figure``) to ``path`` with its own Agg
    canvas; return the path. ``layout=False``: the figure placed its axes itself (tight layout
    measures every text, a third of the time of a many-panel figure). ``fast``: zlib level 1 instead
    of 6, half the encoding time of a megapixel PNG for a file ~25 % larger."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    FigureCanvasAgg(fig)  # the figure's own canvas: pyplot and the user's backend stay untouched
    if layout and fig.get_layout_engine() is None:  # figures built with a layout engine keep theirs
        fig.tight_layout()
    fig.savefig(path, dpi=dpi, pil_kwargs={"compress_level": 1} if fast else None)
    return path
