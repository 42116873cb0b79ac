"""Kelvin-Helmholtz instability with smooth interfaces (McNally, Lyra & Passy 2012), in a thin
periodic slab, hydro only.

Two shear layers in [0, 1)^2 (periodic): a dense band (rho = 2) moving at -1/2 between gas of
rho = 1 moving at +1/2, P = 2.5, gamma = 5/3, with exponential ramps of width L = 0.025 so the
problem is well posed (its growth converges with resolution), and one seeded mode:

    rho(y) = rho1 - rho_m exp((y - 1/4) / L)      (0 <= y < 1/4),
             rho2 + rho_m exp((1/4 - y) / L)      (1/4 <= y < 1/2),
             rho2 + rho_m exp((y - 3/4) / L)      (1/2 <= y < 3/4),
             rho1 - rho_m exp((3/4 - y) / L)      (3/4 <= y < 1),

rho1 = 1, rho2 = 2, rho_m = (rho1 - rho2) / 2; v_x the same with U1 = 1/2, U2 = -1/2, U_m =
(U1 - U2) / 2; v_y = 0.01 sin(4 pi x).

References
----------
McNally, Lyra & Passy (2012), ApJS 201, 18 (the set-up, eqs. 1-4, and the mode amplitude,
eqs. 11-14); Agertz et al. (2007), MNRAS 380, 963 (SPH's suppressed mixing); Hopkins (2013),
MNRAS 428, 2840 (pressure-entropy SPH on it).

Units: dimensionless (``InternalUnitSystem`` of 1, gravity off).

Layout and placement
--------------------
Box [0, 1) x [0, 1) x [0, n_z d0), d0 = 1 / n (``-n``, default 64), n_z = ``--layers``
(default 8), periodic. Equal masses m = rho1 d0^3 and a locally isotropic lattice: the slab is
filled by rows of constant y, each an (x, z) lattice of n_x(y) x n_z(y) points with n_x =
round(n s), n_z = round(n_z s), s = (rho(y) / rho1)^(1/3) at the row, at (i + 1/2) L_x / n_x
and (k + 1/2) L_z / n_z (a cubic lattice where rho is uniform); a row's thickness is its mass
over rho(y) L_x L_z, so the rows follow the mass coordinate of rho(y) exactly (rounding the
counts only moves the rows' spacing, by < 1 / (2 n s) relative).

u = P / ((gamma - 1) rho_i) with rho_i the particles' own SPH density (the scene's kernel,
:data:`KERNEL`, at its 200 neighbours), not rho(y_i): the ramp (L = 0.025) is narrower than the
kernel at these resolutions (h = 3.6 d0 = 0.057 at n = 64), so the SPH density of the ramps
is the profile smoothed, and u from rho(y) would start the run with pressure errors of 11 % at
the ramps (measured at n = 32, cubic spline), whose sound waves (rms v_y 0.022 at t = 0.1,
twice the seed) swamp the seeded mode. From the SPH density a density-entropy run with this
kernel starts in discrete pressure equilibrium (its IC is also its first density pass, so
``SmoothingLength`` is that pass's h); a run with another kernel starts slightly off it.

Recommended run
---------------
``TimeIntegration: time_end 2, dt_max 0.01``; ``Snapshots: delta_time 0.1``; ``Statistics:
delta_time 0.05``; ``InitialConditions: periodic 1``; ``SPH: kernel wendland_c4`` (200
neighbours; :data:`KERNEL`).

Comparison (:func:`compare`)
----------------------------
The mode amplitude of McNally et al. (their eqs. 11-14) with the particle volume m / rho as
weight (their h^2 is the 2D SPH area element): with E_i = exp(-4 pi |y_i - 1/4|) for y_i < 1/2
and exp(-4 pi |(1 - y_i) - 1/4|) otherwise,

    s = sum_i V_i v_y,i sin(4 pi x_i) E_i,  c = ... cos(4 pi x_i) ...,  d = sum_i V_i E_i,
    M = 2 sqrt((s / d)^2 + (c / d)^2),

M(0) = 0.01 for the seeded mode. ``compare`` returns ``times`` and ``amplitude`` (every
snapshot), ``amplitude_<t>`` at t = 1, 1.5 and 2 when reached, and ``growth_rate``, the slope of
ln M between t = 0.3 and 0.9 (the linear phase), plus ``energy_error_max``.

The reference (McNally et al. publish no table to compare with): the same seeded flow evolved
by the linearised compressible Euler equations on these profiles
(:func:`linear_amplitude`, :mod:`galsph.references.kh_linear`), M_lin(t) = 0.0100, 0.0083,
0.0105, 0.0150, 0.0271, 0.0486 at t = 0, 0.3, 0.5, 0.6, 0.8, 1.0 and 0.20 at 1.5: the seed (v_y
uniform in y, not the eigenmode) first dips while its decaying modes die away, then the
fastest mode grows at sigma = :data:`LINEAR_GROWTH_RATE` = 2.832. ``compare`` adds
``amplitude_linear`` (every snapshot) and ``amplitude_linear_<t>`` (t = 1, 1.5);
``amplitude_error``, the rms of ln(M / M_lin) over the snapshots 0 < t <= 1; and
``growth_rate_linear`` (2.66: the same fit to M_lin at the snapshots, transient included) with
``growth_rate_error`` = |growth_rate / growth_rate_linear - 1|.

Options (``galsph ic kelvin_helmholtz``): ``-n/--resolution`` (64), ``--layers`` (8).
"""

