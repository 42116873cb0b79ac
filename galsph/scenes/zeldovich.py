"""Zel'dovich pancake: one plane wave collapsing in an expanding box (comoving gravity + SPH).

The comoving tests of DESIGN §4 "zeldovich pancake" and "dark-matter plane wave": a sinusoidal
displacement along x of a cubic lattice in an Einstein-de Sitter box, exact (Zel'dovich 1970)
until its caustic; compared particle by particle, at its Lagrangian position, with
:class:`galsph.references.zeldovich.ZeldovichPlaneWave`.

Set-up (SWIFT's ``examples/Cosmology/ZeldovichPancake_3D``, ``makeIC.py`` and
``zeldovichPancake.yml``; read for the facts, the code is ours)
-----------------------------------------------------------------------------------------------
- Box L = 64 Mpc/h, periodic; Omega_b = 1, Omega_cdm = Omega_lambda = 0 (gas only, EdS), h = 1
  (``--hubble-param``); from z_i = 100 (a_begin = 1/101); the caustic at z_c = 1 (a_c = 1/2).
- n^3 particles (``-n``, 32 as SWIFT), lattice q = (i + 1/2) L / n, IDs 1 + i n^2 + j n + k,
  equal masses Omega_m rho_crit L^3 / n^3, displaced along x by eq. (1) of the reference with
  D = a: x = q - (a_i / a_c) sin(k (q - L/2)) / k, so the caustic forms at the mid-plane
  x = L/2 (SWIFT: q from -L/2, shifted by L/2 afterwards: the same positions).
- Peculiar velocity v_x = a H f (x - q) (SWIFT writes the EdS form -H0 (1 + z_c) / sqrt(1 + z_i)
  sin(k q) / k: the same).
- Gas temperature T = T_i (rho / rho_bar)^(2/3) at z_i, T_i = 100 K (one adiabat), converted
  with mu m_H = 1.6737e-27 kg (:mod:`galsph.scenes.boxes`); physical ``InternalEnergy``.
- SWIFT's run: ``dt_max`` 4e-3 (of ln a), ``dt_min`` 1e-7, snapshots from a = 0.00991 every
  factor 1.04, statistics every 1.02, to a_end = 1; gravity mesh 32 cells, softenings
  (comoving and largest physical) 0.001 Mpc for gas and DM; SPH 48 neighbours (eta 1.2348),
  CFL 0.1; their IC header has Time = 0, h = support / 1.825742 = 1.2348 spacings.

``--dm``: the same wave and box with dark matter only (Omega_cdm = 1, Omega_b = 0), to a_end =
a_c (no hydro; it is exact up to the caustic). Its softening is 1/25 of the mean spacing (0.08
Mpc/h at 32^3; SWIFT's and GADGET-2's ``ConstantCosmoVolume`` choice; the gas keeps SWIFT's
0.001 Mpc/h: a plane wave's sheets feel no force within a plane, so neither matters much).

Recommended run (the IC's ``/Parameters``)
------------------------------------------
``Cosmology`` (h, a_begin, a_end, Omega_cdm, Omega_b, Omega_lambda), ``Physics: gravity
periodic, cosmology comoving`` (hydro density_entropy, or off with ``--dm``),
``InitialConditions: periodic 1`` (``--convention gadget``: also ``cleanup_h_factors 1,
cleanup_velocity_factors 1``), ``TimeIntegration: dt_min 1e-7, dt_max 4e-3``, ``Gravity:
mesh_side_length 2 n, a_smooth 1.25, r_cut_max 4.5, opening relative`` and the comoving /
largest physical
softenings, ``Snapshots: scale_factor_first, delta_time 1.2`` with the first chosen so that a
snapshot falls on the comparison epoch (:func:`comparison_scale_factor`), ``Statistics:
delta_time 1.02``, ``SPH: gamma 5/3``. Snapshot spacing 1.2 instead of SWIFT's 1.04: 26
snapshots of the gas run rather than 118. a_end: 1 for the gas (SWIFT's; the comparison is at
z = 1.5, so ``-P Cosmology:a_end:0.41`` stops after it), a_c for ``--dm`` (``--a-end``).

Units: Mpc, 1e10 Msun, km/s (:data:`galsph.scenes.boxes.MPC_UNITS`; SWIFT's too). Files:
``--convention swift`` (default; h-free, peculiar velocities) or ``gadget`` (h = 0.7 unless
``--hubble-param``: lengths and masses in units/h, velocities v / sqrt(a), header cosmology);
see :mod:`galsph.scenes.boxes`.

Comparison (:func:`compare`)
----------------------------
At the snapshot closest to a = 0.4 (z = 1.5, D / D_c = 0.8) for gas, a = a_c / 2 for dark
matter (or ``scale_factor``), read in GADGET-4's convention
(:func:`galsph.io.comoving_snapshot.read_comoving_snapshot`), each particle is compared with the
exact solution at *that snapshot's* a and at its Lagrangian q (from its ID):

- ``position_rms_error``, ``position_max_error``: |x - x_exact| (3D, minimum image) / L;
- ``velocity_rms_error``, ``velocity_mean_abs_error``, ``velocity_max_error``: of v_x over
  the wave's velocity amplitude a H f (D / D_c) / k (= max |v_x| over q);
  ``transverse_velocity_rms``: rms of v_y, v_z over the same (0 exactly);
- gas: ``density_dex_rms``, ``density_dex_mean_abs``, ``density_dex_max``: log10 of the SPH
  ``Density`` over rho_bar' rho'/rho_bar' (rho_bar' = total mass / L^3);
  ``temperature_dex_rms``, ``temperature_dex_mean_abs``, ``temperature_dex_max`` of T over the
  adiabatic T_i (a_i / a)^2 (rho'/rho_bar')^(2/3), for particles whose exact position is more
  than 2 Mpc/h from the mid-plane (the central 4 Mpc/h left out: SPH smooths the density peak
  over a kernel and the temperature follows it), ``temperature_particles`` their number;
  ``temperature_dex_rms_beyond_4``, ``..._mean_abs_beyond_4``, ``..._max_beyond_4``: the same
  for particles more than 4 Mpc/h from the mid-plane. Why both: from a > 0.25 on the gas within
  ~2.7 Mpc/h (x) of the mid-plane converges in *physical* coordinates (dv_x/dx < 0 with the
  Hubble flow), and SPH's artificial viscosity (GADGET-2's, SWIFT's Gadget-2 scheme's, the
  Cullen & Dehnen switch's alike: their pair terms see an approaching pair) heats it from 0.1 K
  to 10^5-10^6 K before the caustic, and the two sheets at 2.7 and 3.8 Mpc/h whose kernels
  reach into it; the exact solution stays adiabatic. The 4 Mpc/h slab leaves those sheets in,
  the 8 Mpc/h one leaves them out (docs/validation.md).

Options (``galsph ic zeldovich``): ``-n/--resolution`` (32), ``--dm``, ``--convention``
(swift), ``--hubble-param``, ``--a-end``.
"""

