"""An isolated dark-matter halo with gas: in hydrostatic equilibrium, or cold and collapsing.

A galaxy-formation student's first experiment (DESIGN §4, "hernquist halo with gas" and "cold
gas collapse in a DM halo"): gas inside a dark-matter halo. In hydrostatic equilibrium it must
stay put (a test of the gravity + hydro coupling); started cold it falls in, shocks and heats
towards the virial temperature.

References
----------
Navarro, Frenk & White (1997), ApJ 490, 493 (the NFW profile); Hernquist (1990), ApJ 356, 359;
Springel, Di Matteo & Hernquist (2005), MNRAS 361, 776, eq. 2 (the Hernquist scale radius of
an NFW halo); Kazantzidis, Magorrian & Moore (2004), ApJ 601, 37, eq. 2 (the exponential
truncation of NFW beyond r_200); Binney & Tremaine (2008), eq. 4.46 (Eddington's formula);
Bullock et al. (2001), ApJ 555, 240, eq. 5 (the spin parameter lambda'); Steinmetz & White
(1997), MNRAS 288, 545 (two-body heating of gas by heavier dark-matter particles); Planck
Collaboration (2020), A&A 641, A6 (Omega_b / Omega_m = 0.157, H0 = 67.7).

Units: galsph's astrophysical units (kpc, 1e10 Msun, km/s, G from astropy; time unit 0.978 Gyr).

Model
-----
Total mass M_200 inside r_200, the radius enclosing a mean density 200 rho_crit (H0 = 67.7
km/s/Mpc): r_200 = (G M_200 / (100 H0^2))^{1/3}, V_200 = sqrt(G M_200 / r_200). For the default
1e12 Msun: r_200 = 211 kpc, V_200 = 143 km/s. The total density has one shape:

- ``nfw``: rho ~ 1 / (x (1 + x)^2), x = r / r_s, r_s = r_200 / c (``--concentration``, 10),
  truncated smoothly beyond r_200 as Kazantzidis et al. (2004): rho(r) = rho(r_200)
  (r / r_200)^epsilon exp(-(r - r_200) / r_decay), r_decay = 0.1 r_200 and epsilon = -(1 + 3c)
  / (1 + c) + r_200 / r_decay, so that rho and its logarithmic slope are continuous; the
  particles go out to 2 r_200 (the density there is 0.7 % of its r_200 value); the mass
  beyond r_200 adds 21 % to M_200 (c = 10: the slope steepens from -2.8 over ~0.3 r_200).
- ``hernquist``: rho ~ 1 / (x (1 + x)^3), x = r / a, with the a of an NFW halo of the same mass
  and concentration (Springel et al. 2005, eq. 2: a = r_s sqrt(2 [ln(1 + c) - c / (1 + c)]),
  36.4 kpc by default), normalised so that M(<r_200) = M_200, cut at 2 r_200.

Gas is the fraction ``--gas-fraction`` (default 0.157, the cosmic baryon fraction) of the mass
at every radius (the same shape as the dark matter), dark matter the rest. Total N = N_dm +
N_gas particles; every dark-matter particle has mass (1 - f) M_tot / N_dm, every gas particle
f M_tot / N_gas; with the default N_dm = N_gas the mass ratio is (1 - f) / f = 5.4, below the
~ 10 at which Steinmetz & White (1997) find two-body heating of the gas by the dark matter to
matter within a Hubble time at this N (their eq. 9: the heating time grows as m_gas / m_dm).

Dark matter: radii drawn from the enclosed-mass profile, speeds from the isotropic distribution
function of the dark matter in the *total* potential (dark matter + gas: the gas has the same
shape, so this is (1 - f) times the total's DF), computed by Eddington's formula numerically on
a logarithmic radial grid (:func:`eddington_distribution`) and sampled by rejection. For the
Hernquist profile the numerical DF agrees with Hernquist's eq. 17 to 3e-3 for binding energies
0.2-0.999 Psi(0) (tested; below, the truncation at 2 r_200 changes f, as it should).

Gas placement: a cubic lattice in the unit ball stretched radially to the gas profile (each
point keeps its enclosed-mass fraction; as :mod:`galsph.scenes.evrard` does), so the initial
density has no Poisson noise.

- ``--gas hse``: u from hydrostatic equilibrium in the total potential,
  P(r) = int_r^{r_out} rho_gas G M(<r') / r'^2 dr' (P = 0 at r_out = 2 r_200), u = P / ((gamma
  - 1) rho_gas); at rest. The gas near r_out is hot and thin: it expands a little; what is
  checked is 0.1-1 r_200.
- ``--gas cold``: u = ``COLD_FRACTION`` (1 %) of the hydrostatic value (the gas is sub-virial,
  pressure-free to 1 %: it collapses), optionally in solid-body rotation about z with
  Bullock's spin lambda' = j / (sqrt 2 r_200 V_200) of the gas (``--spin``, default 0; 0.035 is
  the median of cosmological haloes).

Virial temperature T_vir = mu m_p V_200^2 / (2 k_B) with mu = 0.59 (ionised primordial gas):
7.3e5 K by default.

Recommended run
---------------
``TimeIntegration: time_end`` 1 Gyr (1.023 time units), ``dt_max`` 1/256 of it; snapshots every
0.1 Gyr, statistics every 0.01 Gyr; softening: dark matter eps = 0.25 r_-2 (8 pi / (3
N_dm))^{1/3} with r_-2 = r_s (the spacing rule of :mod:`galsph.scenes.hernquist`), gas the
same (gravity is Newtonian on the scales SPH resolves outside the core).

Options (``galsph ic halo``): ``--profile`` (nfw), ``--m200`` (Msun, 1e12), ``--concentration``
(10), ``--n-dm`` (20000), ``--n-gas`` (20000), ``--gas`` (hse), ``--spin`` (0),
``--gas-fraction`` (0.157), ``--seed`` (0).

Dependencies: :mod:`galsph.scenes.evrard` (the lattice ball), :mod:`galsph.units`.
"""

