"""Noh (1987) implosion: cold gas streaming at unit speed onto a point, hydro only.

The SPH-only stability test of DESIGN §4: a uniform, pressureless gas (rho0 = 1) moves radially
inwards at v0 = 1. A shock forms at the centre and runs out at (gamma - 1) v0 / 2 (1/3 for
gamma = 5/3); the shocked gas is at rest with density rho0 ((gamma + 1) / (gamma - 1))^3 = 64
(3D, 5/3) and u = v0^2 / 2, and the inflow ahead of it is compressed geometrically,
rho = rho0 (1 + v0 t / r)^2. SPH's known failure is "wall heating": excess entropy and a density
hole within a few smoothing lengths of the centre, where the shock formed; the test measures the
plateau away from it. Compared at t_end with the exact solution
(:func:`galsph.references.noh.noh_solution`).

References
----------
Noh (1987), J. Comput. Phys. 72, 78 (the problem and wall heating); Liska & Wendroff (2003),
SIAM J. Sci. Comput. 25, 995 (its role in code comparisons); Springel (2010), MNRAS 401, 791,
§8.4 and Rosswog (2015), Living Rev. Comput. Astrophys. 1, 1 (SPH results).

Units: dimensionless (``InternalUnitSystem`` of 1, ``PhysicalConstants: G: 1``; gravity off).

Layout and placement
--------------------
Box [0, 2)^3, periodic, centre c = (1, 1, 1). A cubic lattice of n^3 points (i + 1/2) d,
d = 2 / n (``-n``, default 48: 110 592 particles; even, so c is a cell corner and no particle
sits at the singular centre), equal masses rho0 d^3; velocities -v0 (x - c) / |x - c|;
u = 1e-6 (P / (rho v0^2) = 7e-7: cold); ``SmoothingLength`` the 48-neighbour guess at rho0,
h0 = 2.25 d. ``Softening`` (unused, gravity off): d.

The periodic box is not the infinite medium of the exact solution: across each face the flows
of the two sides part (v = -r_hat on both), so gas missing beyond the faces is felt, kinematically
(the gas is cold, no signal outruns the flow), by gas that started within v0 t of a face. Gas
at radius r at time t started at r + v0 t; the nearest face is 1 from c, so the solution is
exact for r < 1 - v0 t - h. **t_end = 0.6**: the shock is at r_s = 0.2, the gas that has passed
it started inside 0.8, and the inflow is clean out to ~0.4 - h0 = 0.31 (n = 48): the whole
region compared (r < r_s) is untouched by the box.

Recommended run
---------------
``TimeIntegration: time_end 0.6, dt_max 2.5e-3``; ``Snapshots: delta_time 0.1``;
``Statistics: delta_time 0.01``; ``InitialConditions: periodic 1``; ``SPH: gamma 5/3``.

The artificial viscosity decides this test. With GADGET-2's fixed alpha (``balsara``) the
viscosity acts on every approaching pair, and the cold inflow converges everywhere
(div v = -2 / r) although nothing in it is shocked: its entropy rises by ~4 orders of magnitude
(A = 5e-3 at r = 0.3 against 7e-7 at the start, n = 32), so it arrives at Mach ~5 instead of
~1000, is under-compressed, and the shock runs ahead to conserve mass. Measured at n = 48:
plateau 38.3 (-40 %), shock at 0.23 for 0.20. With ``-P SPH:viscosity_switch:cullen_dehnen``
(:mod:`galsph.sph.viscosity`) alpha relaxes to ~0.4 in the inflow: plateau 68.9 (+7.7 %;
shell mass over volume 65.0), shock 0.192 (-4 %), |dE/E| 1.3e-4 at n = 48, but 46 (-28 %) at
n = 32, so it is not shown to converge. The scene keeps the code's default (GADGET-2's fixed
alpha); the stability report runs both.

dt_max: a cold inflowing particle's Courant step is ~0.15 h / (3 |w|) ~ 0.02 and the
time-step limiter (on by default) only reaches particles within a kernel of the shock's
small-step ones; in 2.5e-3 the gas closes on the shock by (v0 + r_s') 2.5e-3 = 3.3e-3, 0.1 of
the pre-shock h (~0.04 at n = 48: rho = 16 just ahead of the shock), so no particle crosses
the front in one step.

Comparison (:func:`compare`)
----------------------------
At the snapshot closest to t_end, radii from c. Post-shock shell: 3 h_post < r < 0.8 r_s(t), with
h_post = (3 48 m / (4 pi 64 rho0))^{1/3} = h0 / 4 the smoothing length of the ideal plateau
(wall heating reaches ~2-3 h of the centre; the shock is smeared over ~h either side of r_s, so
0.8 r_s = r_s - 3.6 h_post at n = 48). In it: the mean SPH ``Density`` of its particles
(``post_shock_density``) and its mass over its volume (``post_shock_shell_density``, SPH-free),
both against 64 (:func:`galsph.references.noh.noh_post_shock_density`). Shock radius: in radial
bins of width h_post, the outermost bin inside 0.4 whose mean density reaches 40, half-way between
the plateau (64) and the inflow just ahead of the shock (rho0 (1 + v0 t / r_s)^2 = 16), linearly
interpolated; against ``noh_shock_radius``. ``energy_error_max`` = max |Delta E / E(0)| from
``statistics.txt`` (E(0) = the kinetic energy M v0^2 / 2 = 4).
At n = 48, h_post = 0.023 and the shell is 0.07 < r < 0.16; below n ~ 24 it is empty (NaN).

Options (``galsph ic noh``): ``-n/--resolution`` (48), ``--gamma`` (5/3).

Dependencies: :mod:`galsph.scenes.sod` (shared hydro-scene helpers, which read the run with
:mod:`galsph.analysis.profiles`); the reference :mod:`galsph.references.noh` is imported only by
:func:`compare`.
"""

