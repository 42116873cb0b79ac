"""Constant comoving volume: uniform gas in an expanding box must stay uniform (comoving SPH +
gravity).

The DESIGN §4 test "constant comoving volume": gas of uniform density and temperature, at rest
(no peculiar velocity), in an Einstein-de Sitter box from z = 100 to z = 0. Nothing should
happen in comoving coordinates: the comoving density stays rho_bar', the entropy A' = A =
P / rho^gamma stays constant, the physical specific energy falls as a^(-3 (gamma - 1)) = a^-2
(adiabatic expansion), and peculiar velocities stay zero. Any drift measures the comoving
terms of the integrator (drift and kick factors, the Hubble-flow terms of comoving SPH) and the
periodic gravity's force on a uniform medium (zero).

Set-up (SWIFT's ``examples/Cosmology/ConstantCosmoVolume``: ``README``, ``makeIC.py``,
``constant_volume.yml``, ``plotSolution.py``; read for the facts, the code is ours)
-----------------------------------------------------------------------------------------------
- Box 64 Mpc/h, periodic; Omega_b = 1, Omega_cdm = Omega_lambda = 0, h = 1; a_begin = 1/101
  (z = 100) to a_end = 1.
- 32^3 gas particles of equal mass Omega_m rho_crit L^3 / N, T = 100 K everywhere (mu m_H =
  1.6737e-27 kg), velocities 0. SWIFT places them on a 32^3 *gravity glass* it downloads
  ("to minimize the build-up of peculiar velocities"); galsph uses the cubic lattice
  (i + 1/2) L / n instead (no download, and an exact equilibrium: every particle sees the same
  surroundings, so SPH and periodic gravity forces vanish by symmetry; any motion is the
  error of the scheme or of the tree's asymmetric opening).
- SWIFT's run: ``dt_max`` 2e-3 (of ln a), softenings (comoving and largest physical) 0.08
  Mpc = 1/25 of the mean spacing, gravity mesh 32, snapshots from 0.00991 every factor 1.04,
  statistics every 1.1; its plot shows <rho'>/rho_0, <u'>/u_0 and <A>/A_0 within +-1 % and the
  mean and scatter of the peculiar velocities.

Recommended run: the same (softening 1/25 of the spacing, mesh n), snapshots every factor
10^0.1 ending on a = 1 (21 of them), statistics every 1.02; ``Physics: gravity periodic, hydro
density_entropy, cosmology comoving``. Units Mpc, 1e10 Msun, km/s; files in the ``swift``
(default) or ``gadget`` convention (:mod:`galsph.scenes.boxes`).

Comparison (:func:`compare`)
----------------------------
Over every snapshot (GADGET-4 convention, read with
:func:`galsph.io.comoving_snapshot.read_comoving_snapshot`), with rho_bar' = total mass / L^3,
A_0 = (gamma - 1) u_i (rho_bar' / a_i^3)^(1 - gamma) the initial entropy:

- ``density_mean_error``: <rho'> / <rho'>_first - 1 (SPH ``Density``, against the first
  snapshot's: constancy), ``density_offset``: <rho'>_first / rho_bar' - 1 (the SPH estimate's
  offset on the lattice, 4e-3 at 8^3 with 48 neighbours: not an integration error),
  ``density_scatter``: std(rho') / rho_bar';
- ``entropy_mean_error``: <A> / <A>_first - 1, ``entropy_max_error``: max |A / A_first - 1|
  per particle, with A = (gamma - 1) u (rho' / a^3)^(1 - gamma) from the physical u and the
  SPH density (the run sets A from the IC's u at its SPH density, so A_first differs from A_0
  of rho_bar' by the density offset times gamma - 1); ``entropy_offset``: <A>_first / A_0 - 1;
- ``internal_energy_error``: <u> a^2 / (u_i a_i^2) - 1 (the physical u of an adiabat);
- ``velocity_rms`` (km/s, the file's velocity unit), ``velocity_mean`` (largest |component|
  of the mean), ``velocity_rms_over_sound_speed`` (c_s = sqrt(gamma (gamma - 1) u));

each as a list over the snapshots (``scale_factor``) and as the largest |value| (``*_max``).

Options (``galsph ic constant_volume``): ``-n/--resolution`` (32), ``--convention`` (swift),
``--hubble-param``.
"""