from __future__ import annotations

import numpy as np
from scipy import integrate, interpolate

from galsph.particles import DARK_MATTER, GAS, Particles
from galsph.scenes import SceneIC, isotropic_directions, options_from_args, run_parameter_layer
from galsph.units import (BOLTZMANN_ERG_K, GYR_IN_S, KPC_IN_CM, MEAN_MOLECULAR_WEIGHT,
                          MSUN_IN_G, PROTON_MASS_G, UnitSystem)

NAME = "halo"
DESCRIPTION = ("isolated NFW or Hernquist dark-matter halo with gas, in hydrostatic "
               "equilibrium or cold and collapsing (kpc, 1e10 Msun, km/s)")
PHYSICS = {"gravity": "isolated", "hydro": "density_entropy", "cosmology": "off"}

PROFILES = ("nfw", "hernquist")
GAS_STATES = ("hse", "cold")
DEFAULT_M200_MSUN = 1e12
DEFAULT_CONCENTRATION = 10.0
DEFAULT_N_DM = 20_000
DEFAULT_N_GAS = 20_000
DEFAULT_GAS_FRACTION = 0.157
HUBBLE_KM_S_MPC = 67.7
OUTER_RADIUS = 2.0
"""Particles are placed out to this many r_200."""
DECAY_FRACTION = 0.1
"""NFW truncation: r_decay / r_200 (Kazantzidis et al. 2004)."""
COLD_FRACTION = 0.01
"""Cold gas: u / u_hse."""
GAMMA = 5.0 / 3.0
GRID_POINTS = 4000
"""Points of the logarithmic radial grid of the profile, potential and DF tables."""


# --- the profile ----------------------------------------------------------------------------

