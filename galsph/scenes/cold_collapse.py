"""Cold collapse of a uniform sphere (dark matter only): the first of the extreme-gravity scenes.

A uniform sphere of mass M = 1 and radius R = 1, every particle at rest, falls in on itself. A
continuous cold sphere collapses homologously: every shell reaches the centre at the free-fall
time t_ff = pi/2 sqrt(R^3 / (2 G M)) = 1.1107; a particle sphere bounces off its own discreteness
(Poisson noise sets a minimum radius of order R N^{-1/3}) and virialises violently. The run goes
through the first collapse to 1.5 t_ff. The bounce is the stiff part: the density rises by about
three orders of magnitude for a short time, and the steps of the central particles shrink with it.

This module also holds the helpers shared by the extreme-gravity scenes (``close_encounter``,
``heavy_particle``, ``density_spread``), as :mod:`galsph.scenes.sod` does for the hydro scenes:
:func:`nbody_parameter_layer`, :func:`timestep_metrics`,
:func:`read_dark_matter`, :func:`energy_metrics`.

References
----------
Aarseth, Lin & Papaloizou (1988), ApJ 324, 288 and van Albada (1982), MNRAS 201, 939 (cold
collapses of N-body spheres); Binney & Tremaine (2008), eq. 2.39 (the free-fall time).

Units: Henon-like N-body units, G = M = R = 1 (``InternalUnitSystem`` of 1 and
``PhysicalConstants: G: 1``, DESIGN §2.1). Initial potential energy W = -3/5 G M^2 / R = -0.6.

Recommended run (written into the parameter layer)
--------------------------------------------------
- ``TimeIntegration: time_end`` = 1.5 t_ff, ``dt_max`` = t_ff / 64;
  ``Statistics: delta_time`` = t_ff / 32 (the collapse time is located to a fraction of that);
  ``Snapshots: delta_time`` = t_ff / 2; ``TimeIntegration: eta`` = 0.00625, a quarter of the
  code's default: with 0.025 the bounce costs 1.9e-2 of the energy (measured), above the 1e-2
  that an N-body run should keep to; with 0.00625, 3.7e-3, at no extra wall time.
- Softening (``Gravity: softening_dm``, Plummer-equivalent): 0.01 R by default, a tenth of the
  initial mean interparticle spacing (4 pi R^3 / (3 N))^{1/3} = 0.10 R at N = 4000 and well below
  the bounce radius (~R N^{-1/3}), so the bounce is set by the particles, not by the softening.
  That is "small": the central particles at the bounce get steps ~1e-3, 1/1000 of t_ff.

Measured (N = 4000, seed 0, the defaults; 2-core machine): 1010 steps in 35 s, max |dE/E| =
3.7e-3, smallest step 5.4e-4, bin spread 5, collapse at 1.019 t_ff, 2K/|W| = 1.55 at the end
(the bounced sphere has not virialised yet).

Comparison (:func:`compare`): ``energy_error_max`` (statistics.txt), the collapse time (time of
the largest kinetic energy, refined by a parabola through the neighbouring rows) against t_ff,
the virial ratio 2 K / |W| at the end, the bin spread and smallest step of timesteps.txt.

Options (``galsph ic cold_collapse``): ``-n/--n-particles`` (4000), ``--seed`` (0),
``--softening`` (0.01).
"""

from __future__ import annotations

import h5py
import numpy as np

from galsph.analysis import profiles
from galsph.scenes import (DIMENSIONLESS_UNITS, SceneIC, check_count, check_positive,
                           dark_matter_ic, isotropic_directions, options_from_args,
                           run_parameter_layer)

NAME = "cold_collapse"
DESCRIPTION = "cold uniform sphere (M = R = 1, at rest) collapsing, N-body units, to 1.5 t_ff"
PHYSICS = {"gravity": "isolated", "hydro": "off", "cosmology": "off"}

