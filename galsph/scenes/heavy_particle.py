"""A Plummer sphere with one particle 1e4 times heavier than the others (dark matter only).

A Plummer halo in Henon units (G = M = 1, E = -1/4, scale a = 3 pi / 16, sampled by
:func:`galsph.scenes.plummer.sample_plummer`) of N particles of mass 1 / N, plus one particle of
mass 1e4 / N (5 for the default N = 2000: a "black hole" five times the halo) at rest at the
centre (``--offset`` moves it along x). The halo's velocities are those of its own equilibrium,
so around the heavy particle it is far too cold: it falls in, the particles plunge through the
heavy particle's softened core at speeds ~sqrt(2 G M_heavy / eps) ~ 18 and swing back out. The
stiff parts: the mass ratio 1e4 inside one tree (the node multipoles and the relative opening
criterion see one point dominating a leaf), and the plunging orbits, whose steps
sqrt(2 eta eps / |a|) drop far below dt_max close to the heavy particle.
The heavy particle itself is pulled about by the halo only a little (momentum conservation).

Softening (``Gravity: softening_dm``, shared by all particles, the heavy one included): the
Plummer scene's recommended value for N halo particles (0.031 at N = 2000): the heavy particle is
a softened point mass, resolved as well as the halo is.

Recommended run: ``TimeIntegration: time_end`` = t_cross (0.674, the halo's half-mass crossing
time, as for ``plummer``; the halo's infall takes about a quarter of it in the heavy particle's
field), ``dt_max`` = t_cross / 64; ``Statistics: delta_time`` = t_cross / 64;
``Snapshots: delta_time`` = t_cross / 2; ``TimeIntegration: eta`` = 0.025 / 16. Why: the
criterion sqrt(2 eta eps / |a|) is blind here. Inside the heavy particle's softened core |a|
falls (to zero at its centre) just where a plunging particle is fastest, so the step it is on
when it enters lasts the whole passage: with the code's eta = 0.025 a passage through the core
(2.8 eps at ~18) takes two or three steps and the run loses 14 % of its energy (measured); eta / 4
gives 2.5 %, eta / 16 0.45 % (the leapfrog's dt^2; a tree with theta = 0.3 instead of 0.6 changes
nothing, so it is not the force error). Measured at the defaults: 4096 steps in 7 s, max |dE/E| =
4.5e-3, smallest step 1.6e-4 (six bins below dt_max), the heavy particle moves by 0.006.

Comparison (:func:`compare`): ``energy_error_max`` (statistics.txt), the heavy particle's
displacement from its start in the last snapshot, the bin spread and smallest step
(timesteps.txt).

Options (``galsph ic heavy_particle``): ``-n/--n-particles`` (halo particles, 2000), ``--seed``
(0), ``--mass-ratio`` (1e4), ``--offset`` (0), ``--softening`` (the Plummer value).
"""

from __future__ import annotations

import numpy as np

from galsph.analysis import profiles
from galsph.scenes import check_count, check_positive, dark_matter_ic, options_from_args
from galsph.scenes.cold_collapse import (CODE_DEFAULT_ETA, energy_metrics, nbody_parameter_layer,
                                         read_dark_matter, timestep_metrics)
from galsph.scenes.plummer import (half_mass_crossing_time, henon_sphere_with,
                                   recommended_softening)

NAME = "heavy_particle"
DESCRIPTION = ("Plummer sphere with one particle 1e4 times heavier than the others at its "
               "centre, N-body units")
PHYSICS = {"gravity": "isolated", "hydro": "off", "cosmology": "off"}

DEFAULT_N_PARTICLES = 2000
DEFAULT_MASS_RATIO = 1e4
RUN_CROSSING_TIMES = 1.0
DT_MAX_PER_CROSSING_TIME = 64
STATISTICS_PER_CROSSING_TIME = 64
SNAPSHOTS_PER_CROSSING_TIME = 2
ETA = CODE_DEFAULT_ETA / 16
"""Measured at the defaults: max |dE/E| = 0.14 with eta = 0.025, 2.5e-2 with eta / 4, 4.5e-3 with
eta / 16 (see the module docstring)."""


