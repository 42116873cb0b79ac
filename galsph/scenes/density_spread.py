"""A dense Plummer clump inside a diffuse Plummer sphere: a 1e6 spread in density (dark matter).

Two concentric Plummer spheres (each sampled from its own isotropic distribution function by
:func:`galsph.scenes.plummer.sample_plummer`), in G = 1 units:

- the diffuse sphere, mass M_d and scale a_d = 1;
- the clump, mass M_c = q M_d (``--mass-ratio`` q, default 0.1) and scale a_c chosen so that the
  central densities rho_0 = 3 M / (4 pi a^3) differ by ``--contrast`` C (default 1e6):
  a_c = a_d (q / C)^{1/3} = 0.00464 by default.

The total mass M_d + M_c is 1; all particles have the same mass 1 / N, so the clump holds the
fraction q / (1 + q) of them (182 of the default N = 2000). Dynamical times scale as
rho^{-1/2}: the clump's half-mass crossing time, 1.5e-3, is 1000 times the diffuse sphere's, 1.6.
That is the stiff part: one run, one tree, steps spread over a factor ~100 (the gravity
criterion sqrt(2 eta eps / |a|), with |a| ~ 0.4 G M / a^2 per component, gives a step ratio
sqrt((M_d / M_c) (a_c / a_d)^2)^{-1} = (q C^2)^{1/6} ~ 46 between the components' typical
particles, and the clump's centre and close pairs go further): seven bins (``bin_max -
bin_min`` >= 6 is checked in the tests).

The clump's 10 % adds to the diffuse sphere's potential only inside ~a_d / 3, so the diffuse
sphere is nearly in equilibrium; the diffuse sphere's potential is flat across the clump
(its tidal field there is ~(a_c / a_d)^3 of the clump's own), so the clump is too.

Softening (``Gravity: softening_dm``, one value for all): the Plummer rule of
:func:`galsph.scenes.plummer.recommended_softening` for the clump (its N and scale), 5.4e-4 by
default: the clump is what must be resolved; the diffuse sphere is then under-softened for its
N, which costs a few short steps of close pairs but nothing else over this run.

Recommended run: ``TimeIntegration: time_end`` 0.2 (130 clump crossing times, 0.13 of the
diffuse sphere's), ``dt_max`` 0.01; ``Statistics: delta_time`` 0.01; ``Snapshots: delta_time``
0.1; ``TimeIntegration: eta`` 0.00625, a quarter of the code's default (the diffuse particles'
own criterion asks for ~0.01). Why eta / 4: with 0.025 the clump gets only ~12 steps per
crossing time and the run loses 1.9e-2 of its energy (measured); with 0.00625, 2.3e-3 (5158
steps in 8 s, smallest step 2.0e-5, bin spread 9; the clump's half-mass radius changed by 3.5 %
when this was written, its two-body relaxation at 182 particles over 130 crossing times). That
change is one realisation of a chaotic, relaxing clump: measured later (issue 16's fourth
session) it scatters between 0.93 and 1.23 of the start over seeds 0-3 and float32 or float64
tree sums, so the slow test's bound of 10.5 % fails for some of them (docs/performance.md).

Comparison (:func:`compare`): ``energy_error_max`` (statistics.txt), the clump's half-mass radius
at the end over its start (the clump must stay in equilibrium), the bin spread and the smallest
step (timesteps.txt).

Options (``galsph ic density_spread``): ``-n/--n-particles`` (2000), ``--seed`` (0),
``--contrast`` (1e6), ``--mass-ratio`` (0.1), ``--softening`` (the clump's Plummer value).
"""

from __future__ import annotations

import numpy as np

from galsph.analysis import profiles
from galsph.scenes import check_count, check_positive, dark_matter_ic, options_from_args
from galsph.scenes.cold_collapse import (CODE_DEFAULT_ETA, energy_metrics, lagrangian_radius,
                                         nbody_parameter_layer, read_dark_matter,
                                         timestep_metrics)
from galsph.scenes.plummer import half_mass_crossing_time, recommended_softening, sample_plummer

NAME = "density_spread"
DESCRIPTION = ("dense Plummer clump (central density 1e6 times higher) at the centre of a "
               "diffuse Plummer sphere, N-body units")
PHYSICS = {"gravity": "isolated", "hydro": "off", "cosmology": "off"}

DEFAULT_N_PARTICLES = 2000
DEFAULT_CONTRAST = 1e6
DEFAULT_MASS_RATIO = 0.1
DIFFUSE_SCALE = 1.0
TOTAL_MASS = 1.0
TIME_END = 0.2
DT_MAX = 0.01
STATISTICS_INTERVAL = 0.01
SNAPSHOT_INTERVAL = 0.1
ETA = CODE_DEFAULT_ETA / 4
"""Measured at the defaults: max |dE/E| = 1.9e-2 with eta = 0.025, 2.3e-3 with eta / 4, 4.9e-4
with eta / 16."""


def components(n_particles: int = DEFAULT_N_PARTICLES, contrast: float = DEFAULT_CONTRAST,
               mass_ratio: float = DEFAULT_MASS_RATIO) -> dict:
    """Masses, scales and particle counts of the two spheres (see the module docstring)."""
    mass_diffuse = TOTAL_MASS / (1.0 + mass_ratio)
    n_clump = int(round(n_particles * mass_ratio / (1.0 + mass_ratio)))
    return {"mass_diffuse": mass_diffuse, "mass_clump": mass_ratio * mass_diffuse,
            "scale_diffuse": DIFFUSE_SCALE,
            "scale_clump": DIFFUSE_SCALE * (mass_ratio / contrast) ** (1.0 / 3.0),
            "n_clump": n_clump, "n_diffuse": n_particles - n_clump}