MASS = 1.0
RADIUS = 1.0
DEFAULT_N_PARTICLES = 4000
DEFAULT_SOFTENING = 0.01
RUN_FREE_FALL_TIMES = 1.5
DT_MAX_PER_FREE_FALL_TIME = 64
STATISTICS_PER_FREE_FALL_TIME = 32
SNAPSHOTS_PER_FREE_FALL_TIME = 2


def free_fall_time(mass: float = MASS, radius: float = RADIUS, G: float = 1.0) -> float:
    """t_ff = pi/2 sqrt(R^3 / (2 G M)) of a uniform sphere (1.1107 for G = M = R = 1)."""
    return float(0.5 * np.pi * np.sqrt(radius ** 3 / (2.0 * G * mass)))


# --- helpers shared by the extreme-gravity scenes ---

CODE_DEFAULT_ETA = 0.025
"""``TimeIntegration: eta`` of :mod:`galsph.config`; a scene whose default run, measured, loses
more than 1e-2 of its energy with it recommends eta / 4 (or / 16): the leapfrog's error falls as
dt^2, i.e. as eta (measured: a factor 4-6 per factor 4 in eta in all four scenes)."""


def nbody_parameter_layer(time_end: float, dt_max: float, statistics_interval: float,
                          snapshot_interval: float, softening: float,
                          eta: float = CODE_DEFAULT_ETA) -> dict:
    """The parameter layer of an N-body run in G = 1 units with one dark-matter softening."""
    return run_parameter_layer(DIMENSIONLESS_UNITS, True, time_end, dt_max, snapshot_interval,
                               statistics_interval, eta,
                               Gravity={"softening_dm": float(softening)})


def timestep_metrics(outdir) -> dict:
    """Steps, smallest step and the largest bin spread (bin_max - bin_min) of a run.

    The last row of timesteps.txt (the finished timeline) logs dt = 0 and is left out of the
    smallest step.
    """
    steps = profiles.read_timesteps(outdir)
    if steps["step"].size == 0:
        return {"steps": 0, "dt_smallest": float("nan"), "bin_spread_max": 0}
    dt = steps["dt"][steps["dt"] > 0]
    return {"steps": int(steps["step"][-1]),
            "dt_smallest": float(dt.min()) if dt.size else float("nan"),
            "bin_spread_max": int(np.max(steps["bin_max"] - steps["bin_min"]))}


def energy_metrics(outdir) -> dict:
    """``energy_error_max`` = max |E(t) - E(0)| / |E(0)| over statistics.txt, and its columns."""
    statistics = profiles.read_statistics(outdir)
    e_total = statistics["E_total"]
    if e_total.size == 0:
        raise ValueError(f"{outdir}: statistics.txt has no rows")
    error = np.abs(e_total - e_total[0]) / abs(e_total[0])
    return {"energy_error_max": float(error.max()), "energy_error_end": float(error[-1]),
            "run_time_end": float(statistics["time"][-1]), "statistics": statistics}


def read_dark_matter(snapshot_path) -> dict:
    """``Coordinates``, ``Velocities``, ``Masses``, ``ParticleIDs`` and ``Time`` of a snapshot."""
    with h5py.File(snapshot_path, "r") as handle:
        group = handle["PartType1"]
        fields = {name: group[name][...] for name in ("Coordinates", "Velocities", "Masses",
                                                       "ParticleIDs")}
        fields["Time"] = float(handle["Header"].attrs["Time"])
    return fields


def lagrangian_radius(positions, masses, centre, fraction: float = 0.5) -> float:
    """Radius about ``centre`` holding ``fraction`` of the given particles' mass."""
    radius = np.sqrt(np.sum((positions - centre) ** 2, axis=1))
    order = np.argsort(radius)
    cumulative = np.cumsum(masses[order])
    k = int(np.searchsorted(cumulative, fraction * cumulative[-1]))
    return float(radius[order][min(k, len(radius) - 1)])


# --- the scene ---

