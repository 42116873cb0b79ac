"""Agertz et al. (2007) "blob" test: a cold, dense cloud in a supersonic wind, hydro only.

A uniform sphere of radius R = 1 and density rho_cl = chi rho_w (chi = 10) sits at rest in
pressure equilibrium with a wind of density rho_w = 1 blowing along +x at Mach 2.7
(gamma = 5/3), in a periodic box. The bow shock, the ram pressure and the Kelvin-Helmholtz and
Rayleigh-Taylor instabilities at the cloud's surface strip and mix it. There is no exact
solution; the measure is how fast the cloud's cold, dense gas disappears, in units of the
cloud-crushing and KH times (Agertz et al. 2007, eqs. 1-3 and §3.3)::

    tau_cr = 2 R chi^(1/2) / v_w,      tau_KH = 1.6 tau_cr.

Grid codes lose most of the cloud by t ~ 2-2.5 tau_KH; classic SPH keeps a large, unmixed
core (Agertz et al. 2007, their Fig. 6), the failure that pressure-entropy SPH and artificial
conduction address. This scene is a benchmark (``scripts/bench_blob.py``), not a test: it
runs at a resolution that takes minutes, far below the 1e6 particles of the comparison.

References
----------
Agertz, Moore, Stadel et al. (2007), MNRAS 380, 963 (the test, tau_KH, the cloud criterion);
Hopkins (2013), MNRAS 428, 2840, §4.6; Borrow et al. (2022), MNRAS 511, 2367 (SPHENIX).

Units: dimensionless (``InternalUnitSystem`` of 1, gravity off): R = 1, rho_w = 1, the wind's
sound speed c_w = 1 (P = rho_w c_w^2 / gamma = 0.6), v_w = 2.7, so tau_cr = 2.342 and
tau_KH = 3.748.

Layout and placement (departures from Agertz et al.: a smaller box, far fewer particles)
--------------------------------------------------------------------------------------
Box [0, 32) x [0, 8) x [0, 8) (Agertz et al.: about 10 x 10 x 40 R), periodic; the cloud's
centre at (4, 4, 4). Equal masses: the wind is a cubic lattice of n points per 8 (``-n``,
default 24, spacing d_w = 8 / n), with the points inside the sphere removed; the cloud is its own
lattice of spacing d_w / chi^(1/3), centred on the cloud, cut to the sphere. n = 24: 1 088
cloud particles (R / d_cl = 6.5) and 55 160 wind particles. u from P on each side; the
wind's particles move at (2.7, 0, 0), the cloud's are at rest. ``SmoothingLength`` the
48-neighbour guess at each side's density; ``Softening`` d_w (unused).

Recommended run
---------------
``TimeIntegration: time_end 2.5 tau_KH (9.37), dt_max 0.05``; ``Snapshots: delta_time
tau_KH / 4``; ``Statistics: delta_time tau_KH / 20``; ``InitialConditions: periodic 1``; the
cubic spline (48 neighbours; minutes, not hours). The wake comes round the periodic box after
32 / 2.7 = 11.9 = 3.2 tau_KH, after the run's end.

Comparison (:func:`compare`)
----------------------------
- ``mass_fraction_<t>``, t in units of tau_KH (``<t>`` formatted ``%.2f``): the mass of the gas
  with rho > 0.64 rho_cl and u < 0.9 u_w (T < 0.9 T_w; Agertz et al.'s criterion for gas
  still belonging to the cloud) over the cloud's initial mass, at each snapshot (below 1 at
  t = 0 by the particles at the cloud's surface, whose SPH density is smoothed across it).
- ``times`` and ``mass_fractions``: the same as lists; ``tau_kh``, ``cloud_particles``,
  ``n_gas``, ``energy_error_max``, ``run_time_end``, ``scheme``.

Options (``galsph ic blob``): ``-n/--resolution`` (24), ``--gamma`` (5/3).
"""

from __future__ import annotations

import h5py
import numpy as np

from galsph.analysis import profiles
from galsph.scenes import SceneIC, options_from_args
from galsph.scenes.sod import (check_gamma, cubic_lattice, energy_error_max, gas_ic,
                               hydro_parameter_layer, internal_energy_from_pressure,
                               smoothing_length_guess)

NAME = "blob"
DESCRIPTION = "Agertz et al. (2007) blob test: a cloud (density contrast 10) in a Mach 2.7 " \
              "wind, periodic, hydro only"
PHYSICS = {"gravity": "off", "hydro": "density_entropy", "cosmology": "off"}

GAMMA = 5.0 / 3.0
CLOUD_RADIUS = 1.0
CONTRAST = 10.0
WIND_DENSITY = 1.0
WIND_SOUND_SPEED = 1.0
MACH = 2.7
BOX = np.array([32.0, 8.0, 8.0])
CLOUD_CENTRE = np.array([4.0, 4.0, 4.0])
DEFAULT_RESOLUTION = 24
#: Agertz et al. (2007): gas still in the cloud has rho > 0.64 rho_cl and T < 0.9 T_wind.
DENSITY_THRESHOLD = 0.64
TEMPERATURE_THRESHOLD = 0.9
KH_PER_CRUSHING = 1.6
RUN_LENGTH = 2.5  # in tau_KH
DT_MAX = 0.05


def pressure(gamma: float = GAMMA) -> float:
    """The common pressure rho_w c_w^2 / gamma."""
    return WIND_DENSITY * WIND_SOUND_SPEED ** 2 / gamma


def wind_speed() -> float:
    """v_w = Mach c_w."""
    return MACH * WIND_SOUND_SPEED


def crushing_time() -> float:
    """tau_cr = 2 R chi^(1/2) / v_w (Agertz et al. 2007, eq. 1)."""
    return 2.0 * CLOUD_RADIUS * float(np.sqrt(CONTRAST)) / wind_speed()


