"""Hernquist (1990) dark-matter halo, sampled from its isotropic distribution function.

The cuspy equilibrium test of DESIGN §4 (gravity only; the optional gas in hydrostatic
equilibrium is a later addition): the density profile must not drift and energy must be
conserved.

References
----------
Hernquist (1990), ApJ 356, 359: density (eq. 2), enclosed mass (eq. 3), potential (eq. 5),
isotropic velocity dispersion (eq. 10), isotropic distribution function f(E) (eq. 17);
Springel, Di Matteo & Hernquist (2005), MNRAS 361, 776, eq. 2, for the Hernquist scale radius that
matches an NFW halo.

Units
-----
galsph's default astrophysical units (DESIGN §2.1): 1 kpc, 1e10 Msun, 1 km/s, G from astropy
(about 43009 kpc (km/s)^2 / 1e10 Msun); the time unit is 0.978 Gyr. Options are given in
Msun and kpc and converted through :class:`galsph.units.UnitSystem`.

Model and sampling
------------------
``mass`` is Hernquist's M, the total mass of the untruncated profile
rho(r) = M a / (2 pi r (r + a)^3). The halo is truncated at r_max (default 20 a, which holds
M (20/21)^2 = 0.907 M): radii are drawn by inverting M(<r) / M = r^2 / (r + a)^2 with the
uniform deviate renormalised to [0, M(<r_max) / M], and every particle gets the mass
M(<r_max) / N, so the particles follow the untruncated profile exactly inside r_max. Speeds are
drawn at each radius from p(v) ~ f(Phi(r) + v^2/2) v^2 on [0, v_esc(r)] by rejection
(vectorised; a loop over rounds only). The truncation leaves the forces inside r_max unchanged
(shell theorem); only orbits reaching beyond r_max feel it, so the model is in equilibrium up to
the few per cent of mass near the edge.

Defaults (Milky-Way-like halo)
------------------------------
M = 1e12 Msun and a = 30 kpc: an NFW halo of 1e12 Msun with concentration c ~ 10 has
r_s ~ 20 kpc, and Springel et al. (2005, eq. 2) give the matching a = r_s sqrt(2 [ln(1 + c)
- c / (1 + c)]) ~ 35 kpc; 30 kpc is the rounder value commonly used. r_max = 20 a = 600 kpc.

Recommended run (``make_ic`` writes it into the parameter layer)
----------------------------------------------------------------
- Half-mass radius r_h = (1 + sqrt 2) a = 72.4 kpc; crossing (dynamical) time there
  ``t_cross = r_h / sqrt(G M / r_h)`` = 0.297 time units (0.290 Gyr) for the defaults.
- ``TimeIntegration: time_end`` = 10 t_cross (2.9 Gyr), ``dt_max`` = t_cross / 64 (4.5 Myr);
  ``Snapshots: delta_time`` = t_cross; ``Statistics: delta_time`` = t_cross / 10.
- Softening (Plummer-equivalent): a quarter of the mean interparticle spacing inside r_h,
  ``eps = 0.25 r_h (8 pi / (3 N))^(1/3)`` = 1.71 kpc (0.057 a) for N = 1e4; see
  :func:`recommended_softening`.

Options (``galsph ic hernquist``): ``-n/--n-particles`` (10000), ``--seed`` (0), ``--mass``
(Msun, 1e12), ``--scale-radius`` (kpc, 30), ``--r-max`` (units of a, 20), ``--softening``
(kpc, default recommended).
"""

from __future__ import annotations

import numpy as np

from galsph.scenes import (SceneIC, dark_matter_ic, isotropic_directions, options_from_args,
                           run_parameter_layer)
from galsph.units import KPC_IN_CM, MSUN_IN_G, UnitSystem

NAME = "hernquist"
DESCRIPTION = "Hernquist (1990) dark-matter halo from its isotropic DF (kpc, 1e10 Msun, km/s)"
PHYSICS = {"gravity": "isolated", "hydro": "off", "cosmology": "off"}

DEFAULT_N_PARTICLES = 10_000
DEFAULT_MASS_MSUN = 1e12
DEFAULT_SCALE_RADIUS_KPC = 30.0
DEFAULT_R_MAX = 20.0
"""Truncation radius in units of the scale radius a."""
SOFTENING_SPACING_FRACTION = 0.25
RUN_CROSSING_TIMES = 10.0
DT_MAX_PER_CROSSING_TIME = 64
STATISTICS_PER_CROSSING_TIME = 10
_ENVELOPE_SAFETY = 1.05
"""Rejection envelope = this factor times the maximum of f(E) v^2 found by ternary search."""


# --- analytic profile (Hernquist 1990) ---