def sample_uniform_sphere(n: int, seed: int = 0, mass: float = MASS, radius: float = RADIUS):
    """Positions (n, 3) uniform in a sphere (centre of mass at the origin) and masses (n,)."""
    rng = np.random.default_rng(seed)
    r = radius * rng.uniform(0.0, 1.0, n) ** (1.0 / 3.0)
    positions = r[:, None] * isotropic_directions(rng, n)
    positions -= positions.mean(axis=0)
    return positions, np.full(n, mass / n)


ETA = CODE_DEFAULT_ETA / 4
"""Measured at the defaults: max |dE/E| = 1.9e-2 with eta = 0.025 (the bounce), 3.7e-3 with
eta / 4, at the same wall time (35 s: the all-active steps of dt_max dominate the cost)."""


def recommended_parameters(softening: float = DEFAULT_SOFTENING) -> dict:
    """The parameter layer of the cold collapse (see the module docstring)."""
    t_ff = free_fall_time()
    return nbody_parameter_layer(RUN_FREE_FALL_TIMES * t_ff, t_ff / DT_MAX_PER_FREE_FALL_TIME,
                                 t_ff / STATISTICS_PER_FREE_FALL_TIME,
                                 t_ff / SNAPSHOTS_PER_FREE_FALL_TIME, softening, ETA)


def add_arguments(parser) -> None:
    """Add the cold-collapse options to an argparse parser."""
    parser.add_argument("-n", "--n-particles", type=int, default=DEFAULT_N_PARTICLES,
                        help=f"number of particles (default {DEFAULT_N_PARTICLES})")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument("--softening", type=float, default=DEFAULT_SOFTENING,
                        help=f"Plummer-equivalent softening (default {DEFAULT_SOFTENING} R)")


def make_ic(*, n_particles: int = DEFAULT_N_PARTICLES, seed: int = 0,
            softening: float = DEFAULT_SOFTENING) -> SceneIC:
    """A cold uniform sphere at rest, with its recommended run parameters.

    Parameters
    ----------
    n_particles : int
        Number of dark-matter particles (equal masses M / N).
    seed : int
        Seed of the random generator.
    softening : float
        Plummer-equivalent softening in units of R.
    """
    n_particles = check_count(NAME, n_particles)
    softening = check_positive(NAME, "--softening", softening)
    positions, masses = sample_uniform_sphere(n_particles, seed)
    return dark_matter_ic(positions, np.zeros_like(positions), masses, softening,
                          recommended_parameters(softening))


def make_ic_from_args(args) -> SceneIC:
    """:func:`make_ic` with the options parsed by :func:`add_arguments`."""
    return make_ic(**options_from_args(make_ic, args))


def collapse_time(time, kinetic) -> float:
    """Time of the largest kinetic energy, refined by the vertex of a parabola through its rows."""
    j = int(np.argmax(kinetic))
    if j == 0 or j == len(kinetic) - 1:
        return float(time[j])
    y0, y1, y2 = kinetic[j - 1:j + 2]
    curvature = y0 - 2.0 * y1 + y2
    shift = 0.5 * (y0 - y2) / curvature if curvature < 0 else 0.0
    return float(time[j] + shift * (time[j + 1] - time[j]))


def compare(outdir) -> dict:
    """The metrics of a cold-collapse run in ``outdir``.

    Keys: ``energy_error_max``, ``energy_error_end``, ``collapse_time`` (largest E_kin),
    ``free_fall_time``, ``collapse_time_ratio`` (collapse_time / t_ff), ``virial_ratio_end``
    (2 E_kin / |E_potential| of the last row), ``steps``, ``dt_smallest``, ``bin_spread_max``,
    ``run_time_end``.
    """
    energy = energy_metrics(outdir)
    statistics = energy.pop("statistics")
    t_ff = free_fall_time()
    t_collapse = collapse_time(statistics["time"], statistics["E_kin"])
    return {**energy, "collapse_time": t_collapse, "free_fall_time": t_ff,
            "collapse_time_ratio": t_collapse / t_ff,
            "virial_ratio_end": float(2.0 * statistics["E_kin"][-1]
                                      / abs(statistics["E_potential"][-1])),
            **timestep_metrics(outdir)}