from __future__ import annotations

import numpy as np

from galsph.analysis import profiles
from galsph.io.comoving_snapshot import read_comoving_snapshot
from galsph.particles import GAS
from galsph.scenes import SceneIC, options_from_args
from galsph.scenes.boxes import (GAMMA, MPC_UNITS, box_cosmology, box_ic,
                                 box_parameter_layer, check_convention, first_output,
                                 hubble_of, internal_energy_from_temperature, lattice,
                                 mean_comoving_density)
from galsph.scenes.sod import smoothing_length_guess

NAME = "constant_volume"
DESCRIPTION = ("Uniform gas at rest in a 64 Mpc/h Omega_b = 1 box from z = 100 to 0 (SWIFT's "
               "ConstantCosmoVolume on a lattice): it must stay uniform")
PHYSICS = {"gravity": "periodic", "hydro": "density_entropy", "cosmology": "comoving"}

BOX_SIZE = 64.0
"""Box in Mpc/h."""
A_BEGIN = 1.0 / 101.0
A_END = 1.0
TEMPERATURE = 100.0
"""Initial temperature in K."""
DEFAULT_RESOLUTION = 32
DT_MAX = 2e-3
"""Largest step of ln a (SWIFT's)."""
SNAPSHOT_RATIO = 10.0 ** 0.1
STATISTICS_RATIO = 1.02
SOFTENING_PER_SPACING = 1.0 / 25.0
METRICS = ("density_mean_error", "density_scatter", "entropy_mean_error", "entropy_max_error",
           "internal_energy_error", "velocity_rms", "velocity_mean",
           "velocity_rms_over_sound_speed")


def scene_cosmology(hubble_param: float = 1.0, units=MPC_UNITS):
    """The EdS gas-only background of the scene."""
    return box_cosmology(hubble_param, 0.0, 1.0, A_BEGIN, A_END, units)


def recommended_parameters(cosmology, convention: str, resolution: int) -> dict:
    """The parameter layer of the scene (module docstring)."""
    softening = SOFTENING_PER_SPACING * BOX_SIZE / cosmology.h / resolution
    return box_parameter_layer(cosmology, convention, resolution, None, softening, PHYSICS,
                               DT_MAX, first_output(A_END, A_BEGIN, SNAPSHOT_RATIO),
                               SNAPSHOT_RATIO, STATISTICS_RATIO, SPH={"gamma": GAMMA})


def add_arguments(parser) -> None:
    """Add the scene's options to an argparse parser."""
    parser.add_argument("-n", "--resolution", type=int, default=DEFAULT_RESOLUTION,
                        help=f"particles per box side (default {DEFAULT_RESOLUTION}; also the "
                             f"TreePM mesh side)")
    parser.add_argument("--convention", choices=("swift", "gadget"), default="swift",
                        help="IC file convention: swift (h-free, peculiar velocities; default) "
                             "or gadget (units/h, sqrt(a) dx/dt, cleanup flags set)")
    parser.add_argument("--hubble-param", type=float, default=None,
                        help="h (default 1 for swift, as SWIFT's example; 0.7 for gadget)")


def make_ic(*, resolution: int = DEFAULT_RESOLUTION, convention: str = "swift",
            hubble_param: float | None = None) -> SceneIC:
    """The uniform box at a_begin (module docstring).

    Parameters
    ----------
    resolution : int
        Particles per side, >= 4 (32: 32768 particles).
    convention : {"swift", "gadget"}
        The IC file's convention (:mod:`galsph.scenes.boxes`).
    hubble_param : float or None
        h (default 1 for ``swift``, 0.7 for ``gadget``).
    """
    resolution = int(resolution)
    if resolution < 4:
        raise ValueError(f"{NAME}: --resolution must be at least 4, got {resolution}")
    convention = check_convention(NAME, convention)
    cosmology = scene_cosmology(hubble_of(convention, hubble_param))
    box_size = BOX_SIZE / cosmology.h
    positions, _ = lattice(resolution, box_size)
    density = mean_comoving_density(cosmology)
    mass = density * box_size ** 3 / len(positions)
    n = len(positions)
    parameters = recommended_parameters(cosmology, convention, resolution)
    return box_ic(cosmology, convention, box_size, positions, np.zeros((n, 3)), mass, GAS,
                  parameters["Gravity"]["comoving_baryon_softening"], parameters, PHYSICS,
                  internal_energy=np.full(n, internal_energy_from_temperature(
                      TEMPERATURE, cosmology.units, GAMMA)),
                  smoothing_length=np.full(n, smoothing_length_guess(density, mass)))