from __future__ import annotations

import h5py
import numpy as np

from galsph.analysis import profiles
from galsph.io.comoving_snapshot import read_comoving_snapshot
from galsph.particles import DARK_MATTER, GAS
from galsph.references.zeldovich import ZeldovichPlaneWave
from galsph.scenes import SceneIC, options_from_args
from galsph.scenes.boxes import (GAMMA, MPC_UNITS, box_cosmology, box_ic,
                                 box_parameter_layer, check_convention, first_output,
                                 hubble_of, internal_energy_from_temperature,
                                 lagrangian_coordinates, lattice, mean_comoving_density,
                                 minimum_image, temperature_from_internal_energy)
from galsph.scenes.sod import smoothing_length_guess

NAME = "zeldovich"
DESCRIPTION = ("Zel'dovich pancake (SWIFT's ZeldovichPancake_3D): a plane wave in a 64 Mpc/h "
               "Omega_b = 1 box from z = 100, caustic at z = 1; --dm: the same wave of dark "
               "matter")
PHYSICS = {"gravity": "periodic", "hydro": "density_entropy", "cosmology": "comoving"}
DARK_MATTER_PHYSICS = {**PHYSICS, "hydro": "off"}

BOX_SIZE = 64.0
"""Box (the wavelength) in Mpc/h."""
A_BEGIN = 1.0 / 101.0
"""z_i = 100."""
A_CAUSTIC = 0.5
"""z_c = 1."""
TEMPERATURE_BEGIN = 100.0
"""T_i in K: the gas temperature at the mean density at a_begin."""
DEFAULT_RESOLUTION = 32
GAS_A_END = 1.0
DM_A_END = A_CAUSTIC
GAS_COMPARISON_A = 0.4
"""z = 1.5."""
DM_COMPARISON_A = 0.5 * A_CAUSTIC
DT_MAX = 4e-3
"""Largest step of ln a (SWIFT's)."""
SNAPSHOT_RATIO = 1.2
STATISTICS_RATIO = 1.02
GAS_SOFTENING = 0.001
"""Comoving and largest physical gas softening in Mpc/h (SWIFT's)."""
DM_SOFTENING_PER_SPACING = 1.0 / 25.0
CENTRAL_SLAB = 4.0
"""Width in Mpc/h of the central slab left out of the temperature comparison."""


