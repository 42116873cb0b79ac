"""Sedov-Taylor point blast in a cold uniform medium (periodic cube), hydro only.

The SPH-only blast test of DESIGN §4: an energy E = 1 is put, as heat, into the particles
around the centre of a cold uniform gas of density rho0 = 1; a spherical shock runs out with
R(t) = xi0 (E t^2 / rho0)^{1/5} (xi0 = 1.15 for gamma = 5/3, 1.03 for 1.4; 3D), behind which
the gas is compressed to (gamma + 1) / (gamma - 1) rho0 (4 for 5/3) in a thin shell and nearly
evacuated inside. Compared at t_end with the self-similar solution
(:class:`galsph.references.sedov.SedovSolution`).

References
----------
Sedov (1959), *Similarity and Dimensional Methods in Mechanics*; Taylor (1950), Proc. R. Soc.
A 201, 159; Kamm & Timmes (2007), LA-UR-07-2849 (the exact solution's evaluation); Springel
(2010), ARA&A 48, 391, §3.3 and Saitoh & Makino (2009), ApJ 697, L99 (SPH point blasts and the
time-step limiter); SWIFT's ``examples/HydroTests/SedovBlast_3D`` (box 1, rho0 = 1, E = 1,
t_end = 0.05: the choice followed here).

Units: dimensionless (``InternalUnitSystem`` of 1, ``PhysicalConstants: G: 1``; gravity off).

Layout and placement
--------------------
Box [0, 1)^3, periodic, centre c = (1/2, 1/2, 1/2). A cubic lattice of n^3 points (i + 1/2) d,
d = 1 / n (``-n``, default 48: 110 592 particles), equal masses rho0 d^3. n must be even so that
c is a lattice-cell corner: the 8 innermost particles are equidistant from it and the deposit
is symmetric under the cube's reflections (no particle sits at the singular centre).

Energy deposit: kernel-weighted over the particles within one initial smoothing length of c,
E_i = E W(|x_i - c|, h0) / sum_j W(|x_j - c|, h0), with the cubic spline and its support
h0 = (3 48 m / (4 pi rho0))^{1/3} = 2.25 d (the 48-neighbour guess at rho0), so about 48
particles share it (``blast_particles``: 56 at every even n, the 8 innermost getting the most),
as SWIFT and GADGET runs do; u_i = E_i / m + u_ambient. The ambient medium is "cold":
u_ambient = 1e-6 E / M_blast, M_blast the mass of the heated particles, i.e. 1e-6 times the
blast's mean specific energy. At t_end its pressure is ~1e-4 of the post-shock pressure
(2 rho0 (dR/dt)^2 / (gamma + 1) = 6 for 5/3), so the shock is strong (the self-similar
solution assumes zero ambient pressure). Velocities are zero. Initial ``SmoothingLength``: h0
everywhere (the density is uniform; only the temperature jumps). ``Softening`` (unused, gravity
off): d.

Recommended run
---------------
``TimeIntegration: time_end 0.05, dt_max 0.0025``; ``Snapshots: delta_time 0.01``;
``Statistics: delta_time 0.0025``; ``InitialConditions: periodic 1``; ``SPH: gamma``.
t_end: R(0.05) = 0.348 (5/3) or 0.312 (1.4): 0.7 (0.62) of the box half-width (shocked gas
has not left the box's inscribed sphere, R + h0 < 0.5 at n >= 32, so the periodic images play
no part), and 17 lattice spacings (7 h0) at n = 48 so the shell is resolved; the brief's
0.3-0.4 of the half-width would be a shock of 2.5 h0 at n = 32, too close to the deposit to
measure. dt_max = 0.0025, the statistics interval: cold ambient particles would otherwise take
steps of ~0.2 (0.15 h0 / (2 c_ambient)); the time-step limiter (Saitoh & Makino 2009, on by
default) wakes them as the shock arrives. Measured at n = 48 (75 s on 2 cores): limiter on
|dE/E| 1.3e-3, shock radius (density peak) -4.3 %, half-jump front +3.7 %, peak density 2.42
of 4; limiter off |dE/E| 0.175 (130 times worse: cold particles asleep in long steps are hit by
the shell; the extra energy pushes the peak to -1.1 % and the front to +7.2 %). At n = 32 the
peak lags by 5.2 % (limiter on, |dE/E| 1.0e-3): the default is 48 because the lag is a
fraction of h and the brief's 5 % needs n >= ~36.

Comparison (:func:`compare`)
----------------------------
At the snapshot closest to t_end: radial bins of width d about c out to 1/2; in each, the mean
SPH ``Density`` (number-weighted). Shock radius = radius of the peak bin refined by a parabola
through it and its two neighbours (the peak of SPH's smeared shell lags the true, infinitely
thin front by a fraction of h; the bias is part of what is measured); compared with
``shock_radius(t)``. Also the half-jump front: where the binned density, scanned inwards from
r = 1/2, first reaches half-way between the peak and rho0 (ahead of the true front by a
similar fraction of h: the two bracket it). Density L1 over the bins in 0 <= r < 1.2 R_exact: sum |<rho> -
<rho_exact>| dr / (covered length), both means over the particles of a bin (the exact solution
at their radii), per unit length as for the tubes. ``energy_error_max`` from
``statistics.txt``.

Options (``galsph ic sedov``): ``-n/--resolution`` (48), ``--gamma`` (5/3), ``--energy`` (1).

Dependencies: :mod:`galsph.sph.kernels` (the deposit's weights),
:mod:`galsph.analysis.profiles`, :mod:`galsph.scenes.sod` (the shared hydro-scene helpers); the
reference :mod:`galsph.references.sedov` is imported only by :func:`compare`.
"""

