"""Figures (matplotlib, rendered off-screen to PNG).

Each figure function takes model objects and an output path, writes one PNG and returns the
path. The figures are built on ``matplotlib.figure.Figure`` objects, so importing this package
neither selects a GUI backend nor touches pyplot's global state.

* :mod:`eyelens.plots.geometry`: ocular surfaces and lenses, thickness profile, mesh,
  heterogeneous Young's modulus.
"""