def comparison_scale_factor(dark_matter: bool) -> float:
    """The a of the comparison: z = 1.5 for gas, a_c / 2 for dark matter."""
    return DM_COMPARISON_A if dark_matter else GAS_COMPARISON_A


def scene_cosmology(dark_matter: bool = False, hubble_param: float = 1.0, a_end=None,
                    units=MPC_UNITS):
    """The EdS background of the scene (gas-only Omega_b = 1, or ``dark_matter`` Omega_cdm = 1)."""
    if a_end is None:
        a_end = DM_A_END if dark_matter else GAS_A_END
    omega_cdm, omega_b = (1.0, 0.0) if dark_matter else (0.0, 1.0)
    return box_cosmology(hubble_param, omega_cdm, omega_b, A_BEGIN, float(a_end), units)


def plane_wave(cosmology, box_size: float) -> ZeldovichPlaneWave:
    """The scene's wave: wavelength the box, caustic at a_c on the mid-plane x = L/2."""
    return ZeldovichPlaneWave(cosmology, box_size, A_CAUSTIC, caustic_position=0.5 * box_size)


def exact_state(cosmology, resolution: int, a: float, dark_matter: bool = False) -> dict:
    """The particles of the exact solution at scale factor ``a``, h-free (analysis convention).

    Returns
    -------
    dict
        ``ParticleIDs``, ``Lagrangian`` (q, (N, 3)), ``Coordinates`` (in [0, L)), peculiar
        ``Velocities``, ``Masses``, ``box_size`` and, for gas, comoving ``Density``, physical
        ``InternalEnergy`` and comoving ``SmoothingLength`` (the 48-neighbour support radius at
        the exact density).
    """
    box_size = BOX_SIZE / cosmology.h
    q, ids = lattice(resolution, box_size)
    wave = plane_wave(cosmology, box_size)
    positions = q.copy()
    positions[:, 0] = np.mod(wave.position(q[:, 0], a), box_size)
    velocities = np.zeros_like(q)
    velocities[:, 0] = wave.peculiar_velocity(q[:, 0], a)
    mass = mean_comoving_density(cosmology) * box_size ** 3 / len(q)
    state = {"ParticleIDs": ids, "Lagrangian": q, "Coordinates": positions,
             "Velocities": velocities, "Masses": np.full(len(q), mass), "box_size": box_size}
    if not dark_matter:
        density = mean_comoving_density(cosmology) * wave.density_ratio(q[:, 0], a)
        temperature = wave.temperature(q[:, 0], a, A_BEGIN, TEMPERATURE_BEGIN, GAMMA)
        state.update(Density=density,
                     InternalEnergy=internal_energy_from_temperature(temperature,
                                                                     cosmology.units, GAMMA),
                     SmoothingLength=smoothing_length_guess(density, mass))
    return state


MESH_PER_PARTICLE_SIDE = 2
"""TreePM mesh cells per particle spacing (SWIFT's example: 1). The 32^3 DM plane wave at
a_c / 2 with the relative opening criterion: mesh 64 gives positions 3.2e-4 L and v_x 5.3e-3 of
its amplitude in 141 s on 2 cores, mesh 32 gives 8.2e-4 and 1.13e-2 in 284 s (the finer mesh
carries more of the force, and the short-range walk, out to 4.5 r_s, shrinks 8 times)."""