class HaloProfile:
    """Total density, enclosed mass and potential of the halo, tabulated on a log-r grid.

    Parameters
    ----------
    profile : {"nfw", "hernquist"}
    m200, r200 : float
        Mass inside r_200 and r_200 (internal units).
    concentration : float
    G : float
    """

    def __init__(self, profile: str, m200: float, r200: float, concentration: float, G: float):
        if profile not in PROFILES:
            raise ValueError(f"halo: --profile {profile!r} is unknown; choose one of "
                             f"{', '.join(PROFILES)}")
        self.profile, self.m200, self.r200, self.G = profile, m200, r200, G
        self.concentration = c = float(concentration)
        self.r_s = r200 / c
        self.r_out = OUTER_RADIUS * r200
        r_min = 1e-5 * self.r_s
        self.r = np.geomspace(r_min, self.r_out, GRID_POINTS)
        shape = self._shape(self.r)
        # normalise M(<r200) = M200 (the shape's integral from 0: analytic inner piece)
        mass_shape = self._cumulative_mass(self.r, shape)
        norm = m200 / np.interp(r200, self.r, mass_shape)
        self.rho = norm * shape
        self.mass = norm * mass_shape
        self.m_total = float(self.mass[-1])
        # Phi(r) = -G M(<r)/r - G int_r^rout rho 4 pi r' dr'  (Phi(r_out) = -G M_tot / r_out)
        outer = integrate.cumulative_trapezoid((4.0 * np.pi * self.rho * self.r)[::-1],
                                               self.r[::-1], initial=0.0)[::-1]
        self.phi = -G * self.mass / self.r + G * outer  # outer is <= 0 (integral backwards)

    def _shape(self, r):
        c = self.concentration
        if self.profile == "nfw":
            x = r / self.r_s
            shape = 1.0 / (x * (1.0 + x) ** 2)
            r_decay = DECAY_FRACTION * self.r200
            epsilon = -(1.0 + 3.0 * c) / (1.0 + c) + self.r200 / r_decay
            edge = 1.0 / (c * (1.0 + c) ** 2)
            beyond = r > self.r200
            shape[beyond] = edge * (r[beyond] / self.r200) ** epsilon * np.exp(
                -(r[beyond] - self.r200) / r_decay)
            return shape
        self.a = self.r_s * np.sqrt(2.0 * (np.log1p(c) - c / (1.0 + c)))
        x = r / self.a
        return 1.0 / (x * (1.0 + x) ** 3)

    def _cumulative_mass(self, r, shape):
        # inside the first grid point rho ~ 1/r: M = 2 pi rho(r0) r0^3
        first = 2.0 * np.pi * shape[0] * r[0] ** 3
        return first + integrate.cumulative_trapezoid(4.0 * np.pi * r ** 2 * shape, r,
                                                      initial=0.0)

    def enclosed_mass(self, r):
        return np.interp(r, self.r, self.mass)

    def density(self, r):
        return np.exp(np.interp(np.log(r), np.log(self.r), np.log(self.rho)))

    def potential(self, r):
        return np.interp(r, self.r, self.phi)

    def radius_of_mass(self, m):
        """Inverse of M(<r) (log-log interpolation)."""
        return np.exp(np.interp(np.log(m), np.log(self.mass), np.log(self.r)))