def density(r, mass: float, scale: float):
    """Mass density rho(r) = M a / (2 pi r (r + a)^3) (Hernquist 1990, eq. 2)."""
    r = np.asarray(r, dtype=np.float64)
    return mass * scale / (2.0 * np.pi * r * (r + scale) ** 3)


def enclosed_mass(r, mass: float, scale: float):
    """Mass inside radius r: M(<r) = M r^2 / (r + a)^2 (Hernquist 1990, eq. 3)."""
    r = np.asarray(r, dtype=np.float64)
    return mass * r ** 2 / (r + scale) ** 2


def potential(r, mass: float, scale: float, G: float):
    """Gravitational potential Phi(r) = -G M / (r + a) (Hernquist 1990, eq. 5)."""
    r = np.asarray(r, dtype=np.float64)
    return -G * mass / (r + scale)


def velocity_dispersion_squared(r, mass: float, scale: float, G: float):
    """One-dimensional velocity dispersion squared of the isotropic model (Hernquist 1990, eq. 10).

    sigma^2 = G M / (12 a) {12 r (r + a)^3 / a^4 ln((r + a) / r)
                            - r / (r + a) [25 + 52 r/a + 42 (r/a)^2 + 12 (r/a)^3]}.
    The two terms cancel at large r (relative loss ~ (r/a)^4 eps_machine): fine to r ~ 1e3 a.
    """
    x = np.asarray(r, dtype=np.float64) / scale
    bracket = (12.0 * x * (1.0 + x) ** 3 * np.log1p(1.0 / x)
               - x / (1.0 + x) * (25.0 + 52.0 * x + 42.0 * x ** 2 + 12.0 * x ** 3))
    return G * mass / (12.0 * scale) * bracket


def distribution_function(energy, mass: float, scale: float, G: float):
    """Isotropic distribution function f(E) of the Hernquist model (Hernquist 1990, eq. 17).

    f(E) = M / (8 sqrt(2) pi^3 a^3 v_g^3) (1 - q^2)^{-5/2}
           [3 arcsin q + q (1 - q^2)^{1/2} (1 - 2 q^2) (8 q^4 - 8 q^2 - 3)],
    q = sqrt(-E a / (G M)), v_g = sqrt(G M / a); E is the specific energy (negative for bound
    orbits; f = 0 for E >= 0). The bracket cancels to 128/5 q^5 + ... at small q, where its
    Taylor series is used instead (q < 0.1).
    Normalised so that rho(r) = 4 pi int_0^{v_esc} f(Phi + v^2/2) v^2 dv.
    """
    energy = np.asarray(energy, dtype=np.float64)
    q2 = np.clip(-energy * scale / (G * mass), 0.0, 1.0)
    q = np.sqrt(q2)
    with np.errstate(divide="ignore", invalid="ignore"):
        closed = (3.0 * np.arcsin(q) + q * np.sqrt(1.0 - q2) * (1.0 - 2.0 * q2)
                  * (8.0 * q2 ** 2 - 8.0 * q2 - 3.0))
        series = q ** 5 * (128.0 / 5.0 + q2 * (-192.0 / 7.0 + q2 * (16.0 / 3.0 + q2 * (
            8.0 / 11.0 + q2 * 3.0 / 13.0))))
        bracket = np.where(q < 0.1, series, closed)
        v_g = np.sqrt(G * mass / scale)
        f = (mass / (8.0 * np.sqrt(2.0) * np.pi ** 3 * scale ** 3 * v_g ** 3)
             * bracket / (1.0 - q2) ** 2.5)
    return np.where(energy < 0.0, f, 0.0)


def potential_energy(mass: float, scale: float, G: float, r_max: float = np.inf):
    """Self-gravitational potential energy of the profile truncated at radius ``r_max``.

    W = -int_0^R G M(<r) dM / r = -2 G M^2 a [1 / (12 a^2) + F(R + a)] with
    F(u) = -1/(2 u^2) + 2a/(3 u^3) - a^2/(4 u^4); W = -G M^2 / (6 a) untruncated.
    """
    a = scale
    u = r_max + a
    primitive = 0.0 if np.isinf(u) else (-0.5 / u ** 2 + 2.0 * a / (3.0 * u ** 3)
                                         - a ** 2 / (4.0 * u ** 4))
    return -2.0 * G * mass ** 2 * a * (1.0 / (12.0 * a ** 2) + primitive)


def half_mass_radius(scale: float) -> float:
    """Radius holding half the (untruncated) mass: r_h = (1 + sqrt 2) a."""
    return (1.0 + np.sqrt(2.0)) * scale


