"""eyelens: a soft contact lens on the open eye.

The Maki-Ross thin-shell lens (a singular ODE boundary-value problem solved by shooting)
coupled to an axisymmetric linear-elastic eye (P2 finite elements) by a staggered fixed point,
after Carichino, Maki, Ross et al., "Quantifying Ocular Surface Changes with Contact Lens Wear".

Units at the Python boundary: lengths in cm, thickness tau in micrometres, moduli and
pressures in MPa.
"""
from ._version import SOLVER_REVISION, __version__  # noqa: F401
from .errors import EyelensError, ParameterError, SolverError  # noqa: E402
from .scene import Scene  # noqa: E402


def solve(scene=None, *, progress=None, cache=True):
    """Solve a scene and return its :class:`~eyelens.result.Result`; see :func:`eyelens.pipeline.solve`.

    ``scene``: a :class:`Scene`, a dict of scene keys (docs/scene.md), a TOML path, or None for
    the paper's baseline. Lengths in cm, thickness in um, moduli and pressures in MPa.
    ``cache=False``: do not use the persistent mesh cache (docs/cache.md).

    >>> import eyelens
    >>> r = eyelens.solve({"eye": {"model": "rigid"}, "lens": {"E": 0.2}})   # no FE: the lens alone
    >>> f"{r['p0']:.4e} MPa", r["n_vertices"]
    ('6.0726e-05 MPa', 0)

    Safe to call from several threads at once: each result is the one a serial call gives, bit
    for bit, and the threads overlap in the C++ core (which releases the GIL).
    """
    from .pipeline import solve as _solve

    return _solve(scene, progress=progress, cache=cache)


__all__ = ["Scene", "solve", "EyelensError", "ParameterError", "SolverError"]