def eddington_distribution(profile: HaloProfile, n_energy: int = 600):
    """The isotropic DF f(E) of the total density in its own potential (Eddington's formula).

    f(E) = 1 / (sqrt 8 pi^2) d/dE int_E^0 (d rho / d Psi) dPsi / sqrt(Psi - E), written with the
    relative potential Psi = -Phi and epsilon = -E > 0: f(eps) = 1 / (sqrt 8 pi^2) [int_0^eps
    (d^2 rho / d Psi^2) dPsi / sqrt(eps - Psi) + (d rho / d Psi)_{Psi=0} / sqrt(eps)]
    (Binney & Tremaine 2008, eq. 4.46b). The inner integral is done with the substitution
    Psi = eps - t^2 (no singularity) by Gauss-Legendre quadrature on the tabulated d^2 rho /
    d Psi^2. Psi = 0 is taken at r_out (the potential of the finite halo there).

    Returns
    -------
    (epsilon, f) : arrays on a logarithmic grid of epsilon, f >= 0.
    """
    psi = -(profile.phi - profile.phi[-1])  # relative potential, 0 at r_out
    rho = profile.rho
    order = np.argsort(psi)
    psi_sorted, rho_sorted = psi[order], rho[order]
    keep = np.concatenate(([True], np.diff(psi_sorted) > 0))
    psi_sorted, rho_sorted = psi_sorted[keep], rho_sorted[keep]
    spline = interpolate.PchipInterpolator(np.log(psi_sorted[1:]), np.log(rho_sorted[1:]))

    def drho(p):
        lp = np.log(p)
        return np.exp(spline(lp)) * spline.derivative()(lp) / p

    def d2rho(p):
        lp = np.log(p)
        value = np.exp(spline(lp))
        s1 = spline.derivative()(lp)
        s2 = spline.derivative(2)(lp)
        return value * (s1 * s1 + s2 - s1) / (p * p)

    psi_min = psi_sorted[1]
    epsilon = np.geomspace(psi_min * 1.01, psi_sorted[-1] * 0.9999, n_energy)
    nodes, weights = np.polynomial.legendre.leggauss(200)
    f = np.empty(n_energy)
    for k, eps in enumerate(epsilon):  # a loop over the energy table, not over particles
        t_max = np.sqrt(eps - psi_min)
        t = 0.5 * t_max * (nodes + 1.0)
        integral = 0.5 * t_max * np.sum(weights * 2.0 * d2rho(eps - t * t))
        f[k] = (integral + drho(psi_min) / np.sqrt(eps)) / (np.sqrt(8.0) * np.pi ** 2)
    return epsilon, np.maximum(f, 0.0)


def sample_dark_matter(profile: HaloProfile, n: int, fraction: float, rng):
    """Positions and velocities of ``n`` dark-matter particles (isotropic DF, total potential).

    The DM density is ``fraction`` of the total with the same shape, so its DF in the total
    potential is ``fraction`` times the total's: the shape of the speed distribution at each
    radius is that of :func:`eddington_distribution`'s f.
    """
    u = rng.uniform(0.0, 1.0, n) * profile.m_total
    r = profile.radius_of_mass(np.maximum(u, profile.mass[0]))
    positions = r[:, None] * isotropic_directions(rng, n)
    epsilon, f = eddington_distribution(profile)
    log_f = interpolate.interp1d(np.log(epsilon), np.log(np.maximum(f, 1e-300)),
                                 bounds_error=False, fill_value=(np.log(max(f[0], 1e-300)),
                                                                 np.log(max(f[-1], 1e-300))))
    psi = -(profile.potential(r) - profile.phi[-1])
    v_escape = np.sqrt(2.0 * np.maximum(psi, 0.0))

    def weight(q, psi_k, v_escape_k):
        """f(Psi - v^2 / 2) q^2 of q = v / v_esc (0 for unbound speeds)."""
        energy = psi_k - 0.5 * (q * v_escape_k) ** 2  # epsilon = Psi - v^2 / 2
        value = np.exp(log_f(np.log(np.maximum(energy, epsilon[0] * 1e-3))))
        return np.where(energy > 0.0, value * q * q, 0.0)

    grid = np.linspace(0.0, 1.0, 201)
    envelope = 1.1 * np.max(np.stack([weight(np.full(n, q), psi, v_escape) for q in grid]),
                            axis=0)
    q_v = np.empty(n)
    todo = np.arange(n)
    while todo.size:
        trial = rng.uniform(0.0, 1.0, todo.size)
        w = weight(trial, psi[todo], v_escape[todo])
        accept = rng.uniform(0.0, 1.0, todo.size) * envelope[todo] < w
        q_v[todo[accept]] = trial[accept]
        todo = todo[~accept]
    velocities = (q_v * v_escape)[:, None] * isotropic_directions(rng, n)
    return positions, velocities


def lattice_ball(n_target: int) -> np.ndarray:
    """About ``n_target`` points of a cubic lattice in the unit ball (the Evrard placement)."""
    from galsph.scenes.evrard import cubic_lattice_in_sphere

    return cubic_lattice_in_sphere(n_target)


def place_gas(profile: HaloProfile, n_target: int) -> np.ndarray:
    """Lattice points stretched radially so that the gas follows the total profile's shape."""
    ball = lattice_ball(n_target)
    r0 = np.sqrt(np.einsum("ij,ij->i", ball, ball))
    target_mass = r0 ** 3 * profile.m_total
    r = profile.radius_of_mass(np.maximum(target_mass, profile.mass[0]))
    return ball * (r / r0)[:, None]