def half_mass_crossing_time(mass: float, scale: float, G: float) -> float:
    """Crossing (dynamical) time at the half-mass radius, t_cross = r_h / sqrt(G M / r_h).

    M is the total (untruncated) mass, r_h = (1 + sqrt 2) a; the same definition as
    :func:`galsph.scenes.plummer.half_mass_crossing_time`. The circular orbital period at r_h
    is 2 pi sqrt(2) t_cross = 8.9 t_cross.
    """
    r_h = half_mass_radius(scale)
    return float(np.sqrt(r_h ** 3 / (G * mass)))


def recommended_softening(n_particles: int, scale: float) -> float:
    """Plummer-equivalent softening: a quarter of the mean interparticle spacing inside r_h.

    ``eps = 0.25 r_h (8 pi / (3 N))^{1/3}``: the rule of :mod:`galsph.scenes.plummer` (see
    :func:`galsph.scenes.plummer.recommended_softening` for the reasoning), which gives
    eps = 0.057 a (1.71 kpc for a = 30 kpc) at N = 1e4. It resolves the cusp down to r ~ 2 eps
    ~ 0.1 a, which holds M (0.1/1.1)^2 = 0.8 per cent of the mass (80 particles at N = 1e4):
    inside that radius the cusp is softened and flattens over the run, as it does in any halo
    of this N.
    """
    r_h = half_mass_radius(scale)
    spacing = r_h * (8.0 * np.pi / (3.0 * n_particles)) ** (1.0 / 3.0)
    return float(SOFTENING_SPACING_FRACTION * spacing)


# --- sampling ---

def _speed_weight(q_v, potential_r, v_escape, mass, scale, G):
    """f(E) q_v^2 with E = Phi + (q_v v_esc)^2 / 2: the unnormalised density of q_v = v / v_esc."""
    energy = potential_r + 0.5 * (q_v * v_escape) ** 2
    return distribution_function(energy, mass, scale, G) * q_v ** 2


def _speed_weight_maximum(potential_r, v_escape, mass, scale, G, iterations=60):
    """Largest f(E) q_v^2 over q_v in [0, 1], per particle, by a vectorised ternary search.

    The weight is unimodal in q_v (q_v^2 rises, f(E) falls with E); 60 rounds narrow the
    bracket to (2/3)^60 ~ 3e-11.
    """
    low = np.zeros_like(potential_r)
    high = np.ones_like(potential_r)
    for _ in range(iterations):
        left = low + (high - low) / 3.0
        right = high - (high - low) / 3.0
        rising = (_speed_weight(left, potential_r, v_escape, mass, scale, G)
                  < _speed_weight(right, potential_r, v_escape, mass, scale, G))
        low = np.where(rising, left, low)
        high = np.where(rising, high, right)
    return _speed_weight(0.5 * (low + high), potential_r, v_escape, mass, scale, G)


def sample_hernquist(n: int, seed: int = 0, mass: float = 1.0, scale: float = 1.0,
                     G: float = 1.0, r_max: float = DEFAULT_R_MAX):
    """Positions, velocities and masses of an isotropic Hernquist halo truncated at ``r_max`` a.

    Radii by inverting M(<r)/M = r^2/(r + a)^2 with the deviate renormalised to the truncated
    mass; speeds by rejection on f(Phi + v^2/2) v^2 (Hernquist 1990, eq. 17) under an envelope
    1.05 times its per-particle maximum; isotropic directions. Every particle has mass
    M(<r_max a) / n. The centre of mass is moved to rest at the origin.

    Parameters
    ----------
    n : int
        Number of particles.
    seed : int
        Seed of ``numpy.random.default_rng``.
    mass, scale, G : float
        Hernquist's M (untruncated total mass), a, and G, in one consistent unit system.
    r_max : float
        Truncation radius in units of ``scale``.

    Returns
    -------
    positions (n, 3), velocities (n, 3), masses (n,)
    """
    if not r_max > 0:
        raise ValueError(f"hernquist: r_max must be positive, got {r_max!r}")
    rng = np.random.default_rng(seed)
    mass_fraction = (r_max / (r_max + 1.0)) ** 2
    root = np.sqrt(rng.uniform(0.0, mass_fraction, n))
    r = scale * root / (1.0 - root)
    positions = r[:, None] * isotropic_directions(rng, n)

    potential_r = potential(r, mass, scale, G)
    v_escape = np.sqrt(-2.0 * potential_r)
    envelope = _ENVELOPE_SAFETY * _speed_weight_maximum(potential_r, v_escape, mass, scale, G)
    q_v = np.empty(n)
    todo = np.arange(n)
    while todo.size:
        trial = rng.uniform(0.0, 1.0, todo.size)
        weight = _speed_weight(trial, potential_r[todo], v_escape[todo], mass, scale, G)
        if np.any(weight > envelope[todo]):
            raise RuntimeError("hernquist: f(E) v^2 exceeded its rejection envelope; the "
                               "ternary-search maximum is wrong")
        accept = rng.uniform(0.0, 1.0, todo.size) * envelope[todo] < weight
        q_v[todo[accept]] = trial[accept]
        todo = todo[~accept]
    velocities = (q_v * v_escape)[:, None] * isotropic_directions(rng, n)

    masses = np.full(n, mass * mass_fraction / n)
    positions -= np.average(positions, axis=0, weights=masses)
    velocities -= np.average(velocities, axis=0, weights=masses)
    return positions, velocities, masses