def make_ic_from_args(args) -> SceneIC:
    """:func:`make_ic` with the options parsed by :func:`add_arguments`."""
    return make_ic(**options_from_args(make_ic, args))


def snapshot_metrics(path) -> dict:
    """The metrics of one snapshot (module docstring), and its ``scale_factor``; a_i is the
    snapshot's ``Cosmology:a_begin`` parameter (1/101 when it has none)."""
    snapshot = read_comoving_snapshot(path, GAMMA)
    if snapshot.gas is None:
        raise ValueError(f"{path}: no gas in this snapshot")
    gas, a = snapshot.gas, snapshot.a
    a_begin = snapshot.parameters.get("Cosmology", {}).get("a_begin") or A_BEGIN
    units = MPC_UNITS if snapshot.units is None else snapshot.units
    mean_density = float(np.sum(gas["Masses"])) / snapshot.box_size ** 3
    u_begin = internal_energy_from_temperature(TEMPERATURE, units, GAMMA)
    entropy_begin = (GAMMA - 1.0) * u_begin * (mean_density / a_begin ** 3) ** (1.0 - GAMMA)
    density, u = gas["Density"], gas["InternalEnergy"]
    entropy = (GAMMA - 1.0) * u * (density / a ** 3) ** (1.0 - GAMMA)
    speed_squared = np.sum(gas["Velocities"] ** 2, axis=1)
    sound_speed = np.sqrt(GAMMA * (GAMMA - 1.0) * u)
    order = np.argsort(gas["ParticleIDs"])  # per particle, in ID order
    return {"scale_factor": float(a),
            "density_mean": float(np.mean(density)),
            "density_offset": float(np.mean(density) / mean_density - 1.0),
            "density_scatter": float(np.std(density) / mean_density),
            "entropy_mean": float(np.mean(entropy)),
            "entropy": entropy[order],
            "entropy_offset": float(np.mean(entropy) / entropy_begin - 1.0),
            "internal_energy_error": float(np.mean(u) * a ** 2 / (u_begin * a_begin ** 2)
                                           - 1.0),
            "velocity_rms": float(np.sqrt(np.mean(speed_squared))),
            "velocity_mean": float(np.max(np.abs(np.mean(gas["Velocities"], axis=0)))),
            "velocity_rms_over_sound_speed": float(np.sqrt(np.mean(speed_squared
                                                                   / sound_speed ** 2)))}


def compare(outdir) -> dict:
    """The metrics of a constant_volume run in ``outdir``, over all its snapshots.

    Returns
    -------
    dict
        ``scale_factor`` (list), each of :data:`METRICS` as a list over the snapshots and its
        largest |value| as ``<name>_max``, ``density_offset``, ``entropy_offset``,
        ``n_snapshots``, ``final_scale_factor``.
    """
    times = profiles.snapshot_times(outdir)
    if not times:
        raise ValueError(f"{outdir}: no snapshots")
    rows = [snapshot_metrics(path) for _, path in times]
    first = rows[0]
    entropy_first = first["entropy"]
    for row in rows:
        # constancy: against the first snapshot (module docstring)
        row["density_mean_error"] = (row["density_mean"] / first["density_mean"]) - 1.0
        row["entropy_mean_error"] = (row["entropy_mean"] / first["entropy_mean"]) - 1.0
        row["entropy_max_error"] = float(np.max(np.abs(row.pop("entropy")
                                                       / entropy_first - 1.0)))
    result = {"scale_factor": [row["scale_factor"] for row in rows],
              "density_offset": first["density_offset"],
              "entropy_offset": first["entropy_offset"]}
    for name in METRICS:
        values = [row[name] for row in rows]
        result[name] = values
        result[f"{name}_max"] = float(np.max(np.abs(values)))
    result.update(n_snapshots=len(rows), final_scale_factor=rows[-1]["scale_factor"])
    return result
