"""Tables of the outputs: the columns of a profile under their names with units, and pandas
DataFrames / xarray Datasets of them when the optional extra ``eyelens[frames]`` is installed.

The column names are :func:`eyelens.units.column`'s, so a DataFrame and the CSV file of the
same output have the same columns.
"""
from __future__ import annotations

import importlib

import numpy as np

from . import units

EXTRA = "frames"  # pyproject.toml: [project.optional-dependencies] frames = pandas, xarray


def require(module: str):
    """``import module`` (pandas or xarray), or one ImportError line naming the extra.

    >>> require("numpy").__name__
    'numpy'
    """
    try:
        return importlib.import_module(module)
    except ImportError:
        raise ImportError(f"{module} is needed for DataFrames and Datasets and is not installed: "
                          f"pip install 'eyelens[{EXTRA}]'") from None


def profile_columns(cols: dict, first: str) -> dict[str, np.ndarray]:
    """The profiles (1-D arrays) of ``cols``, ``first`` (the abscissa) leading, under their
    column names; empty when there is no ``first`` (a rigid eye has no surface profile).

    >>> list(profile_columns({"r": [0.0, 0.1], "u_n": [1e-5, 2e-5], "Sigma": 1.0}, "r"))
    ['r_cm', 'u_n_cm']
    """
    arrays = {k: v for k, v in cols.items() if np.ndim(v) == 1}  # profiles, not the scalars
    if first not in arrays:
        return {}
    names = [first] + [k for k in arrays if k != first]
    return {units.column(k): np.asarray(arrays[k], dtype=float) for k in names}


def profile_frame(cols: dict, first: str):
    """:func:`profile_columns` as a pandas DataFrame."""
    return require("pandas").DataFrame(profile_columns(cols, first))