from __future__ import annotations

import importlib

import numpy as np

from galsph.scenes import SceneIC, options_from_args
from galsph.scenes.sod import (centred_cube_lattice, check_gamma, front_position, gas_ic,
                               hydro_parameter_layer, read_run_end, run_end_metrics,
                               smoothing_length_guess)

NAME = "noh"
DESCRIPTION = "Noh implosion: cold uniform gas falling at unit speed onto the centre of a " \
              "periodic cube, hydro only"
PHYSICS = {"gravity": "off", "hydro": "density_entropy", "cosmology": "off"}

GAMMA = 5.0 / 3.0
DENSITY = 1.0
SPEED = 1.0
INTERNAL_ENERGY = 1e-6
BOX_SIZE = 2.0
DEFAULT_RESOLUTION = 48

TIME_END = 0.6
DT_MAX = 2.5e-3
SNAPSHOT_INTERVAL = 0.1
STATISTICS_INTERVAL = 0.01

SHELL_INNER_H = 3.0
"""Inner edge of the post-shock shell, in units of h_post."""
SHELL_OUTER_RS = 0.8
"""Outer edge of the post-shock shell, in units of the exact shock radius."""
CLEAN_RADIUS = 0.4
"""Radius inside which the inflow is unaffected by the box at t_end (1 - v0 t_end)."""

REFERENCE_MODULE = "galsph.references.noh"


def centre() -> np.ndarray:
    """The point the gas falls onto, the middle of the box."""
    return np.full(3, 0.5 * BOX_SIZE)


def recommended_parameters(gamma: float = GAMMA) -> dict:
    """The parameter layer of a Noh run (see the module docstring)."""
    return hydro_parameter_layer(gamma, TIME_END, DT_MAX, SNAPSHOT_INTERVAL, STATISTICS_INTERVAL)


