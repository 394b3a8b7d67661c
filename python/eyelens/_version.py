"""The version of eyelens and of its solver: a leaf module, imported by the package and by
:mod:`eyelens.provenance`.

A built wheel carries ``_build_version.py``, written by the build from the git tag
(setuptools_scm, pyproject.toml); the source tree used with ``PYTHONPATH=python`` has none and
reports :data:`FALLBACK`, as a build without a tag or without git does (a test checks that the
two fallbacks agree)."""

FALLBACK = "0.1.0"
try:
    from ._build_version import __version__
except ImportError:
    __version__ = FALLBACK
# Bump when a change moves numbers (a solver fix, a changed tolerance or formula) without a new
# __version__: a resumed sweep recomputes the cases that another (version, revision) computed.
SOLVER_REVISION = 1
