"""Sod (1978) shock tube in a 3D periodic tube, hydro only (no gravity).

The SPH-only shock test of DESIGN §4: two gas states at rest, (rho, P) = (1, 1) on the left and
(0.125, 0.1) on the right, separated by a plane; a rarefaction runs into the dense gas, a contact
and a shock into the thin gas. The run is compared at t = 0.2 with the exact Riemann solution
(:func:`galsph.references.riemann.solve_riemann`).

References
----------
Sod (1978), J. Comput. Phys. 27, 1 (the set-up); Toro (2009), *Riemann Solvers and Numerical
Methods for Fluid Dynamics*, §4 (the exact solver), §4.3.3 test 1 (= Sod); Springel (2005), MNRAS
364, 1105, §6.1 and SWIFT's ``examples/HydroTests/SodShock_3D`` (the 3D SPH versions).

Units
-----
Dimensionless: ``InternalUnitSystem`` lengths, masses and velocities of 1 (cgs) and
``PhysicalConstants: G: 1`` (DESIGN §2.1); gravity is off, so G matters for nothing.

Layout of the periodic tube (shared with :mod:`galsph.scenes.strong_shock`)
---------------------------------------------------------------------------
Box [0, 2) x [0, w) x [0, w), periodic in all three directions. A periodic tube needs two
interfaces, so the states are mirrored: the **left state fills 0.5 <= x < 1.5**, the **right
state fills x < 0.5 and x >= 1.5** (one slab of length 1 across the periodic boundary). The
interface at x = 1.5 is the standard problem (left state on the left, waves run to +x); the one
at x = 0.5 is its mirror image (waves run to -x). The planes x = 1 and x = 0 (= 2) are mirror
planes of the flow; nothing reaches them before t_end (at t = 0.2 the rarefaction head is 0.24
(gamma 1.4) or 0.26 (5/3) from its interface, the shock 0.35 or 0.36: all < 0.5). The comparison
folds x < 1 onto [1, 2] (x -> 2 - x, v_x -> -v_x), which turns the mirror interface into the
standard one at x0 = 1.5: every particle is compared, in the frame of its own interface.

Placement: cubic lattices, points at (i + 1/2) d. Equal particle masses everywhere; the density
contrast comes from the **spacing**: the denser state has spacing d = 1 / n (n = ``-n``,
particles per unit length) and the thinner one k d with k^3 = rho_dense / rho_thin (Sod: 8, so
k = 2). A lattice plane of each state sits d_state / 2 from each interface, so the gap across
the contact is (d_dense + d_thin) / 2. Why: masses differing by 8 across the contact (an equal
lattice) put particles of very different h side by side and are a known source of SPH pressure
blips at contacts; equal masses keep the kernel mass the same on both sides. The cost is a
discrete state: k must be an integer (8 = 2^3 here), and n a multiple of 2 k (4 for Sod; see
:func:`tube_layout`). The width w is ``TRANSVERSE_CELLS`` = 20 dense spacings (10 thin ones),
w = 20 / n: 2.75 support radii of the thin gas with the tubes' Wendland C4 and its 200
neighbours (h = 3.63 k d on a lattice; 4.4 with the cubic spline's 48), 5.5 of the dense gas, so
every kernel is narrower than half the width and the minimum image counts each neighbour once.

Gas state: ``InternalEnergy`` u = P / ((gamma - 1) rho), velocities 0, gamma from ``--gamma``
(5/3 default; 1.4 is Sod's and Toro's value). Initial ``SmoothingLength`` (support radius) from
the state's density with 48 neighbours, h = (3 48 m / (4 pi rho))^{1/3}. ``Softening`` is unused
(gravity off); it is filled with the dense spacing because the IC reader asks every gas particle
for one.

Recommended run (the parameter layer of :func:`recommended_parameters`)
-----------------------------------------------------------------------
``TimeIntegration: time_end 0.2, dt_max 2.5e-3``; ``Snapshots: delta_time 0.05``; ``Statistics:
delta_time 0.01``; ``InitialConditions: periodic 1``; ``SPH: gamma, kernel wendland_c4``.

Kernel: Wendland C4 with its 200 neighbours (Dehnen & Aly 2012), not the code's default cubic
spline with 48. On the lattice the cubic spline's plateaus are wrong by an amount that does not
shrink with resolution: the rarefied dense gas stays at rho = 0.56 and P = 0.38 instead of 0.48
and 0.29 (+17 % and +30 %) at n = 32, 64 and 128 alike, so L1 rho stays at 0.028-0.029. The
error is SPH's zeroth-order (E0) error on the strained, anisotropic lattice behind the waves; it
shrinks with the number of neighbours inside the kernel (cubic spline with 64: +9 %), and a
smooth wide kernel removes it (C4: plateaus within 2 %). Price's ndspmhd notes the same for
lattice tubes ("use the quintic kernel ... NOT the same thing as running the cubic spline with
more neighbours"). With C4, L1 rho is 0.0202, 0.0114 and 0.0064 at n = 32, 64, 128 (first
order: ratios 1.77 and 1.78), L1 v_x 0.066, 0.032, 0.015 and L1 P 0.022, 0.012, 0.0070; the
shock (density front) is at -1.2 %, +0.3 % and +0.5 % of its travel.

dt_max: the Courant step of the dense gas at n = 64 is ~0.15 h / (2 c) ~ 3e-3, the thin gas
ahead of the shock would take ~7e-3; the time-step limiter (on by default) wakes it as the shock
arrives, and dt_max = 2.5e-3 (the shock, speed 1.75, crosses 0.04 of the thin gas's h in it)
keeps the steps of both states close, as the half-resolution run needs (its h is twice as
large, its steps are not). A dt_max is rounded down to a power-of-two fraction of the
statistics interval, so 2.5e-3 = 0.01 / 4 is used exactly.

Comparison (:func:`compare`)
----------------------------
At the snapshot closest to t_end: the particles, folded onto [1, 2] as above, are binned in x
(bins of the thin state's spacing k d); in each bin the mean over its particles of rho (SPH
``Density``), v_x and P = (gamma - 1) rho u is compared with the mean of the exact solution at
the same particles' positions; L1 = sum over bins of |difference| times the bin width, divided
by the length covered by non-empty bins (per unit length).

Shock position: where the bin mean of the SPH density, scanned from the thin side (x' = 2)
inwards, first reaches half-way between the exact densities ahead of and behind the shock
(linear interpolation between the two bins), in bins of the dense spacing d; compared with
``shock_position(t, 1.5)``, and relative to the distance the shock has travelled. Why the
density: the SPH density is a symmetric kernel average of the particles, so its half-jump point
sits on the compression front of the particle distribution; the particles' own v_x is not
smoothed and leads it (the pressure of the shocked gas reaches a kernel ahead), so the v_x
half-point (``shock_position_velocity``, also returned) is ahead by ~0.4 h (Sod: +3.4 % of the
travel at n = 64 with C4).

Thresholds (:func:`smearing_l1_bounds`): the L1 of the exact solution with its contact and
shock each replaced by a ramp one smoothing length wide on either side, |Delta q| h / 2 per
jump, h the kernel support of the neighbour number the run used. A scheme that resolves
discontinuities to its smoothing length and everything else exactly reaches it; SPH, first
order at discontinuities like every shock-capturing scheme (Godunov's theorem; LeVeque 2002,
§8; Springel 2010, ARA&A 48, 391, §3), should stay below it and halve its error as n doubles.
For P the contact's jump is 0 but density-entropy SPH without artificial conductivity keeps a
pressure blip there (Price 2008, J. Comput. Phys. 227, 10040), so the P bound is twice the
estimate. Measured at n = 64 (C4): rho 0.0114 of 0.0157, v_x 0.0317 of 0.0433, P 0.0123 of
2 x 0.0100.
``energy_error_max`` = max |E_total - E_total(0)| / |E_total(0)| from ``statistics.txt``.

Options (``galsph ic sod``): ``-n/--resolution`` (64), ``--gamma`` (5/3).

Dependencies: :mod:`galsph.analysis.profiles`; the reference :mod:`galsph.references.riemann` is
imported only by :func:`compare`.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from galsph.analysis import profiles
from galsph.particles import GAS, Particles
from galsph.scenes import DIMENSIONLESS_UNITS, SceneIC, options_from_args, run_parameter_layer

NAME = "sod"
DESCRIPTION = "Sod shock tube (rho 1 : 0.125, P 1 : 0.1) in a 3D periodic tube, hydro only"
PHYSICS = {"gravity": "off", "hydro": "density_entropy", "cosmology": "off"}

LEFT = (1.0, 0.0, 1.0)
"""Left state (rho, v_x, P), filling 0.5 <= x < 1.5."""
RIGHT = (0.125, 0.0, 0.1)
"""Right state (rho, v_x, P), filling x < 0.5 and x >= 1.5."""
GAMMA = 5.0 / 3.0
DEFAULT_RESOLUTION = 64
TUBE_LENGTH = 2.0
INTERFACES = (0.5, 1.5)
"""The mirror interface (waves to -x) and the standard one (waves to +x)."""
TRANSVERSE_CELLS = 20
"""Tube width in dense-state lattice spacings."""
GUESS_NEIGHBOURS = 48
"""Neighbour number of the initial smoothing-length guess (the cubic spline's default)."""

TIME_END = 0.2
DT_MAX = 2.5e-3
SNAPSHOT_INTERVAL = 0.05
STATISTICS_INTERVAL = 0.01

TUBE_KERNEL = "wendland_c4"
"""Kernel of the tube scenes (module docstring: the cubic spline's plateaus do not converge)."""

"""Cgs units of 1 and G = 1 (SWIFT's idealised-test convention)."""

REFERENCE_MODULE = "galsph.references.riemann"


# --- helpers shared by the hydro-only scenes (sod, strong_shock, sedov, noh) ---

def cubic_lattice(counts, spacing: float, origin=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Points origin + (i + 1/2) spacing, i in [0, counts) per axis, shape (prod(counts), 3)."""
    axes = [np.arange(int(c), dtype=np.float64) + 0.5 for c in counts]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    return np.asarray(origin, dtype=np.float64) + spacing * grid


def smoothing_length_guess(density, particle_mass: float,
                           neighbours: int = GUESS_NEIGHBOURS):
    """Support radius holding ``neighbours`` particles: h = (3 N m / (4 pi rho))^{1/3}.

    The fixed-kernel-mass condition of DESIGN §2.3, (4 pi / 3) h^3 rho = N_ngb m; on a cubic
    lattice of spacing d (rho = m / d^3) this is h = 2.25 d for 48 neighbours.
    """
    density = np.asarray(density, dtype=np.float64)
    return np.cbrt(3.0 * neighbours * particle_mass / (4.0 * np.pi * density))


def internal_energy_from_pressure(pressure, density, gamma: float):
    """u = P / ((gamma - 1) rho) of an ideal gas."""
    return np.asarray(pressure, dtype=np.float64) / ((gamma - 1.0) * np.asarray(density, float))


def hydro_parameter_layer(gamma: float, time_end: float, dt_max: float,
                          snapshot_interval: float, statistics_interval: float,
                          kernel: str = "cubic_spline") -> dict:
    """The parameter layer of a periodic, dimensionless hydro-only scene."""
    return run_parameter_layer(DIMENSIONLESS_UNITS, True, time_end, dt_max, snapshot_interval,
                               statistics_interval, InitialConditions={"periodic": 1},
                               SPH={"kernel": kernel, "gamma": float(gamma)})


def centred_cube_lattice(scene: str, resolution: int, box_size: float):
    """``resolution^3`` lattice points filling the periodic cube of side ``box_size``, and their
    spacing; ``resolution`` must be even and >= 4, so that the cube's centre is a lattice-cell
    corner (the Sedov and Noh scenes converge on it)."""
    resolution = int(resolution)
    if resolution < 4 or resolution % 2:
        raise ValueError(f"{scene}: --resolution must be an even number >= 4 (the centre is a "
                         f"lattice-cell corner), got {resolution}")
    spacing = box_size / resolution
    return cubic_lattice((resolution,) * 3, spacing), spacing


def gas_ic(positions, velocities, mass: float, softening: float, internal_energy,
           smoothing_length, parameters: dict, box_size) -> SceneIC:
    """A :class:`SceneIC` of equal-mass gas (IDs 1..N in input order) in a periodic box, in
    :data:`galsph.scenes.DIMENSIONLESS_UNITS`."""
    n = len(positions)
    particles = Particles.from_arrays(
        positions, velocities, mass, part_type=np.full(n, GAS, np.int8), softening=softening,
        InternalEnergy=internal_energy, SmoothingLength=smoothing_length)
    return SceneIC(particles=particles, units=DIMENSIONLESS_UNITS, parameters=parameters,
                   box_size=box_size)


def check_gamma(scene: str, gamma: float) -> float:
    """gamma as a float, or an error naming the scene when it is not > 1."""
    gamma = float(gamma)
    if not gamma > 1.0:
        raise ValueError(f"{scene}: --gamma must exceed 1, got {gamma!r}")
    return gamma


def energy_error_max(statistics: dict) -> float:
    """max |E_total(t) - E_total(0)| / |E_total(0)| over the rows of ``statistics.txt``."""
    e_total = statistics["E_total"]
    if e_total.size == 0:
        raise ValueError("statistics.txt has no rows")
    return float(np.max(np.abs(e_total - e_total[0])) / abs(e_total[0]))


class RunEnd(NamedTuple):
    """A finished run as a comparison reads it (:func:`read_run_end`)."""

    statistics: dict
    snapshot_path: object
    snapshot_time: float
    gas: dict


def read_run_end(outdir, time: float) -> RunEnd:
    """``statistics.txt`` of the run in ``outdir`` and the gas of its snapshot closest to
    ``time``."""
    statistics = profiles.read_statistics(outdir)
    snapshot_path, snapshot_time = profiles.snapshot_closest_to(outdir, time)
    return RunEnd(statistics, snapshot_path, snapshot_time, profiles.read_gas(snapshot_path))


def run_end_metrics(run: RunEnd) -> dict:
    """The keys every hydro comparison ends with: ``energy_error_max``, ``snapshot_time``,
    ``snapshot``, ``gamma``, ``n_gas``, ``run_time_end``."""
    return {"energy_error_max": energy_error_max(run.statistics),
            "snapshot_time": float(run.snapshot_time), "snapshot": str(run.snapshot_path),
            "gamma": float(run.gas["gamma"]), "n_gas": int(len(run.gas["Masses"])),
            "run_time_end": float(run.statistics["time"][-1])}


# --- the tube ---

@dataclass
class TubeLayout:
    """Geometry of the mirrored periodic tube (see the module docstring).

    Attributes
    ----------
    box_size : ndarray (3,)
        (2, w, w).
    spacing_left, spacing_right : float
        Lattice spacings of the two states.
    particle_mass : float
        The one particle mass, rho_dense d_dense^3.
    """

    box_size: np.ndarray
    spacing_left: float
    spacing_right: float
    particle_mass: float


def spacing_ratio(scene: str, rho_dense: float, rho_thin: float) -> int:
    """The integer k with k^3 = rho_dense / rho_thin, or an error."""
    k = int(round((rho_dense / rho_thin) ** (1.0 / 3.0)))
    if k < 1 or abs(k ** 3 - rho_dense / rho_thin) > 1e-9 * rho_dense / rho_thin:
        raise ValueError(f"{scene}: equal-mass lattices need a density ratio that is an integer "
                         f"cubed, got {rho_dense / rho_thin!r}")
    return k


def tube_layout(scene: str, rho_left: float, rho_right: float, resolution: int) -> TubeLayout:
    """Spacings, box and mass of the tube with ``resolution`` dense particles per unit length.

    The dense state has spacing d = 1 / resolution, the thin one k d (:func:`spacing_ratio`).
    Each state's regions (lengths 1 and 2 x 0.5) and the width 20 d must hold whole cells of
    both spacings: resolution a multiple of 2 k and 20 a multiple of k.
    """
    resolution = int(resolution)
    dense, thin = max(rho_left, rho_right), min(rho_left, rho_right)
    k = spacing_ratio(scene, dense, thin)
    if resolution < 2 * k or resolution % (2 * k) or TRANSVERSE_CELLS % k:
        raise ValueError(f"{scene}: --resolution must be a positive multiple of {2 * k} "
                         f"(whole lattice cells of both states in each half-tube), got "
                         f"{resolution}")
    d = 1.0 / resolution
    width = TRANSVERSE_CELLS * d
    spacing_left = d if rho_left >= rho_right else k * d
    spacing_right = d if rho_right > rho_left else k * d
    return TubeLayout(box_size=np.array([TUBE_LENGTH, width, width]),
                      spacing_left=spacing_left, spacing_right=spacing_right,
                      particle_mass=dense * d ** 3)


def tube_ic(scene: str, left, right, gamma: float, resolution: int,
            parameters: dict) -> SceneIC:
    """The mirrored tube's initial conditions, with the scene's ``parameters``.

    Parameters
    ----------
    left, right : (rho, v_x, P)
        States of 0.5 <= x < 1.5 and of the rest. On the mirror side (x < 1) the velocity is
        reflected (v_x -> -v_x), so both interfaces are the same Riemann problem.
    """
    gamma = check_gamma(scene, gamma)
    layout = tube_layout(scene, left[0], right[0], resolution)
    width = layout.box_size[1]
    pieces = []
    for (rho, v_x, pressure), spacing, regions in (
            (left, layout.spacing_left, [(0.5, 1.5)]),
            (right, layout.spacing_right, [(0.0, 0.5), (1.5, 2.0)])):
        cells_across = int(round(width / spacing))
        for start, stop in regions:
            cells_along = int(round((stop - start) / spacing))
            x = cubic_lattice((cells_along, cells_across, cells_across), spacing, (start, 0, 0))
            velocity = np.zeros_like(x)
            velocity[:, 0] = np.where(x[:, 0] < 1.0, -v_x, v_x)
            n = len(x)
            pieces.append((x, velocity, np.full(n, rho), np.full(n, pressure)))
    positions, velocities, density, pressure = (np.concatenate(column)
                                                for column in zip(*pieces))
    mass = layout.particle_mass
    return gas_ic(positions, velocities, mass, min(layout.spacing_left, layout.spacing_right),
                  internal_energy_from_pressure(pressure, density, gamma),
                  smoothing_length_guess(density, mass), parameters, layout.box_size)


def fold_tube(x, v_x, centre: float = 1.0):
    """Fold the mirror half x < centre onto [centre, 2 centre): x -> 2 centre - x, v_x -> -v_x."""
    mirror = x < centre
    return np.where(mirror, 2.0 * centre - x, x), np.where(mirror, -v_x, v_x)


def compare_tube(scene: str, outdir, left, right, time: float) -> dict:
    """Metrics of a tube run against the exact Riemann solution (see :mod:`galsph.scenes.sod`)."""
    riemann = importlib.import_module(REFERENCE_MODULE)
    run = read_run_end(outdir, time)
    gas, snapshot_time = run.gas, run.snapshot_time
    gamma = gas["gamma"]
    x, v_x = fold_tube(gas["Coordinates"][:, 0], gas["Velocities"][:, 0])
    rho = gas["Density"]
    pressure = (gamma - 1.0) * rho * gas["InternalEnergy"]
    solution = riemann.solve_riemann(*left, *right, gamma)
    x0 = INTERFACES[1]
    rho_exact, v_exact, p_exact = (np.asarray(a, dtype=np.float64)
                                   for a in solution.sample(x, snapshot_time, x0=x0))

    layout = tube_layout(scene, left[0], right[0], _resolution_of(gas, left, right))
    coarse = max(layout.spacing_left, layout.spacing_right)
    fine = min(layout.spacing_left, layout.spacing_right)
    edges = np.linspace(1.0, 2.0, int(round(1.0 / coarse)) + 1)
    errors = {}
    for label, measured, exact in (("rho", rho, rho_exact), ("v_x", v_x, v_exact),
                                   ("P", pressure, p_exact)):
        errors[f"L1_{label}"] = binned_l1(x, measured, exact, edges)

    exact_shock = float(solution.shock_position(snapshot_time, x0))
    ahead = _exact_state(solution, exact_shock + 1e-6 * fine, snapshot_time, x0)
    behind = _exact_state(solution, exact_shock - 1e-6 * fine, snapshot_time, x0)
    shock_edges = np.linspace(1.0, 2.0, int(round(1.0 / fine)) + 1)
    density_shock = front_position(x, rho, 0.5 * (ahead[0] + behind[0]), shock_edges)
    velocity_shock = front_position(x, v_x, 0.5 * (ahead[1] + behind[1]), shock_edges)
    travelled = exact_shock - x0
    bounds = smearing_l1_bounds(solution, snapshot_time, x0, float(gas["Masses"][0]),
                                float(gas["neighbours"]))
    return {**errors, **{f"L1_{k}_smearing": v for k, v in bounds.items()},
            "shock_position": density_shock, "shock_position_exact": exact_shock,
            "shock_position_error": density_shock - exact_shock,
            "shock_position_relative_error": (density_shock - exact_shock) / travelled,
            "shock_position_velocity": velocity_shock,
            "shock_position_velocity_relative_error": (velocity_shock - exact_shock) / travelled,
            **run_end_metrics(run)}


def _exact_state(solution, x, t, x0):
    """(rho, v, P) of the exact solution at one point."""
    return tuple(float(np.asarray(q)[0]) for q in solution.sample(np.array([x]), t, x0=x0))


def smearing_l1_bounds(solution, t, x0, particle_mass: float, neighbours: float) -> dict:
    """L1 (per unit length) of the exact solution with its contact and shock smeared over h.

    Each jump |Delta q| of rho, v and P at the contact and at the shock, replaced by a linear
    ramp of half-width h (the mean of the kernel support radii h = (3 N_ngb m / (4 pi rho))^(1/3)
    of the two sides), differs from the step by |Delta q| h / 2. Their sum is the error of a
    scheme that resolves the discontinuities to one smoothing length and everything else
    exactly: the thresholds of DESIGN §4's tube checks (``scripts/stability_report.py``).
    """
    jumps = {"rho": 0.0, "v_x": 0.0, "P": 0.0}
    for position in (solution.contact_position(t, x0), solution.shock_position(t, x0)):
        position = float(position)
        offset = 1e-9 * max(1.0, abs(position))
        left = _exact_state(solution, position - offset, t, x0)
        right = _exact_state(solution, position + offset, t, x0)
        h = 0.5 * sum(smoothing_length_guess(state[0], particle_mass, neighbours)
                      for state in (left, right))
        for k, key in enumerate(jumps):
            jumps[key] += abs(left[k] - right[k]) * h / 2.0
    return jumps


def _resolution_of(gas, left, right) -> int:
    """Dense particles per unit length, recovered from the particle mass: m = rho_dense / n^3."""
    mass = float(gas["Masses"][0])
    return int(round((max(left[0], right[0]) / mass) ** (1.0 / 3.0)))


def binned_l1(x, measured, exact, edges) -> float:
    """L1 error per unit length of bin means: sum |<q> - <q_exact>| dx / (covered length).

    Both means are over the particles of a bin (the exact solution at their positions), so a
    discontinuity inside a bin is averaged the same way for both; empty bins are left out.
    """
    index = np.searchsorted(edges, x, side="right") - 1
    n_bins = len(edges) - 1
    inside = (index >= 0) & (index < n_bins)
    index = index[inside]
    count = np.bincount(index, minlength=n_bins)
    difference = np.bincount(index, weights=measured[inside] - exact[inside], minlength=n_bins)
    filled = count > 0
    widths = np.diff(edges)
    return float(np.sum(np.abs(difference[filled] / count[filled]) * widths[filled])
                 / np.sum(widths[filled]))


def front_position(x, values, threshold: float, edges) -> float:
    """Where the bin mean of ``values``, scanned from the last bin inwards, first reaches
    ``threshold`` (a front: a shock seen in v_x or in the density).

    Linear interpolation between that bin's centre and the next non-empty bin outwards; NaN if
    no bin reaches it.
    """
    index = np.searchsorted(edges, x, side="right") - 1
    n_bins = len(edges) - 1
    inside = (index >= 0) & (index < n_bins)
    count = np.bincount(index[inside], minlength=n_bins)
    total = np.bincount(index[inside], weights=values[inside], minlength=n_bins)
    filled = np.flatnonzero(count > 0)
    centres = 0.5 * (edges[:-1] + edges[1:])[filled]
    mean = total[filled] / count[filled]
    sign = np.sign(threshold) if threshold != 0 else 1.0
    above = np.flatnonzero(sign * mean >= sign * threshold)
    if above.size == 0:
        return float("nan")
    j = above[-1]
    if j == len(mean) - 1:
        return float(centres[j])
    fraction = (mean[j] - threshold) / (mean[j] - mean[j + 1])
    return float(centres[j] + fraction * (centres[j + 1] - centres[j]))


# --- the scene interface (galsph.scenes) ---

def recommended_parameters(gamma: float = GAMMA) -> dict:
    """The parameter layer of a Sod run (see the module docstring)."""
    return hydro_parameter_layer(gamma, TIME_END, DT_MAX, SNAPSHOT_INTERVAL, STATISTICS_INTERVAL,
                                 kernel=TUBE_KERNEL)


def add_arguments(parser) -> None:
    """Add the Sod options to an argparse parser."""
    parser.add_argument("-n", "--resolution", type=int, default=DEFAULT_RESOLUTION,
                        help=f"dense-side particles per unit length (default "
                             f"{DEFAULT_RESOLUTION}; a multiple of 4)")
    parser.add_argument("--gamma", type=float, default=GAMMA,
                        help="adiabatic index (default 5/3; Sod's value is 1.4)")


def make_ic(*, resolution: int = DEFAULT_RESOLUTION, gamma: float = GAMMA) -> SceneIC:
    """The Sod tube (see the module docstring for the layout).

    Parameters
    ----------
    resolution : int
        Dense-side particles per unit length, a multiple of 4; the thin side has half as many.
        64: 28 800 particles (25 600 dense, 3 200 thin).
    gamma : float
        Adiabatic index.
    """
    return tube_ic(NAME, LEFT, RIGHT, gamma, resolution, recommended_parameters(gamma))


def make_ic_from_args(args) -> SceneIC:
    """:func:`make_ic` with the options parsed by :func:`add_arguments`."""
    return make_ic(**options_from_args(make_ic, args))


def compare(outdir) -> dict:
    """The metrics of a Sod run in ``outdir`` at t = 0.2 against the exact Riemann solution.

    Keys: ``L1_rho``, ``L1_v_x``, ``L1_P`` (per unit length), ``L1_rho_smearing``,
    ``L1_v_x_smearing``, ``L1_P_smearing`` (:func:`smearing_l1_bounds`), ``shock_position``
    (density front), ``shock_position_exact``, ``shock_position_error``,
    ``shock_position_relative_error`` (over the distance travelled),
    ``shock_position_velocity`` and ``shock_position_velocity_relative_error`` (v_x front),
    ``energy_error_max``, ``snapshot_time``, ``snapshot``, ``gamma``, ``n_gas``,
    ``run_time_end``.
    """
    return compare_tube(NAME, outdir, LEFT, RIGHT, TIME_END)