def central_density(mass: float, scale: float) -> float:
    """rho_0 = 3 M / (4 pi a^3) of a Plummer sphere."""
    return 3.0 * mass / (4.0 * np.pi * scale ** 3)


def recommended_parameters(softening: float) -> dict:
    """The parameter layer of the density-spread run (see the module docstring)."""
    return nbody_parameter_layer(TIME_END, DT_MAX, STATISTICS_INTERVAL, SNAPSHOT_INTERVAL,
                                 softening, ETA)


def add_arguments(parser) -> None:
    """Add the density-spread options to an argparse parser."""
    parser.add_argument("-n", "--n-particles", type=int, default=DEFAULT_N_PARTICLES,
                        help=f"particles in all (default {DEFAULT_N_PARTICLES}; equal masses)")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument("--contrast", type=float, default=DEFAULT_CONTRAST,
                        help=f"central density of the clump over the diffuse sphere's "
                             f"(default {DEFAULT_CONTRAST:g})")
    parser.add_argument("--mass-ratio", type=float, default=DEFAULT_MASS_RATIO,
                        help=f"clump mass over the diffuse sphere's (default "
                             f"{DEFAULT_MASS_RATIO:g})")
    parser.add_argument("--softening", type=float, default=None,
                        help="Plummer-equivalent softening of every particle (default: the "
                             "Plummer rule for the clump, 5.4e-4 at the defaults)")


def make_ic(*, n_particles: int = DEFAULT_N_PARTICLES, seed: int = 0,
            contrast: float = DEFAULT_CONTRAST, mass_ratio: float = DEFAULT_MASS_RATIO,
            softening: float | None = None):
    """The diffuse sphere (IDs 1..N_d) and the clump (IDs N_d+1..N), both centred at the origin.

    Parameters
    ----------
    n_particles : int
        Particles in all, equal masses 1 / N.
    seed : int
        Seed of the random generator (the clump uses ``seed + 1``).
    contrast : float
        Central density of the clump over the diffuse sphere's.
    mass_ratio : float
        Clump mass over the diffuse sphere's.
    softening : float or None
        Plummer-equivalent softening; ``None``: the Plummer rule for the clump, its N and
        scale (:func:`galsph.scenes.plummer.recommended_softening`; 5.4e-4 by default).
    """
    n_particles = check_count(NAME, n_particles, minimum=4)
    contrast = check_positive(NAME, "--contrast", contrast)
    mass_ratio = check_positive(NAME, "--mass-ratio", mass_ratio)
    parts = components(n_particles, contrast, mass_ratio)
    if parts["n_clump"] < 2 or parts["n_diffuse"] < 2:
        raise ValueError(f"{NAME}: --n-particles {n_particles} with --mass-ratio {mass_ratio:g} "
                         f"leaves {parts['n_clump']} clump and {parts['n_diffuse']} diffuse "
                         f"particles; each needs at least 2")
    if softening is None:
        softening = recommended_softening(parts["n_clump"], parts["scale_clump"])
    softening = check_positive(NAME, "--softening", softening)
    sampled = [sample_plummer(parts[f"n_{name}"], seed=seed + k, mass=parts[f"mass_{name}"],
                              scale=parts[f"scale_{name}"])
               for k, name in enumerate(("diffuse", "clump"))]
    positions, velocities, masses = (np.concatenate(arrays) for arrays in zip(*sampled))
    # equal masses 1 / N: the components' masses are then M_c, M_d to within the rounding of
    # n_clump (0.1 % at the defaults), well inside the sampling noise of their velocities
    masses = np.full(n_particles, TOTAL_MASS / n_particles)
    return dark_matter_ic(positions, velocities, masses, softening,
                          recommended_parameters(softening))


def make_ic_from_args(args):
    """:func:`make_ic` with the options parsed by :func:`add_arguments`."""
    return make_ic(**options_from_args(make_ic, args))


def compare(outdir, contrast: float = DEFAULT_CONTRAST,
            mass_ratio: float = DEFAULT_MASS_RATIO) -> dict:
    """The metrics of a density-spread run in ``outdir`` (made with ``contrast``, ``mass_ratio``).

    Keys: ``energy_error_max``, ``energy_error_end``, ``clump_half_mass_radius_start`` and
    ``_end`` (about the clump's centre of mass), ``clump_radius_ratio`` (end / start),
    ``density_contrast`` (the analytic central-density ratio), ``steps``, ``dt_smallest``,
    ``bin_spread_max``, ``run_time_end``.
    """
    energy = energy_metrics(outdir)
    energy.pop("statistics")
    radii = []
    for time in (0.0, energy["run_time_end"]):
        snapshot = read_dark_matter(profiles.snapshot_closest_to(outdir, time)[0])
        n = len(snapshot["Masses"])
        n_clump = components(n, contrast, mass_ratio)["n_clump"]
        clump = snapshot["ParticleIDs"] > n - n_clump
        positions, masses = snapshot["Coordinates"][clump], snapshot["Masses"][clump]
        centre = np.average(positions, axis=0, weights=masses)
        radii.append(lagrangian_radius(positions, masses, centre))
    parts = components(n, contrast, mass_ratio)
    return {**energy, "clump_half_mass_radius_start": radii[0],
            "clump_half_mass_radius_end": radii[1], "clump_radius_ratio": radii[1] / radii[0],
            "density_contrast": central_density(parts["mass_clump"], parts["scale_clump"])
            / central_density(parts["mass_diffuse"], parts["scale_diffuse"]),
            "crossing_time_clump": half_mass_crossing_time(parts["mass_clump"],
                                                           parts["scale_clump"]),
            **timestep_metrics(outdir)}