def recommended_parameters(cosmology, convention: str, resolution: int,
                           dark_matter: bool) -> dict:
    """The parameter layer of the scene (module docstring)."""
    spacing = BOX_SIZE / cosmology.h / resolution
    softening = DM_SOFTENING_PER_SPACING * spacing if dark_matter \
        else GAS_SOFTENING / cosmology.h
    first = first_output(comparison_scale_factor(dark_matter), A_BEGIN, SNAPSHOT_RATIO)
    sections = {} if dark_matter else {"SPH": {"gamma": GAMMA}}
    return box_parameter_layer(
        cosmology, convention, MESH_PER_PARTICLE_SIDE * resolution,
        softening if dark_matter else None,
        None if dark_matter else softening,
        DARK_MATTER_PHYSICS if dark_matter else PHYSICS, DT_MAX, first, SNAPSHOT_RATIO,
        STATISTICS_RATIO, **sections)


def add_arguments(parser) -> None:
    """Add the scene's options to an argparse parser."""
    parser.add_argument("-n", "--resolution", type=int, default=DEFAULT_RESOLUTION,
                        help=f"particles per box side (default {DEFAULT_RESOLUTION}; the TreePM "
                             f"mesh has twice as many cells per side)")
    parser.add_argument("--dm", dest="dark_matter", action="store_true",
                        help="dark matter only (Omega_cdm = 1), run to the caustic")
    parser.add_argument("--convention", choices=("swift", "gadget"), default="swift",
                        help="IC file convention: swift (h-free, peculiar velocities; default) "
                             "or gadget (units/h, sqrt(a) dx/dt, cleanup flags set)")
    parser.add_argument("--hubble-param", type=float, default=None,
                        help="h (default 1 for swift, as SWIFT's example; 0.7 for gadget)")
    parser.add_argument("--a-end", type=float, default=None,
                        help=f"last scale factor (default {GAS_A_END} gas, {DM_A_END} --dm)")


def make_ic(*, resolution: int = DEFAULT_RESOLUTION, dark_matter: bool = False,
            convention: str = "swift", hubble_param: float | None = None,
            a_end: float | None = None) -> SceneIC:
    """The pancake (or ``dark_matter`` plane wave) at a_begin (module docstring).

    Parameters
    ----------
    resolution : int
        Particles per side, >= 4 (32: 32768 particles).
    dark_matter : bool
        Dark matter only instead of gas only.
    convention : {"swift", "gadget"}
        The IC file's convention (:mod:`galsph.scenes.boxes`).
    hubble_param : float or None
        h (default 1 for ``swift``, 0.7 for ``gadget``).
    a_end : float or None
        Last scale factor (default 1 for gas, a_c for dark matter).
    """
    resolution = int(resolution)
    if resolution < 4:
        raise ValueError(f"{NAME}: --resolution must be at least 4, got {resolution}")
    convention = check_convention(NAME, convention)
    cosmology = scene_cosmology(dark_matter, hubble_of(convention, hubble_param), a_end)
    state = exact_state(cosmology, resolution, A_BEGIN, dark_matter)
    parameters = recommended_parameters(cosmology, convention, resolution, dark_matter)
    gravity = parameters["Gravity"]
    softening = gravity["comoving_DM_softening" if dark_matter else "comoving_baryon_softening"]
    gas = {} if dark_matter else {"internal_energy": state["InternalEnergy"],
                                  "smoothing_length": state["SmoothingLength"]}
    return box_ic(cosmology, convention, state["box_size"], state["Coordinates"],
                  state["Velocities"], state["Masses"], DARK_MATTER if dark_matter else GAS,
                  softening, parameters, DARK_MATTER_PHYSICS if dark_matter else PHYSICS,
                  **gas)


def make_ic_from_args(args) -> SceneIC:
    """:func:`make_ic` with the options parsed by :func:`add_arguments`."""
    return make_ic(**options_from_args(make_ic, args))


# --- comparison ---

def _holds_gas(path) -> bool:
    with h5py.File(path, "r") as handle:
        return "PartType0" in handle and handle["PartType0"]["Coordinates"].shape[0] > 0


def _dex(measured, exact) -> np.ndarray:
    return np.log10(np.asarray(measured, np.float64) / np.asarray(exact, np.float64))


def _dex_metrics(prefix: str, dex) -> dict:
    if dex.size == 0:
        return {f"{prefix}_dex_rms": float("nan"), f"{prefix}_dex_mean_abs": float("nan"),
                f"{prefix}_dex_max": float("nan")}
    return {f"{prefix}_dex_rms": float(np.sqrt(np.mean(dex ** 2))),
            f"{prefix}_dex_mean_abs": float(np.mean(np.abs(dex))),
            f"{prefix}_dex_max": float(np.max(np.abs(dex)))}