from __future__ import annotations

import importlib

import numpy as np

from galsph.analysis import profiles
from galsph.scenes import SceneIC, check_positive, options_from_args
from galsph.scenes.sod import (binned_l1, centred_cube_lattice, check_gamma, cubic_lattice,
                               front_position, gas_ic, hydro_parameter_layer, read_run_end,
                               run_end_metrics, smoothing_length_guess)
from galsph.sph.kernels import KERNELS

NAME = "sedov"
DESCRIPTION = "Sedov-Taylor point blast (E = 1) in a cold uniform periodic cube, hydro only"
PHYSICS = {"gravity": "off", "hydro": "density_entropy", "cosmology": "off"}

GAMMA = 5.0 / 3.0
DENSITY = 1.0
ENERGY = 1.0
BOX_SIZE = 1.0
DEFAULT_RESOLUTION = 48
AMBIENT_FRACTION = 1e-6
"""u_ambient / (E / M_blast)."""

TIME_END = 0.05
DT_MAX = 0.0025
SNAPSHOT_INTERVAL = 0.01
STATISTICS_INTERVAL = 0.0025
L1_RANGE = 1.2
"""The density L1 covers 0 <= r < L1_RANGE R_exact."""

REFERENCE_MODULE = "galsph.references.sedov"


def centre() -> np.ndarray:
    """The blast centre, the middle of the box."""
    return np.full(3, 0.5 * BOX_SIZE)


def deposit_weights(positions, support: float) -> np.ndarray:
    """Cubic-spline weights W(|x - c|, h0) / sum W of the deposit (zero beyond h0)."""
    radius = np.sqrt(np.sum((positions - centre()) ** 2, axis=1))
    weights = KERNELS["cubic_spline"].W(radius, support)
    return weights / weights.sum()


def blast_particles(resolution: int) -> int:
    """Number of particles that share the deposit at ``resolution`` particles per side."""
    d = BOX_SIZE / resolution
    positions = cubic_lattice((resolution,) * 3, d)
    support = smoothing_length_guess(DENSITY, DENSITY * d ** 3)
    return int(np.count_nonzero(deposit_weights(positions, support) > 0))


def recommended_parameters(gamma: float = GAMMA) -> dict:
    """The parameter layer of a Sedov run (see the module docstring)."""
    return hydro_parameter_layer(gamma, TIME_END, DT_MAX, SNAPSHOT_INTERVAL, STATISTICS_INTERVAL)


def add_arguments(parser) -> None:
    """Add the Sedov options to an argparse parser."""
    parser.add_argument("-n", "--resolution", type=int, default=DEFAULT_RESOLUTION,
                        help=f"particles per box side (default {DEFAULT_RESOLUTION}, even)")
    parser.add_argument("--gamma", type=float, default=GAMMA,
                        help="adiabatic index (default 5/3; 1.4 also common)")
    parser.add_argument("--energy", type=float, default=ENERGY,
                        help="blast energy (default 1)")