from __future__ import annotations

import numpy as np

from galsph.analysis import profiles
from galsph.scenes import SceneIC, options_from_args
from galsph.scenes.sod import (energy_error_max, gas_ic, hydro_parameter_layer,
                               internal_energy_from_pressure, smoothing_length_guess)

NAME = "kelvin_helmholtz"
DESCRIPTION = "Kelvin-Helmholtz instability with smooth interfaces (McNally et al. 2012) in a " \
              "thin periodic slab, hydro only"
PHYSICS = {"gravity": "off", "hydro": "density_entropy", "cosmology": "off"}

GAMMA = 5.0 / 3.0
RHO1, RHO2 = 1.0, 2.0
U1, U2 = 0.5, -0.5
RAMP = 0.025
PRESSURE = 2.5
SEED = 0.01
DEFAULT_RESOLUTION = 64
DEFAULT_LAYERS = 8
KERNEL = "wendland_c4"
"""Against linear theory's M(t) (``compare``'s ``amplitude_error``) Wendland C4 at its 200
neighbours gives 0.34 and 0.16 at n = 32 and 64, converging; the cubic spline at 48 gives 0.29
and 0.62, its mode growing ever slower as n grows (docs/validation.md)."""
TIME_END = 2.0
DT_MAX = 0.01
SNAPSHOT_INTERVAL = 0.1
STATISTICS_INTERVAL = 0.05
AMPLITUDE_TIMES = (1.0, 1.5, 2.0)
GROWTH_WINDOW = (0.3, 0.9)
#: The linear growth rate of the seeded mode (k = 4 pi) on these profiles, from the
#: linearised compressible Euler equations (:mod:`galsph.references.kh_linear`, N = 512:
#: ``growth_rate(density, shear_velocity, PRESSURE, GAMMA, 4 pi)``; 2.8317 at N = 256).
LINEAR_GROWTH_RATE = 2.8319
#: M(t) is compared with linear theory's up to this time (M_lin(1) = 0.049: linear); linear
#: amplitudes are reported up to LINEAR_END (M_lin(1.5) = 0.20, where billows start).
AMPLITUDE_WINDOW_END = 1.0
LINEAR_END = 1.5


def smooth_profile(y, inner, outer, ramp=RAMP):
    """McNally et al.'s smooth two-layer profile with value ``outer`` outside the band 1/4 < y
    < 3/4 and ``inner`` inside, ramps of width ``ramp`` (module docstring)."""
    y = np.asarray(y, dtype=np.float64)
    middle = 0.5 * (outer - inner)
    return np.where(y < 0.25, outer - middle * np.exp((y - 0.25) / ramp),
                    np.where(y < 0.5, inner + middle * np.exp((0.25 - y) / ramp),
                             np.where(y < 0.75, inner + middle * np.exp((y - 0.75) / ramp),
                                      outer - middle * np.exp((0.75 - y) / ramp))))