def compare_snapshot(path) -> dict:
    """The metrics of :func:`compare` for one comoving snapshot file (module docstring)."""
    snapshot = read_comoving_snapshot(path, GAMMA)
    gas = snapshot.gas is not None
    particles = snapshot.gas if gas else snapshot.dark_matter
    units = MPC_UNITS if snapshot.units is None else snapshot.units
    a, box_size = snapshot.a, snapshot.box_size
    cosmology = box_cosmology(snapshot.h, snapshot.cosmology["Omega_cdm"],
                              snapshot.cosmology["Omega_b"], min(A_BEGIN, 0.5 * a),
                              max(1.0, a), units)
    wave = plane_wave(cosmology, box_size)
    q, _ = lagrangian_coordinates(particles["ParticleIDs"], box_size)
    exact = q.copy()
    exact[:, 0] = wave.position(q[:, 0], a)
    offset = minimum_image(particles["Coordinates"] - exact, box_size)
    distance = np.sqrt(np.sum(offset ** 2, axis=1)) / box_size
    amplitude = a * float(cosmology.hubble(a)) * float(cosmology.growth_rate(a)) \
        * wave.amplitude(a) / wave.k
    velocity_error = (particles["Velocities"][:, 0] - wave.peculiar_velocity(q[:, 0], a)) \
        / amplitude
    metrics = {
        "kind": "gas" if gas else "dark_matter", "snapshot": str(path),
        "snapshot_scale_factor": float(a), "amplitude": float(wave.amplitude(a)),
        "n_particles": int(len(q)), "velocity_amplitude": float(amplitude),
        "position_rms_error": float(np.sqrt(np.mean(distance ** 2))),
        "position_max_error": float(np.max(distance)),
        "velocity_rms_error": float(np.sqrt(np.mean(velocity_error ** 2))),
        "velocity_mean_abs_error": float(np.mean(np.abs(velocity_error))),
        "velocity_max_error": float(np.max(np.abs(velocity_error))),
        "transverse_velocity_rms": float(np.sqrt(np.mean(particles["Velocities"][:, 1:] ** 2))
                                         / amplitude)}
    if gas:
        mean_density = float(np.sum(particles["Masses"])) / box_size ** 3
        ratio = wave.density_ratio(q[:, 0], a)
        metrics.update(_dex_metrics("density", _dex(particles["Density"],
                                                    mean_density * ratio)))
        a_begin = snapshot.parameters.get("Cosmology", {}).get("a_begin") or A_BEGIN
        temperature = temperature_from_internal_energy(particles["InternalEnergy"], units,
                                                       GAMMA)
        expected = wave.temperature(q[:, 0], a, a_begin, TEMPERATURE_BEGIN, GAMMA)
        distance = np.abs(minimum_image(exact[:, 0] - 0.5 * box_size, box_size)) * snapshot.h
        outside = distance > 0.5 * CENTRAL_SLAB
        metrics.update(_dex_metrics("temperature", _dex(temperature[outside],
                                                        expected[outside])))
        metrics["temperature_particles"] = int(np.count_nonzero(outside))
        # the same beyond 4 Mpc/h of the mid-plane (an 8 Mpc/h slab left out; docstring)
        beyond = distance > CENTRAL_SLAB
        wide = _dex_metrics("temperature", _dex(temperature[beyond], expected[beyond]))
        metrics.update({f"{name}_beyond_4": value for name, value in wide.items()})
    return metrics


def compare(outdir, scale_factor: float | None = None) -> dict:
    """The metrics of a zeldovich run in ``outdir`` against the exact plane wave.

    Parameters
    ----------
    outdir : path
        The run's output directory (GADGET-4-style comoving snapshots).
    scale_factor : float or None
        The a to compare at (the closest snapshot is taken); default 0.4 (z = 1.5) for a
        gas run, a_c / 2 for a dark-matter one.

    Returns
    -------
    dict
        Keys of the module docstring, plus ``kind``, ``snapshot``, ``snapshot_scale_factor``,
        ``amplitude`` (D / D_c there), ``n_particles``, ``velocity_amplitude``.
    """
    times = profiles.snapshot_times(outdir)
    if not times:
        raise ValueError(f"{outdir}: no snapshots")
    if scale_factor is None:
        scale_factor = comparison_scale_factor(not _holds_gas(times[-1][1]))
    path, _ = profiles.snapshot_closest_to(outdir, scale_factor)
    return compare_snapshot(path)
