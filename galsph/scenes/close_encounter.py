"""A softened close encounter of two massive particles inside a Plummer halo (dark matter only).

A Plummer halo in Henon units (G = M = 1, E = -1/4, scale a = 3 pi / 16; sampled by
:func:`galsph.scenes.plummer.sample_plummer`) plus two extra "perturber" particles of mass
m_p = 0.02 each (1 % of the halo each; 40 halo particles at N = 2000), started at x = -/+ 0.25 on
opposite sides of the centre, flying at each other along x with a relative speed of 5 sigma_0
(sigma_0^2 = G M / (6 a), the central one-dimensional dispersion: sigma_0 = 0.53, relative speed
2.66, each below the central escape speed 1.84, so they stay bound) and offset in y by an impact
parameter b = eps / 10: they pass through each other's softened core (support 2.8 eps) near the
centre at t_enc ~ 0.25 / 1.33 = 0.19.

The encounter is the stiff part: at the closest approach each perturber feels ~G m_p / eps^2
from the other (and the halo particles near them as much), some 300 times the halo's own field,
so the gravity criterion sqrt(2 eta eps / |a|) asks for steps ~16 times shorter than dt_max:
four bins (``bin_max - bin_min`` >= 3 is checked in the tests). All particles share one
softening, ``Gravity: softening_dm`` = 0.005 (a sixth of the halo's own recommended value at
N = 2000, 0.031: small enough that the perturbers' pull on each other, G m_p / eps^2, stands out
of the halo's field; the halo is a little under-softened for its N, which only adds two-body
noise over this short run).

Recommended run: ``TimeIntegration: time_end`` = 0.75 t_cross = 0.505 (t_cross = 0.674, the
half-mass crossing time, as for ``plummer``: the encounter and as long again after it),
``dt_max`` = t_cross / 64; ``Statistics: delta_time`` = t_cross / 64 (one row per largest step);
``Snapshots: delta_time`` = time_end / 2.

Comparison (:func:`compare`): ``energy_error_max`` (statistics.txt), the error over the rows
before t_enc / 2 (``energy_error_before_encounter``: what the halo alone does), the bin spread
and smallest step (timesteps.txt), the perturbers' separation and speeds in the last snapshot.

Options (``galsph ic close_encounter``): ``-n/--n-particles`` (halo particles, 2000), ``--seed``
(0), ``--softening`` (0.005), ``--perturber-mass`` (0.02), ``--speed-ratio`` (5, relative speed
over sigma_0), ``--impact-ratio`` (0.1, b / eps).
"""

from __future__ import annotations

import numpy as np

from galsph.analysis import profiles
from galsph.scenes import check_count, check_positive, dark_matter_ic, options_from_args
from galsph.scenes.cold_collapse import (energy_metrics, nbody_parameter_layer,
                                         read_dark_matter, timestep_metrics)
from galsph.scenes.plummer import (half_mass_crossing_time, henon_sphere_with,
                                   velocity_dispersion_squared)

NAME = "close_encounter"
DESCRIPTION = ("two massive particles on a softened close encounter (b = eps/10) through a "
               "Plummer halo, N-body units")
PHYSICS = {"gravity": "isolated", "hydro": "off", "cosmology": "off"}

DEFAULT_N_PARTICLES = 2000
DEFAULT_SOFTENING = 0.005
DEFAULT_PERTURBER_MASS = 0.02
DEFAULT_SPEED_RATIO = 5.0
DEFAULT_IMPACT_RATIO = 0.1
START_OFFSET = 0.25
"""|x| of the perturbers at t = 0."""
RUN_CROSSING_TIMES = 0.75
"""time_end over t_cross: 0.505, a whole number (48) of statistics intervals."""
DT_MAX_PER_CROSSING_TIME = 64
STATISTICS_PER_CROSSING_TIME = 64
SNAPSHOTS_PER_RUN = 2


def central_dispersion() -> float:
    """sigma_0, the one-dimensional velocity dispersion at the halo's centre (0.532)."""
    return float(np.sqrt(velocity_dispersion_squared(0.0)))


def encounter_time(speed_ratio: float = DEFAULT_SPEED_RATIO) -> float:
    """Ballistic time of the closest approach, x0 / (v_rel / 2) (0.188 by default)."""
    return START_OFFSET / (0.5 * speed_ratio * central_dispersion())


def recommended_parameters(softening: float = DEFAULT_SOFTENING) -> dict:
    """The parameter layer of the encounter run (see the module docstring)."""
    t_cross = half_mass_crossing_time()
    time_end = RUN_CROSSING_TIMES * t_cross
    return nbody_parameter_layer(time_end, t_cross / DT_MAX_PER_CROSSING_TIME,
                                 t_cross / STATISTICS_PER_CROSSING_TIME,
                                 time_end / SNAPSHOTS_PER_RUN, softening)