def make_ic(*, resolution: int = DEFAULT_RESOLUTION, gamma: float = GAMMA,
            energy: float = ENERGY) -> SceneIC:
    """The cold cube with the blast energy at its centre (see the module docstring).

    Parameters
    ----------
    resolution : int
        Particles per side, even (48: 110 592 particles).
    gamma : float
        Adiabatic index.
    energy : float
        Blast energy E.
    """
    gamma = check_gamma(NAME, gamma)
    positions, d = centred_cube_lattice(NAME, resolution, BOX_SIZE)
    energy = check_positive(NAME, "--energy", energy)
    mass = DENSITY * d ** 3
    support = float(smoothing_length_guess(DENSITY, mass))
    weights = deposit_weights(positions, support)
    blast_mass = mass * np.count_nonzero(weights > 0)
    u_ambient = AMBIENT_FRACTION * energy / blast_mass
    return gas_ic(positions, np.zeros_like(positions), mass, d,
                  u_ambient + energy * weights / mass, support, recommended_parameters(gamma),
                  np.full(3, BOX_SIZE))


def make_ic_from_args(args) -> SceneIC:
    """:func:`make_ic` with the options parsed by :func:`add_arguments`."""
    return make_ic(**options_from_args(make_ic, args))


def radius_of(positions) -> np.ndarray:
    """Distance of each position from the blast centre."""
    return np.sqrt(np.sum((np.asarray(positions) - centre()) ** 2, axis=1))


def peak_radius(centres, values) -> float:
    """Radius of the largest value, refined by the vertex of a parabola through its neighbours."""
    j = int(np.nanargmax(values))
    if j == 0 or j == len(values) - 1 or not np.all(np.isfinite(values[j - 1:j + 2])):
        return float(centres[j])
    y0, y1, y2 = values[j - 1:j + 2]
    curvature = y0 - 2.0 * y1 + y2
    shift = 0.5 * (y0 - y2) / curvature if curvature < 0 else 0.0
    return float(centres[j] + shift * (centres[j + 1] - centres[j]))


def compare(outdir, energy: float = ENERGY) -> dict:
    """The metrics of a Sedov run in ``outdir`` at t_end against the Sedov-Taylor solution.

    Keys: ``shock_radius`` (peak of the binned SPH density), ``shock_radius_exact``,
    ``shock_radius_error`` (relative), ``front_radius`` and ``front_radius_error`` (where the
    binned density, outside the peak, falls through half-way between the peak and rho0),
    ``peak_density`` (the peak bin's mean),
    ``peak_density_exact`` ((gamma + 1) / (gamma - 1) rho0), ``L1_rho`` (per unit length over
    0 <= r < 1.2 R_exact), ``energy_error_max``, ``snapshot_time``, ``snapshot``, ``gamma``,
    ``n_gas``, ``run_time_end``.
    """
    reference = importlib.import_module(REFERENCE_MODULE)
    run = read_run_end(outdir, TIME_END)
    gas, snapshot_time = run.gas, run.snapshot_time
    gamma = gas["gamma"]
    n_gas = len(gas["Masses"])
    resolution = int(round(n_gas ** (1.0 / 3.0)))
    d = BOX_SIZE / resolution
    edges = np.arange(0.0, 0.5 * BOX_SIZE + 0.5 * d, d)
    profile = profiles.radial_profile(gas["Coordinates"], gas["Density"], gas["Masses"],
                                      centre(), edges, weights="number")
    measured = peak_radius(profile["r_centre"], profile["mean"])
    peak = float(np.nanmax(profile["mean"]))
    front = front_position(radius_of(gas["Coordinates"]), gas["Density"],
                           0.5 * (peak + DENSITY), edges)
    solution = reference.SedovSolution(gamma, energy, DENSITY, dimensions=3)
    exact = float(solution.shock_radius(snapshot_time))

    radius = radius_of(gas["Coordinates"])
    near = radius < L1_RANGE * exact
    rho_exact = np.asarray(solution.profiles(radius[near], snapshot_time)[0], dtype=np.float64)
    l1_edges = edges[edges <= L1_RANGE * exact + 0.5 * d]
    return {"shock_radius": measured, "shock_radius_exact": exact,
            "shock_radius_error": measured / exact - 1.0,
            "front_radius": front, "front_radius_error": front / exact - 1.0,
            "peak_density": peak,
            "peak_density_exact": (gamma + 1.0) / (gamma - 1.0) * DENSITY,
            "L1_rho": binned_l1(radius[near], gas["Density"][near], rho_exact, l1_edges),
            **run_end_metrics(run)}