def kh_time() -> float:
    """tau_KH = 1.6 tau_cr, the growth time of the cloud-sized KH mode (Agertz et al. 2007)."""
    return KH_PER_CRUSHING * crushing_time()


def recommended_parameters(gamma: float = GAMMA) -> dict:
    """The parameter layer of a blob run (see the module docstring)."""
    tau = kh_time()
    return hydro_parameter_layer(gamma, RUN_LENGTH * tau, DT_MAX, tau / 4.0, tau / 20.0)


def add_arguments(parser) -> None:
    """Add the blob-test options to an argparse parser."""
    parser.add_argument("-n", "--resolution", type=int, default=DEFAULT_RESOLUTION,
                        help=f"wind lattice points per 8 R (the box's short side; default "
                             f"{DEFAULT_RESOLUTION}: 56 248 particles, 1 088 in the cloud)")
    parser.add_argument("--gamma", type=float, default=GAMMA, help="adiabatic index (5/3)")


def make_ic(*, resolution: int = DEFAULT_RESOLUTION, gamma: float = GAMMA) -> SceneIC:
    """The cloud in its wind (see the module docstring).

    Parameters
    ----------
    resolution : int
        Wind lattice points per box short side (8 R), >= 8.
    gamma : float
        Adiabatic index.
    """
    gamma = check_gamma(NAME, gamma)
    resolution = int(resolution)
    if resolution < 8:
        raise ValueError(f"{NAME}: --resolution must be >= 8, got {resolution}")
    d_wind = BOX[1] / resolution
    counts = np.rint(BOX / d_wind).astype(int)
    wind = cubic_lattice(counts, d_wind)
    wind = wind[np.sum((wind - CLOUD_CENTRE) ** 2, axis=1) >= CLOUD_RADIUS ** 2]
    d_cloud = d_wind / CONTRAST ** (1.0 / 3.0)
    k = int(np.ceil(2.0 * CLOUD_RADIUS / d_cloud)) + 1
    cloud = cubic_lattice((k,) * 3, d_cloud, origin=CLOUD_CENTRE - 0.5 * k * d_cloud)
    cloud = cloud[np.sum((cloud - CLOUD_CENTRE) ** 2, axis=1) < CLOUD_RADIUS ** 2]
    positions = np.concatenate([wind, cloud])
    velocities = np.zeros_like(positions)
    velocities[: len(wind), 0] = wind_speed()
    mass = WIND_DENSITY * d_wind ** 3
    density = np.concatenate([np.full(len(wind), WIND_DENSITY),
                              np.full(len(cloud), CONTRAST * WIND_DENSITY)])
    return gas_ic(positions, velocities, mass, d_wind,
                  internal_energy_from_pressure(pressure(gamma), density, gamma),
                  smoothing_length_guess(density, mass), recommended_parameters(gamma),
                  BOX.copy())


def make_ic_from_args(args) -> SceneIC:
    """:func:`make_ic` with the options parsed by :func:`add_arguments`."""
    return make_ic(**options_from_args(make_ic, args))


def cloud_mass_fraction(gas, cloud_mass: float, gamma: float) -> float:
    """Mass with rho > 0.64 rho_cl and u < 0.9 u_w over ``cloud_mass`` (Agertz et al. 2007)."""
    u_wind = pressure(gamma) / ((gamma - 1.0) * WIND_DENSITY)
    cold_dense = ((gas["Density"] > DENSITY_THRESHOLD * CONTRAST * WIND_DENSITY)
                  & (gas["InternalEnergy"] < TEMPERATURE_THRESHOLD * u_wind))
    return float(np.sum(gas["Masses"][cold_dense]) / cloud_mass)


def compare(outdir) -> dict:
    """The surviving cloud fraction of a blob run in ``outdir`` against t / tau_KH (module
    docstring)."""
    found = profiles.snapshot_times(outdir)
    if not found:
        raise FileNotFoundError(f"{outdir}: no snapshot_*.hdf5")
    first = profiles.read_gas(found[0][1])
    gamma = float(first["gamma"])
    u_cloud = pressure(gamma) / ((gamma - 1.0) * CONTRAST * WIND_DENSITY)
    # the cloud's particles are the IC's at rest (the wind's all move at v_w)
    at_rest = np.sum(first["Velocities"] ** 2, axis=1) < 1e-6 * wind_speed() ** 2
    cloud_mass = float(np.sum(first["Masses"][at_rest]))
    if not np.allclose(first["InternalEnergy"][at_rest], u_cloud, rtol=1e-6) and \
            found[0][0] == 0.0:
        raise ValueError(f"{found[0][1]}: the particles at rest are not the cloud's "
                         "(InternalEnergy differs from the cloud's u); not a blob IC")
    tau = kh_time()
    times, fractions = [], []
    result = {}
    for snapshot_time, path in found:
        gas = first if path == found[0][1] else profiles.read_gas(path)
        fraction = cloud_mass_fraction(gas, cloud_mass, gamma)
        times.append(float(snapshot_time / tau))
        fractions.append(fraction)
        result[f"mass_fraction_{snapshot_time / tau:.2f}"] = fraction
    statistics = profiles.read_statistics(outdir)
    with h5py.File(found[0][1], "r") as handle:
        stored = handle["Parameters"].attrs.get("Physics:hydro", b"density_entropy")
    result.update(times=times, mass_fractions=fractions, tau_kh=tau,
                  cloud_particles=int(np.count_nonzero(at_rest)),
                  n_gas=int(first["Masses"].size),
                  energy_error_max=energy_error_max(statistics),
                  run_time_end=float(statistics["time"][-1]),
                  scheme=stored.decode() if isinstance(stored, bytes) else str(stored))
    return result