def density(y):
    """rho(y) (module docstring)."""
    return smooth_profile(y, RHO2, RHO1)


def shear_velocity(y):
    """v_x(y) (module docstring)."""
    return smooth_profile(y, U2, U1)


def recommended_parameters(gamma: float = GAMMA) -> dict:
    """The parameter layer of a Kelvin-Helmholtz run (see the module docstring)."""
    return hydro_parameter_layer(gamma, TIME_END, DT_MAX, SNAPSHOT_INTERVAL, STATISTICS_INTERVAL,
                                 kernel=KERNEL)


def add_arguments(parser) -> None:
    """Add the Kelvin-Helmholtz options to an argparse parser."""
    parser.add_argument("-n", "--resolution", type=int, default=DEFAULT_RESOLUTION,
                        help=f"particles per unit length in the rho = 1 gas (default "
                             f"{DEFAULT_RESOLUTION})")
    parser.add_argument("--layers", type=int, default=DEFAULT_LAYERS,
                        help=f"lattice layers through the slab in the rho = 1 gas (default "
                             f"{DEFAULT_LAYERS})")


def _rows(resolution, layers):
    """(y, n_x, n_z) of every row (module docstring): rows follow the mass coordinate."""
    d0 = 1.0 / resolution
    thickness = layers * d0
    mass = RHO1 * d0 ** 3
    rows = []
    y = 0.0
    # march in y: each row's thickness is its mass over rho L_x L_z, centred on its y
    while True:
        scale = (density(y + 0.5 * d0) / RHO1) ** (1.0 / 3.0)
        n_x = int(round(resolution * scale))
        n_z = int(round(layers * scale))
        rho = density(y + 0.5 * d0 / scale)
        step = mass * n_x * n_z / (rho * 1.0 * thickness)
        if y + 0.5 * step >= 1.0:
            break
        rows.append((y + 0.5 * step, n_x, n_z))
        y += step
    return rows, thickness, mass


def make_ic(*, resolution: int = DEFAULT_RESOLUTION, layers: int = DEFAULT_LAYERS) -> SceneIC:
    """The two shear layers (see the module docstring).

    Parameters
    ----------
    resolution : int
        Particles per unit length in the rho = 1 gas, >= 16.
    layers : int
        Lattice layers through the slab in the rho = 1 gas, >= 5.
    """
    resolution, layers = int(resolution), int(layers)
    if resolution < 16:
        raise ValueError(f"{NAME}: --resolution must be >= 16, got {resolution}")
    if layers < 5:
        raise ValueError(f"{NAME}: --layers must be >= 5 (thinner slabs are not 2D for the "
                         f"kernel), got {layers}")
    rows, thickness, mass = _rows(resolution, layers)
    # the last row's gap to y = 1 is closed by stretching every row's y (a < 1/(2 n) change)
    span = rows[-1][0] + 0.5 * (rows[-1][0] - rows[-2][0])
    stretch = 1.0 / span
    points = []
    for y, n_x, n_z in rows:
        gx = (np.arange(n_x) + 0.5) / n_x
        gz = (np.arange(n_z) + 0.5) * thickness / n_z
        xx, zz = np.meshgrid(gx, gz, indexing="ij")
        points.append(np.stack([xx.ravel(), np.full(xx.size, y * stretch), zz.ravel()], 1))
    positions = np.concatenate(points)
    positions[:, 0] %= 1.0
    positions[:, 2] %= thickness
    y = positions[:, 1]
    velocities = np.zeros_like(positions)
    velocities[:, 0] = shear_velocity(y)
    velocities[:, 1] = SEED * np.sin(4.0 * np.pi * positions[:, 0])
    box = np.array([1.0, 1.0, thickness])
    rho, h = sph_density(positions, mass, smoothing_length_guess(density(y), mass), box)
    return gas_ic(positions, velocities, mass, 1.0 / resolution,
                  internal_energy_from_pressure(PRESSURE, rho, GAMMA), h,
                  recommended_parameters(), box)


