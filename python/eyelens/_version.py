"""The version of eyelens and of its solver: a leaf module, imported by the package and by
:mod:`eyelens.provenance` (pyproject.toml's ``version`` must equal ``__version__``; a test checks)."""

__version__ = "0.1.0"
# Bump when a change moves numbers (a solver fix, a changed tolerance or formula) without a new
# __version__: a resumed sweep recomputes the cases that another (version, revision) computed.
SOLVER_REVISION = 1