def recommended_parameters(softening: float) -> dict:
    """The parameter layer of the heavy-particle run (see the module docstring)."""
    t_cross = half_mass_crossing_time()
    return nbody_parameter_layer(RUN_CROSSING_TIMES * t_cross,
                                 t_cross / DT_MAX_PER_CROSSING_TIME,
                                 t_cross / STATISTICS_PER_CROSSING_TIME,
                                 t_cross / SNAPSHOTS_PER_CROSSING_TIME, softening, ETA)


def add_arguments(parser) -> None:
    """Add the heavy-particle options to an argparse parser."""
    parser.add_argument("-n", "--n-particles", type=int, default=DEFAULT_N_PARTICLES,
                        help=f"halo particles (default {DEFAULT_N_PARTICLES}; the heavy one is "
                             f"added with ID N+1)")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument("--mass-ratio", type=float, default=DEFAULT_MASS_RATIO,
                        help=f"heavy particle mass over a halo particle's (default "
                             f"{DEFAULT_MASS_RATIO:g})")
    parser.add_argument("--offset", type=float, default=0.0,
                        help="x position of the heavy particle (default 0: the centre)")
    parser.add_argument("--softening", type=float, default=None,
                        help="Plummer-equivalent softening of every particle (default: the "
                             "Plummer scene's value for N, 0.031 at N = 2000)")


def make_ic(*, n_particles: int = DEFAULT_N_PARTICLES, seed: int = 0,
            mass_ratio: float = DEFAULT_MASS_RATIO, offset: float = 0.0,
            softening: float | None = None):
    """The halo and the heavy particle (ID ``n_particles + 1``), at rest.

    Parameters
    ----------
    n_particles : int
        Halo particles (masses 1 / N).
    seed : int
        Seed of the halo's random generator.
    mass_ratio : float
        Heavy particle mass over a halo particle's.
    offset : float
        x position of the heavy particle.
    softening : float or None
        Plummer-equivalent softening; ``None``:
        :func:`galsph.scenes.plummer.recommended_softening`.
    """
    n_particles = check_count(NAME, n_particles)
    mass_ratio = check_positive(NAME, "--mass-ratio", mass_ratio)
    softening = recommended_softening(n_particles) if softening is None else softening
    softening = check_positive(NAME, "--softening", softening)
    positions, velocities, masses = henon_sphere_with(
        n_particles, seed, np.array([[float(offset), 0.0, 0.0]]), np.zeros((1, 3)),
        [mass_ratio / n_particles])
    return dark_matter_ic(positions, velocities, masses, softening,
                          recommended_parameters(softening))


def make_ic_from_args(args):
    """:func:`make_ic` with the options parsed by :func:`add_arguments`."""
    return make_ic(**options_from_args(make_ic, args))


def compare(outdir) -> dict:
    """The metrics of a heavy-particle run in ``outdir``.

    Keys: ``energy_error_max``, ``energy_error_end``, ``heavy_displacement`` (distance of the
    heaviest particle from where it started, last snapshot against the first), ``steps``,
    ``dt_smallest``, ``bin_spread_max``, ``run_time_end``.
    """
    energy = energy_metrics(outdir)
    energy.pop("statistics")
    first = read_dark_matter(profiles.snapshot_closest_to(outdir, 0.0)[0])
    last = read_dark_matter(profiles.snapshot_closest_to(outdir, energy["run_time_end"])[0])
    heavy_id = first["ParticleIDs"][np.argmax(first["Masses"])]
    start = first["Coordinates"][first["ParticleIDs"] == heavy_id][0]
    end = last["Coordinates"][last["ParticleIDs"] == heavy_id][0]
    return {**energy, "heavy_displacement": float(np.linalg.norm(end - start)),
            **timestep_metrics(outdir)}