def hydrostatic_internal_energy(profile: HaloProfile, r, gamma: float):
    """u(r) of gas with the total profile's shape in hydrostatic equilibrium (P(r_out) = 0)."""
    grid = profile.r
    integrand = profile.rho * profile.G * profile.mass / grid ** 2  # per unit gas fraction
    pressure = integrate.cumulative_trapezoid(integrand[::-1], grid[::-1], initial=0.0)[::-1]
    pressure = -pressure  # integral from r to r_out, positive
    u_grid = pressure / ((gamma - 1.0) * profile.rho)
    return np.interp(r, grid, u_grid)


def r200_of(m200: float, G: float, units: UnitSystem) -> float:
    """r_200 = (G M_200 / (100 H0^2))^{1/3} in internal length units."""
    h0 = HUBBLE_KM_S_MPC * 1e5 / (1e3 * KPC_IN_CM)  # 1/s
    h0_internal = h0 * units.time_cgs
    return float(np.cbrt(G * m200 / (100.0 * h0_internal ** 2)))


def virial_temperature(v200_cgs: float, mu: float = MEAN_MOLECULAR_WEIGHT) -> float:
    """T_vir = mu m_p V_200^2 / (2 k_B) in K."""
    return float(mu * PROTON_MASS_G * v200_cgs ** 2 / (2.0 * BOLTZMANN_ERG_K))


def recommended_softening(profile: HaloProfile, n: int) -> float:
    """eps = 0.25 r_s (8 pi / (3 N))^{1/3}: a quarter of the mean spacing at r_s-like radii."""
    return float(0.25 * profile.r_s * (8.0 * np.pi / (3.0 * n)) ** (1.0 / 3.0))


# --- the scene interface (galsph.scenes) ---

def add_arguments(parser) -> None:
    """Add the halo options to an argparse parser."""
    parser.add_argument("--profile", choices=PROFILES, default="nfw",
                        help="dark-matter (and gas) profile (default nfw)")
    parser.add_argument("--m200", type=float, default=DEFAULT_M200_MSUN,
                        help=f"mass inside r_200 in Msun (default {DEFAULT_M200_MSUN:g})")
    parser.add_argument("--concentration", type=float, default=DEFAULT_CONCENTRATION,
                        help=f"r_200 / r_s (default {DEFAULT_CONCENTRATION:g})")
    parser.add_argument("--n-dm", type=int, default=DEFAULT_N_DM,
                        help=f"dark-matter particles (default {DEFAULT_N_DM})")
    parser.add_argument("--n-gas", type=int, default=DEFAULT_N_GAS,
                        help=f"gas particles, about (a lattice; default {DEFAULT_N_GAS})")
    parser.add_argument("--gas", choices=GAS_STATES, default="hse",
                        help="hse: hydrostatic equilibrium; cold: 1 %% of that u, collapses")
    parser.add_argument("--spin", type=float, default=0.0,
                        help="cold gas: Bullock spin lambda' of solid-body rotation (default 0)")
    parser.add_argument("--gas-fraction", type=float, default=DEFAULT_GAS_FRACTION,
                        help=f"gas mass fraction (default {DEFAULT_GAS_FRACTION})")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")


