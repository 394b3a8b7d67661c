"""The Maki-Ross contact lens conforming to an ocular surface (paper Eqs odeT, odeRl, p).

A thin layer over the C++ solver (``cpp/lens.hpp``) and the lens's one Python face: it checks
the inputs (ranges, defaults and names of the scene keys lens.E, lens.nu, solver.rtol,
solver.atol, solver.lens_grid_step come from :data:`eyelens.scene.KEYS`), builds the core
options (:func:`options`) and the reference grid (:func:`default_grid`) and returns a
:class:`LensResult`; :func:`run` is the unchecked call the pipeline makes. The solver shoots on ``Sigma = R_lens'(0)`` with
CVODE from a series start at ``r0`` and evaluates the suction pressure exactly from the ODE state
(docs/derivations.md D4–D7).

Units: lengths and displacements in cm, thickness in micrometres (via :class:`Thickness`),
``E_lens`` and pressures in MPa.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import _core
from .errors import ParameterError, SolverError, check_range
from .geometry import EyeShape, LensShape, Thickness, check_fit
from .scene import check_key, default

INTEGRATORS = {
    "adams": _core.LensIntegrator.adams_fixed_point,
    "adams_newton": _core.LensIntegrator.adams_newton,
    "bdf": _core.LensIntegrator.bdf_newton,
}


@dataclass(frozen=True)
class LensResult:
    """The conforming lens on the reference grid ``s`` (read-only arrays).

    Attributes
    ----------
    s : reference radial coordinate of the lens [cm], from 0 to R_lens.
    R : deformed radial coordinate R_lens(s) [cm].
    T : scaled radial tension of Eqs (odeT, odeRl) [cm] (docs/derivations.md D4.1).
    eta_r, eta_z : lens displacement R - s and H(R) - g(s) [cm].
    eta_n : normal displacement eta . n with n = (-g', 1)/sqrt(1 + g'^2) (docs/derivations.md D14) [cm].
    eta_abs : |eta| [cm].
    p : suction pressure of Eq (p), exact from the ODE state [MPa]; p[0] is the closed-form limit.
    p_fd : the paper's second-order finite-difference p on the same grid, for comparison [MPa].
    Sigma : R_lens'(0), the shooting parameter.
    p0, p_edge : closed-form p at the apex and at the lens edge (docs/derivations.md D7.2, D7.3) [MPa].
    R_edge : deformed edge radius R_lens(R_lens) [cm].
    residual : T(R_lens) at the returned Sigma [cm].
    shoot_iterations : number of integrations in the shooting (bracket and Brent).
    rhs_evaluations : right-hand side evaluations in total.
    """

    s: np.ndarray
    R: np.ndarray
    T: np.ndarray
    eta_r: np.ndarray
    eta_z: np.ndarray
    eta_n: np.ndarray
    eta_abs: np.ndarray
    p: np.ndarray
    p_fd: np.ndarray
    Sigma: float
    p0: float
    p_edge: float
    R_edge: float
    residual: float
    shoot_iterations: int
    rhs_evaluations: int
    E_lens: float
    nu_lens: float

    @property
    def p_min(self) -> float:
        """Most negative suction pressure on the grid [MPa]."""
        return float(np.min(self.p))

    @property
    def s_p_min(self) -> float:
        """Reference coordinate of :attr:`p_min` [cm]."""
        return float(self.s[int(np.argmin(self.p))])


def default_grid(R_lens: float, spacing: float | None = None) -> np.ndarray:
    """Uniform reference grid from 0 to R_lens [cm], round(R_lens / spacing) >= 8 intervals
    (the grid of every solve; ``spacing`` is solver.lens_grid_step, default the paper's 0.001)."""
    spacing = _key("solver.lens_grid_step", spacing)
    n = max(int(round(R_lens / spacing)), 8)
    return np.linspace(0.0, R_lens, n + 1)


def _key(name: str, value):
    """``value`` checked as the scene key ``name``; None: the key's default."""
    value = check_key(name, value)
    return default(name) if value is None else value


def options(rtol: float | None = None, atol: float | None = None, *, r0: float = 1e-4,
            integrator: str = "adams", sigma_bracket: tuple = (0.95, 1.05), max_bracket_expansions: int = 6,
            max_surface_slope: float = 100.0, R_lens: float | None = None) -> _core.LensOptions:
    """The core's lens options, checked (scalar checks only: cheap). See :func:`solve`;
    ``R_lens`` bounds r0 (r0 <= 0.1 R_lens) when given. None: the scene key's default."""
    rtol, atol = _key("solver.rtol", rtol), _key("solver.atol", atol)
    r0_max = math.inf if R_lens is None else 0.1 * R_lens
    r0 = check_range("lens.r0", r0, 0.0, r0_max, lo_open=True, hi_name="0.1 lens.R_lens")
    max_surface_slope = check_range("lens.max_surface_slope", max_surface_slope, 1.0, 1e8)
    if integrator not in INTEGRATORS:
        raise ParameterError(f"lens.integrator = {integrator!r}: allowed values are {tuple(INTEGRATORS)}")
    if len(sigma_bracket) != 2:
        raise ParameterError(f"lens.sigma_bracket = {sigma_bracket!r}: expected (lo, hi)")
    lo = check_range("lens.sigma_bracket[0]", sigma_bracket[0], 0.0, 1.0, lo_open=True, hi_open=True)
    hi = check_range("lens.sigma_bracket[1]", sigma_bracket[1], 1.0, 10.0, lo_open=True)
    n_exp = int(check_range("lens.max_bracket_expansions", max_bracket_expansions, 0, 20))
    return _core.LensOptions(rtol=rtol, atol=atol, r0=r0, sigma_lo=lo, sigma_hi=hi,
                             max_bracket_expansions=n_exp, max_surface_slope=max_surface_slope,
                             integrator=INTEGRATORS[integrator])


def _check_grid(grid, R_lens: float) -> np.ndarray:
    try:
        s = np.asarray(grid, dtype=float)
    except (TypeError, ValueError) as e:
        raise ParameterError(f"lens.grid: expected a 1-D array of numbers ({e})") from None
    if s.ndim != 1 or s.size < 3:
        raise ParameterError(f"lens.grid: expected a 1-D array of at least 3 points, got shape {s.shape}")
    if not np.all(np.isfinite(s)):
        raise ParameterError("lens.grid: all points must be finite numbers")
    if s[0] != 0.0:
        raise ParameterError(f"lens.grid must start at 0 (the apex), got {s[0]!r}")
    if abs(s[-1] - R_lens) > 1e-12 * R_lens:
        raise ParameterError(f"lens.grid must end at lens.R_lens = {R_lens} cm, got {s[-1]!r}")
    if np.any(np.diff(s) <= 0):
        i = int(np.argmax(np.diff(s) <= 0)) + 1
        raise ParameterError(f"lens.grid must be strictly increasing (index {i}: {s[i - 1]!r} -> {s[i]!r})")
    s = s.copy()
    s[-1] = R_lens
    return s


def _check_types(eye_shape, lens_shape, thickness, delta):
    for name, obj, cls in (("eye", eye_shape, EyeShape), ("lens", lens_shape, LensShape),
                           ("lens.thickness", thickness, Thickness)):
        if not isinstance(obj, cls):
            raise ParameterError(f"{name}: expected an eyelens.geometry.{cls.__name__}, got {type(obj).__name__}")
    if delta is not None and not isinstance(delta, _core.EvenSpline):
        raise ParameterError(f"delta: expected None or an eyelens._core.EvenSpline, got {type(delta).__name__}")


def _frozen(a) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.flags.writeable = False
    return a


def solve(eye_shape: EyeShape, lens_shape: LensShape, thickness: Thickness, E_lens: float = default("lens.E"),
          nu_lens: float = default("lens.nu"), grid=None, delta=None, *, rtol: float | None = None,
          atol: float | None = None,
          r0: float = 1e-4, integrator: str = "adams", sigma_bracket: tuple = (0.95, 1.05),
          max_bracket_expansions: int = 6, max_surface_slope: float = 100.0) -> LensResult:
    """Solve the lens on the surface H = h + delta.

    Parameters
    ----------
    eye_shape : the ocular surface h.
    lens_shape : the lens posterior g and its reference radius R_lens.
    thickness : the thickness profile tau.
    E_lens : Young's modulus of the lens [MPa]: the scene key lens.E (range and default there).
    nu_lens : Poisson's ratio of the lens: the scene key lens.nu.
    grid : reference grid, strictly increasing from 0 to R_lens [cm]; default
        :func:`default_grid` (spacing 0.001 cm).
    delta : None (rigid eye) or an even spline of the surface displacement, H = h + delta.
    rtol, atol : CVODE tolerances: the scene keys solver.rtol and solver.atol (None: their
        defaults, 1e-10 and 1e-16). T is ~1e-6 cm at r0, so atol must be far below 1e-8 rtol
        for rtol to govern the error in Sigma.
    r0 : start of the integration from the series, in (0, 0.1 R_lens] [cm].
    integrator : ``"adams"`` (fixed point, default), ``"adams_newton"`` or ``"bdf"``.
    sigma_bracket : initial shooting bracket for Sigma.
    max_bracket_expansions : how often the bracket may be widened if F does not change sign.
    max_surface_slope : a lens that reaches |H'| >= this has left the usable surface.

    Returns
    -------
    LensResult

    Raises
    ------
    ParameterError
        On bad input (the message names the parameter and the allowed range).
    SolverError
        When no trustworthy Sigma exists (no root, the lens leaves the surface, CVODE failure).
    """
    _check_types(eye_shape, lens_shape, thickness, delta)
    check_fit(eye_shape, lens_shape)
    thickness.check_covers(lens_shape.R_lens)
    E_lens, nu_lens = check_key("lens.E", E_lens), check_key("lens.nu", nu_lens)
    opt = options(rtol, atol, r0=r0, integrator=integrator, sigma_bracket=sigma_bracket,
                  max_bracket_expansions=max_bracket_expansions, max_surface_slope=max_surface_slope,
                  R_lens=lens_shape.R_lens)
    s = default_grid(lens_shape.R_lens) if grid is None else _check_grid(grid, lens_shape.R_lens)
    return run(eye_shape, lens_shape, thickness, E_lens, nu_lens, s, delta, opt)


def run(eye_shape: EyeShape, lens_shape: LensShape, thickness: Thickness, E_lens: float, nu_lens: float,
        grid: np.ndarray, delta, opt: _core.LensOptions) -> LensResult:
    """:func:`solve` without its checks, for inputs already checked (a :class:`~eyelens.scene.Scene`'s,
    with ``opt`` from :func:`options` and ``grid`` from :func:`default_grid`); the core still makes
    its own sanity checks."""
    try:
        sol = _core.solve_lens(eye_shape.core, delta, lens_shape.core, thickness.core, E_lens, nu_lens,
                               grid, opt)
    except _core.SolverFailure as e:
        raise SolverError(str(e)) from None
    except ValueError as e:  # std::invalid_argument from checks only the core can make (H'(0) = 0)
        raise ParameterError(str(e)) from None

    eta_r, eta_z = np.asarray(sol.eta_r), np.asarray(sol.eta_z)
    return LensResult(
        s=_frozen(sol.s), R=_frozen(sol.R), T=_frozen(sol.T), eta_r=_frozen(eta_r), eta_z=_frozen(eta_z),
        eta_n=_frozen(sol.eta_n), eta_abs=_frozen(np.hypot(eta_r, eta_z)), p=_frozen(sol.p),
        p_fd=_frozen(sol.p_fd), Sigma=sol.Sigma, p0=sol.p0, p_edge=sol.p_edge, R_edge=sol.R_edge,
        residual=sol.residual, shoot_iterations=sol.shoot_iterations, rhs_evaluations=sol.rhs_evaluations,
        E_lens=E_lens, nu_lens=nu_lens)


def solve_rigid(eye_shape: EyeShape, lens_shape: LensShape, thickness: Thickness, E_lens: float = default("lens.E"),
                nu_lens: float = default("lens.nu"), grid=None, rtol: float | None = None,
                atol: float | None = None) -> LensResult:
    """The lens on the undeformed (rigid) eye, H = h. See :func:`solve` for the parameters."""
    return solve(eye_shape, lens_shape, thickness, E_lens, nu_lens, grid, None, rtol=rtol, atol=atol)