def add_arguments(parser) -> None:
    """Add the close-encounter options to an argparse parser."""
    parser.add_argument("-n", "--n-particles", type=int, default=DEFAULT_N_PARTICLES,
                        help=f"halo particles (default {DEFAULT_N_PARTICLES}; two perturbers "
                             f"are added, IDs N+1 and N+2)")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument("--softening", type=float, default=DEFAULT_SOFTENING,
                        help=f"Plummer-equivalent softening of every particle (default "
                             f"{DEFAULT_SOFTENING})")
    parser.add_argument("--perturber-mass", type=float, default=DEFAULT_PERTURBER_MASS,
                        help=f"mass of each perturber (default {DEFAULT_PERTURBER_MASS})")
    parser.add_argument("--speed-ratio", type=float, default=DEFAULT_SPEED_RATIO,
                        help=f"relative speed over the central dispersion (default "
                             f"{DEFAULT_SPEED_RATIO:g})")
    parser.add_argument("--impact-ratio", type=float, default=DEFAULT_IMPACT_RATIO,
                        help=f"impact parameter over the softening (default "
                             f"{DEFAULT_IMPACT_RATIO:g})")


def make_ic(*, n_particles: int = DEFAULT_N_PARTICLES, seed: int = 0,
            softening: float = DEFAULT_SOFTENING, perturber_mass: float = DEFAULT_PERTURBER_MASS,
            speed_ratio: float = DEFAULT_SPEED_RATIO,
            impact_ratio: float = DEFAULT_IMPACT_RATIO):
    """The halo and the two perturbers (IDs ``n_particles + 1`` and ``+ 2``).

    Parameters
    ----------
    n_particles : int
        Halo particles (masses 1 / N).
    seed : int
        Seed of the halo's random generator.
    softening : float
        Plummer-equivalent softening of every particle.
    perturber_mass : float
        Mass of each perturber.
    speed_ratio : float
        Relative speed of the perturbers over the central dispersion sigma_0.
    impact_ratio : float
        Impact parameter over the softening.
    """
    n_particles = check_count(NAME, n_particles)
    softening = check_positive(NAME, "--softening", softening)
    perturber_mass = check_positive(NAME, "--perturber-mass", perturber_mass)
    speed_ratio = check_positive(NAME, "--speed-ratio", speed_ratio)
    impact_ratio = float(impact_ratio)
    if not impact_ratio >= 0:
        raise ValueError(f"{NAME}: --impact-ratio must be >= 0, got {impact_ratio!r}")
    half_b = 0.5 * impact_ratio * softening
    speed = 0.5 * speed_ratio * central_dispersion()
    # symmetric about the origin with opposite velocities: the centre of mass stays at rest
    positions, velocities, masses = henon_sphere_with(
        n_particles, seed, np.array([[-START_OFFSET, -half_b, 0.0], [START_OFFSET, half_b, 0.0]]),
        np.array([[speed, 0.0, 0.0], [-speed, 0.0, 0.0]]), np.full(2, perturber_mass))
    return dark_matter_ic(positions, velocities, masses, softening,
                          recommended_parameters(softening))


def make_ic_from_args(args):
    """:func:`make_ic` with the options parsed by :func:`add_arguments`."""
    return make_ic(**options_from_args(make_ic, args))


def compare(outdir) -> dict:
    """The metrics of an encounter run in ``outdir``.

    Keys: ``energy_error_max``, ``energy_error_end``, ``energy_error_before_encounter`` (rows
    before t_enc / 2), ``encounter_time`` (ballistic), ``perturber_separation_end``
    and ``perturber_speeds_end`` (last snapshot), ``steps``, ``dt_smallest``,
    ``bin_spread_max``, ``run_time_end``.
    """
    energy = energy_metrics(outdir)
    statistics = energy.pop("statistics")
    snapshot_path, _ = profiles.snapshot_closest_to(outdir, energy["run_time_end"])
    last = read_dark_matter(snapshot_path)
    # the perturbers are the two heaviest particles
    heavy = np.argsort(last["Masses"])[-2:]
    separation = float(np.linalg.norm(np.diff(last["Coordinates"][heavy], axis=0)))
    speeds = np.linalg.norm(last["Velocities"][heavy], axis=1)
    t_enc = encounter_time()
    e_total = statistics["E_total"]
    before = statistics["time"] < 0.5 * t_enc
    error_before = float(np.max(np.abs(e_total[before] - e_total[0])) / abs(e_total[0])) \
        if np.any(before) else float("nan")
    return {**energy, "energy_error_before_encounter": error_before, "encounter_time": t_enc,
            "perturber_separation_end": separation,
            "perturber_speeds_end": [float(s) for s in speeds], **timestep_metrics(outdir)}