def make_ic(*, profile: str = "nfw", m200: float = DEFAULT_M200_MSUN,
            concentration: float = DEFAULT_CONCENTRATION, n_dm: int = DEFAULT_N_DM,
            n_gas: int = DEFAULT_N_GAS, gas: str = "hse", spin: float = 0.0,
            gas_fraction: float = DEFAULT_GAS_FRACTION, seed: int = 0,
            units: UnitSystem | None = None) -> SceneIC:
    """A halo of dark matter and gas (module docstring); options in Msun and kpc."""
    if gas not in GAS_STATES:
        raise ValueError(f"halo: --gas {gas!r} is unknown; choose one of {', '.join(GAS_STATES)}")
    for option, value in (("--m200", m200), ("--concentration", concentration)):
        if not value > 0:
            raise ValueError(f"halo: {option} must be positive, got {value!r}")
    if not 0.0 < gas_fraction < 1.0:
        raise ValueError(f"halo: --gas-fraction must be in (0, 1), got {gas_fraction!r}")
    if int(n_dm) < 1 or int(n_gas) < 8:
        raise ValueError(f"halo: need --n-dm >= 1 and --n-gas >= 8, got {n_dm}, {n_gas}")
    if spin < 0 or (spin > 0 and gas != "cold"):
        raise ValueError("halo: --spin must be >= 0 and is for --gas cold")
    units = UnitSystem() if units is None else units
    G = units.G
    m200_internal = float(m200) * MSUN_IN_G / units.mass_cgs
    r200 = r200_of(m200_internal, G, units)
    halo = HaloProfile(profile, m200_internal, r200, concentration, G)
    rng = np.random.default_rng(seed)

    x_gas = place_gas(halo, int(n_gas))
    n_gas = len(x_gas)
    x_dm, v_dm = sample_dark_matter(halo, int(n_dm), 1.0 - gas_fraction, rng)
    m_gas = gas_fraction * halo.m_total / n_gas
    m_dm = (1.0 - gas_fraction) * halo.m_total / int(n_dm)
    r_gas = np.sqrt(np.einsum("ij,ij->i", x_gas, x_gas))
    u = hydrostatic_internal_energy(halo, r_gas, GAMMA)
    v_gas = np.zeros_like(x_gas)
    v200 = np.sqrt(G * m200_internal / r200)
    if gas == "cold":
        u = COLD_FRACTION * u
        if spin > 0:
            cylinder2 = x_gas[:, 0] ** 2 + x_gas[:, 1] ** 2
            omega = spin * np.sqrt(2.0) * r200 * v200 / np.mean(cylinder2)
            v_gas[:, 0] = -omega * x_gas[:, 1]
            v_gas[:, 1] = omega * x_gas[:, 0]
    positions = np.concatenate((x_gas, x_dm))
    velocities = np.concatenate((v_gas, v_dm))
    masses = np.concatenate((np.full(n_gas, m_gas), np.full(int(n_dm), m_dm)))
    velocities -= np.average(velocities, axis=0, weights=masses)
    positions -= np.average(positions, axis=0, weights=masses)
    eps_dm = recommended_softening(halo, int(n_dm))
    eps_gas = recommended_softening(halo, n_gas)
    rho_gas = gas_fraction * halo.density(np.maximum(r_gas, halo.r[0]))
    h = np.cbrt(3.0 * 48 * m_gas / (4.0 * np.pi * rho_gas))
    part_type = np.concatenate((np.full(n_gas, GAS, np.int8), np.full(int(n_dm), DARK_MATTER,
                                                                        np.int8)))
    particles = Particles.from_arrays(
        positions, velocities, masses, part_type=part_type,
        softening=np.concatenate((np.full(n_gas, eps_gas), np.full(int(n_dm), eps_dm))),
        InternalEnergy=u, SmoothingLength=h)
    return SceneIC(particles=particles, units=units,
                   parameters=recommended_parameters(units, eps_gas, eps_dm))


def recommended_parameters(units: UnitSystem | None = None, softening_gas: float | None = None,
                           softening_dm: float | None = None) -> dict:
    """The parameter layer of a 1-Gyr halo run (module docstring)."""
    units = UnitSystem() if units is None else units
    gyr = GYR_IN_S / units.time_cgs
    layer = run_parameter_layer(units, False, gyr, gyr / 256, gyr / 10, gyr / 100,
                                SPH={"kernel": "cubic_spline", "gamma": GAMMA})
    gravity = {}
    if softening_gas is not None:
        gravity["softening_gas"] = float(softening_gas)
    if softening_dm is not None:
        gravity["softening_dm"] = float(softening_dm)
    if gravity:
        layer["Gravity"] = gravity
    return layer


def make_ic_from_args(args) -> SceneIC:
    """:func:`make_ic` with the options parsed by :func:`add_arguments`."""
    return make_ic(**options_from_args(make_ic, args))