def add_arguments(parser) -> None:
    """Add the Noh options to an argparse parser."""
    parser.add_argument("-n", "--resolution", type=int, default=DEFAULT_RESOLUTION,
                        help=f"particles per box side (default {DEFAULT_RESOLUTION}, even)")
    parser.add_argument("--gamma", type=float, default=GAMMA,
                        help="adiabatic index (default 5/3: post-shock density 64)")


def make_ic(*, resolution: int = DEFAULT_RESOLUTION, gamma: float = GAMMA) -> SceneIC:
    """The converging cold cube (see the module docstring).

    Parameters
    ----------
    resolution : int
        Particles per side, even (48: 110 592 particles).
    gamma : float
        Adiabatic index.
    """
    gamma = check_gamma(NAME, gamma)
    positions, d = centred_cube_lattice(NAME, resolution, BOX_SIZE)
    offset = positions - centre()
    velocities = -SPEED * offset / np.sqrt(np.sum(offset ** 2, axis=1))[:, None]
    mass = DENSITY * d ** 3
    return gas_ic(positions, velocities, mass, d, INTERNAL_ENERGY,
                  smoothing_length_guess(DENSITY, mass), recommended_parameters(gamma),
                  np.full(3, BOX_SIZE))


def make_ic_from_args(args) -> SceneIC:
    """:func:`make_ic` with the options parsed by :func:`add_arguments`."""
    return make_ic(**options_from_args(make_ic, args))


def compare(outdir) -> dict:
    """The metrics of a Noh run in ``outdir`` at t_end against the exact solution.

    Keys: ``post_shock_density`` (mean SPH density in the shell), ``post_shock_shell_density``
    (shell mass / volume), ``post_shock_density_exact``, ``post_shock_density_error``
    (relative, of the SPH mean), ``shell_inner``, ``shell_outer``, ``shell_particles``,
    ``shock_radius``, ``shock_radius_exact``, ``energy_error_max``, ``snapshot_time``,
    ``snapshot``, ``gamma``, ``n_gas``, ``run_time_end``.
    """
    reference = importlib.import_module(REFERENCE_MODULE)
    run = read_run_end(outdir, TIME_END)
    gas, snapshot_time = run.gas, run.snapshot_time
    gamma = gas["gamma"]
    mass = float(gas["Masses"][0])
    plateau = float(reference.noh_post_shock_density(gamma, DENSITY, 3))
    h_post = float(smoothing_length_guess(plateau, mass))
    shock_exact = float(reference.noh_shock_radius(snapshot_time, gamma, SPEED))
    inner, outer = SHELL_INNER_H * h_post, SHELL_OUTER_RS * shock_exact

    radius = np.sqrt(np.sum((gas["Coordinates"] - centre()) ** 2, axis=1))
    shell = (radius >= inner) & (radius < outer)
    count = int(np.count_nonzero(shell))
    if count:
        sph_mean = float(gas["Density"][shell].mean())
        shell_density = float(gas["Masses"][shell].sum()
                              / (4.0 * np.pi / 3.0 * (outer ** 3 - inner ** 3)))
    else:
        sph_mean = shell_density = float("nan")

    # the front: where the binned density falls through the mean of the plateau and the inflow
    ahead = float(np.asarray(reference.noh_solution(np.array([shock_exact * (1 + 1e-6)]),
                                                    snapshot_time, gamma, DENSITY, SPEED,
                                                    dimensions=3)[0])[0])
    edges = np.arange(0.0, CLEAN_RADIUS + 0.5 * h_post, h_post)
    measured_shock = front_position(radius, gas["Density"], 0.5 * (plateau + ahead), edges)
    return {"post_shock_density": sph_mean, "post_shock_shell_density": shell_density,
            "post_shock_density_exact": plateau,
            "post_shock_density_error": sph_mean / plateau - 1.0,
            "shell_inner": inner, "shell_outer": outer, "shell_particles": count,
            "shock_radius": measured_shock, "shock_radius_exact": shock_exact,
            **run_end_metrics(run)}