def sph_density(positions, mass, h_guess, box):
    """The particles' SPH density and h (:data:`KERNEL` at its default neighbour number;
    periodic ``box``)."""
    from galsph.sph import KERNELS, compute_density
    from galsph.tree import build_tree

    n = len(positions)
    masses = np.full(n, mass)
    tree = build_tree(positions, masses, np.full(n, 1e-3))
    result = compute_density(tree, positions, np.zeros_like(positions), masses, h_guess,
                             np.arange(n), n, KERNELS[KERNEL].id,
                             KERNELS[KERNEL].default_neighbours, box_size=box)
    return result.density, result.smoothing_length


def make_ic_from_args(args) -> SceneIC:
    """:func:`make_ic` with the options parsed by :func:`add_arguments`."""
    return make_ic(**options_from_args(make_ic, args))


def mode_weight(y):
    """McNally et al.'s E(y): exp(-4 pi |y - 1/4|) for y < 1/2, exp(-4 pi |(1 - y) - 1/4|)
    otherwise."""
    y = np.asarray(y, dtype=np.float64)
    return np.where(y < 0.5, np.exp(-4.0 * np.pi * np.abs(y - 0.25)),
                    np.exp(-4.0 * np.pi * np.abs((1.0 - y) - 0.25)))


def linear_amplitude(times) -> np.ndarray:
    """M(t) of the linear evolution of this IC's seeded flow (the reference;
    :func:`galsph.references.kh_linear.linear_mode_amplitude`, N = 256)."""
    from galsph.references.kh_linear import linear_mode_amplitude

    return linear_mode_amplitude(density, shear_velocity, PRESSURE, GAMMA, 4.0 * np.pi, SEED,
                                 mode_weight, times)


def mode_amplitude(gas) -> float:
    """McNally et al.'s M of one snapshot's gas (module docstring)."""
    x = gas["Coordinates"][:, 0]
    y = gas["Coordinates"][:, 1]
    volume = gas["Masses"] / gas["Density"]
    weight = volume * mode_weight(y)
    v_y = gas["Velocities"][:, 1]
    d = np.sum(weight)
    s = np.sum(weight * v_y * np.sin(4.0 * np.pi * x)) / d
    c = np.sum(weight * v_y * np.cos(4.0 * np.pi * x)) / d
    return float(2.0 * np.hypot(s, c))


def compare(outdir) -> dict:
    """The mode amplitude through a Kelvin-Helmholtz run in ``outdir`` (module docstring)."""
    found = profiles.snapshot_times(outdir)
    if not found:
        raise FileNotFoundError(f"{outdir}: no snapshot_*.hdf5")
    times = np.array([t for t, _ in found])
    amplitude = np.array([mode_amplitude(profiles.read_gas(path)) for _, path in found])
    linear = linear_amplitude(times) if times[0] == 0.0 else np.full(times.size, np.nan)
    result = {"times": times, "amplitude": amplitude, "amplitude_linear": linear}
    for wanted in AMPLITUDE_TIMES:
        close = np.abs(times - wanted) < 1e-6
        if close.any():
            result[f"amplitude_{wanted:g}"] = float(amplitude[np.argmax(close)])
            if wanted <= LINEAR_END + 1e-9:
                result[f"amplitude_linear_{wanted:g}"] = float(linear[np.argmax(close)])
    window = (times >= GROWTH_WINDOW[0] - 1e-9) & (times <= GROWTH_WINDOW[1] + 1e-9)
    for key, values in (("growth_rate", amplitude), ("growth_rate_linear", linear)):
        # the slope of ln M over the window
        result[key] = (float(np.polyfit(times[window], np.log(values[window]), 1)[0])
                       if np.count_nonzero(window) >= 2 else float("nan"))
    result["growth_rate_error"] = abs(result["growth_rate"] / result["growth_rate_linear"] - 1.0)
    compared = (times > 0.0) & (times <= AMPLITUDE_WINDOW_END + 1e-9)
    result["amplitude_error"] = (float(np.sqrt(np.mean(np.log(amplitude[compared]
                                                              / linear[compared]) ** 2)))
                                 if compared.any() else float("nan"))
    statistics = profiles.read_statistics(outdir)
    result.update(energy_error_max=energy_error_max(statistics),
                  run_time_end=float(statistics["time"][-1]))
    return result
