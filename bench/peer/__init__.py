"""The paper's own pipeline, re-built as a peer benchmark for eyelens.

FreeFem++ solves the eye (one process per coupling iteration, files in between), scipy solves
the lens, and a Python loop couples them, as in Carichino, Maki, Ross et al., "Numerical
methods". Entry point: ``bench/peer_freefem.py``.
"""