# --- the scene interface (galsph.scenes) ---

def recommended_parameters(units: UnitSystem, mass: float, scale: float,
                           softening: float) -> dict:
    """The parameter layer of a Hernquist run; ``mass``, ``scale``, ``softening`` in ``units``."""
    t_cross = half_mass_crossing_time(mass, scale, units.G)
    return run_parameter_layer(units, False, RUN_CROSSING_TIMES * t_cross,
                               t_cross / DT_MAX_PER_CROSSING_TIME, t_cross,
                               t_cross / STATISTICS_PER_CROSSING_TIME,
                               Gravity={"softening_dm": float(softening)})


def add_arguments(parser) -> None:
    """Add the Hernquist options to an argparse parser."""
    parser.add_argument("-n", "--n-particles", type=int, default=DEFAULT_N_PARTICLES,
                        help=f"number of particles (default {DEFAULT_N_PARTICLES})")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument("--mass", type=float, default=DEFAULT_MASS_MSUN,
                        help="Hernquist total mass M of the untruncated profile, in Msun "
                             f"(default {DEFAULT_MASS_MSUN:g})")
    parser.add_argument("--scale-radius", type=float, default=DEFAULT_SCALE_RADIUS_KPC,
                        help=f"scale radius a in kpc (default {DEFAULT_SCALE_RADIUS_KPC:g})")
    parser.add_argument("--r-max", type=float, default=DEFAULT_R_MAX,
                        help=f"truncation radius in units of a (default {DEFAULT_R_MAX:g}); "
                             "the particles hold M (r_max / (r_max + 1))^2")
    parser.add_argument("--softening", type=float, default=None,
                        help="Plummer-equivalent softening in kpc (default: a quarter of the "
                             "mean interparticle spacing inside the half-mass radius, "
                             "1.71 kpc for the defaults)")


def make_ic(*, n_particles: int = DEFAULT_N_PARTICLES, seed: int = 0,
            mass: float = DEFAULT_MASS_MSUN, scale_radius: float = DEFAULT_SCALE_RADIUS_KPC,
            r_max: float = DEFAULT_R_MAX, softening: float | None = None,
            units: UnitSystem | None = None) -> SceneIC:
    """An equilibrium Hernquist halo with its recommended run parameters.

    Parameters
    ----------
    n_particles : int
        Number of dark-matter particles (equal masses).
    seed : int
        Seed of the random generator; the same seed gives the same particles.
    mass : float
        Hernquist's M, total mass of the untruncated profile, in Msun.
    scale_radius : float
        Scale radius a in kpc.
    r_max : float
        Truncation radius in units of a.
    softening : float or None
        Plummer-equivalent softening in kpc; ``None``: :func:`recommended_softening`.
    units : UnitSystem or None
        Units of the IC values; ``None``: galsph's default (kpc, 1e10 Msun, km/s).
    """
    n_particles = int(n_particles)
    if n_particles < 2:
        raise ValueError(f"hernquist: --n-particles must be at least 2, got {n_particles}")
    for option, value in (("--mass", mass), ("--scale-radius", scale_radius),
                          ("--r-max", r_max)):
        if not value > 0:
            raise ValueError(f"hernquist: {option} must be positive, got {value!r}")
    units = UnitSystem() if units is None else units
    mass_internal = float(mass) * MSUN_IN_G / units.mass_cgs
    kpc_internal = KPC_IN_CM / units.length_cgs
    scale = float(scale_radius) * kpc_internal
    if softening is None:
        eps = recommended_softening(n_particles, scale)
    else:
        if not softening > 0:
            raise ValueError(f"hernquist: --softening must be positive, got {softening!r}")
        eps = float(softening) * kpc_internal
    positions, velocities, masses = sample_hernquist(n_particles, seed=seed, mass=mass_internal,
                                                     scale=scale, G=units.G, r_max=float(r_max))
    return dark_matter_ic(positions, velocities, masses, eps,
                          recommended_parameters(units, mass_internal, scale, eps), units)


def make_ic_from_args(args) -> SceneIC:
    """:func:`make_ic` with the options parsed by :func:`add_arguments`."""
    return make_ic(**options_from_args(make_ic, args))
