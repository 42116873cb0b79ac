"""Strong shock tube (Toro's test 3, pressure ratio 1e5) in a 3D periodic tube, hydro only.

The hard sibling of :mod:`galsph.scenes.sod` (DESIGN §4): equal densities, a pressure jump of
1e5. Toro (2009), §4.3.3, test 3: (rho, v, P) = (1, 0, 1000) on the left, (1, 0, 0.01) on the
right, gamma = 1.4, compared at t = 0.012. The exact solution (gamma 1.4) is a rarefaction
whose head runs left at c_L = 37.4 (0.45 by t_end), a contact at u* = 19.6 and a shock at
23.5 (0.28 by t_end) behind which the gas is compressed to rho = 5.99 in a shell only 0.047
wide: 1.3 smoothing lengths at the default resolution, which is what makes this test hard for
SPH (the shell's peak is smeared; the shock position and the plateaus of v and P are the robust
measures).

References
----------
Toro (2009), *Riemann Solvers and Numerical Methods for Fluid Dynamics*, §4.3.3 (test 3) and
Table 4.3 (its star state: p* = 460.894, u* = 19.5975); Saitoh & Makino (2013), ApJ 768, 44,
§4.2 (SPH and strong shocks); Springel (2010), ARA&A 48, 391, §3 (why SPH needs viscosity and
a time-step limiter there).

Layout, placement and comparison: exactly those of :mod:`galsph.scenes.sod` (the mirrored
periodic tube [0, 2) x w x w, left state in 0.5 <= x < 1.5, interfaces at 0.5 and 1.5, folded
onto [1, 2] for the comparison); equal densities mean one lattice of spacing d = 1 / n on both
sides (k = 1), so ``-n`` must be even, and the width is 20 d (5.5 C4 support radii).
The mirror planes x = 1 and x = 2 are not reached before t_end (0.45 and 0.28 < 0.5).

Gas state: u = P / ((gamma - 1) rho) (2500 and 0.025), at rest; ``--gamma`` 1.4 (default,
Toro's) or any other (5/3: the exact solution changes, the comparison follows it).

Recommended run
---------------
``TimeIntegration: time_end 0.012, dt_max 1.5e-4``; ``Snapshots: delta_time 0.003``;
``Statistics: delta_time 0.0006``; ``InitialConditions: periodic 1``; ``SPH: gamma, kernel
wendland_c4`` (the tubes' kernel; :mod:`galsph.scenes.sod` says why). Measured at n = 64: with
C4 the rarefied plateau is rho 0.578 and P 464 (exact 0.575, 461), L1 rho 0.125, the shock
(density front) +1.2 % of its travel, |dE/E| 6e-5; the cubic spline's plateau is 0.62 and 515
(+8 %, +12 %), L1 rho 0.198, shock +4.1 %. At n = 32 with C4: L1 rho 0.247, shock +5.5 %.
Why dt_max = 1.5e-4 (= 0.0006 / 4, used exactly by the power-of-two timeline): a cold particle
ahead of the shock would choose ~0.15 h / c_R = 0.06; the time-step limiter wakes it when its
neighbours' steps shrink, but the shock (speed 23.5) crosses a kernel in ~2.4e-3, so dt_max
keeps every particle's step below 0.1 h / 23.5 and none sleeps through the front.

Checks (``scripts/stability_report.py``): no NaN to t_end, the shock (density front) within
3 % of its travel (0.282), |dE/E| <= 1e-3, L1 rho below the smearing estimate of
:func:`galsph.scenes.sod.smearing_l1_bounds` (0.245 at n = 64). The v_x and P errors are
reported, not judged: the shocked shell is 0.047 wide, less than one C4 kernel (h = 0.057 at
n = 64), so its v and P never reach their plateau values at this resolution.

Options (``galsph ic strong_shock``): ``-n/--resolution`` (64: 51 200 particles),
``--gamma`` (1.4).

Dependencies: :mod:`galsph.scenes.sod` (the tube and its comparison); the reference
:mod:`galsph.references.riemann` is imported only by :func:`compare`.
"""

from __future__ import annotations

from galsph.scenes import SceneIC, options_from_args
from galsph.scenes.sod import TUBE_KERNEL, compare_tube, hydro_parameter_layer, tube_ic

NAME = "strong_shock"
DESCRIPTION = "strong shock tube, Toro test 3 (rho 1 : 1, P 1000 : 0.01), 3D periodic, hydro only"
PHYSICS = {"gravity": "off", "hydro": "density_entropy", "cosmology": "off"}

LEFT = (1.0, 0.0, 1000.0)
"""Left state (rho, v_x, P), filling 0.5 <= x < 1.5."""
RIGHT = (1.0, 0.0, 0.01)
"""Right state (rho, v_x, P), filling x < 0.5 and x >= 1.5."""
GAMMA = 1.4
DEFAULT_RESOLUTION = 64

TIME_END = 0.012
DT_MAX = 1.5e-4
SNAPSHOT_INTERVAL = 0.003
STATISTICS_INTERVAL = 0.0006


def recommended_parameters(gamma: float = GAMMA) -> dict:
    """The parameter layer of a strong-shock run (see the module docstring)."""
    return hydro_parameter_layer(gamma, TIME_END, DT_MAX, SNAPSHOT_INTERVAL, STATISTICS_INTERVAL,
                                 kernel=TUBE_KERNEL)


def add_arguments(parser) -> None:
    """Add the strong-shock options to an argparse parser."""
    parser.add_argument("-n", "--resolution", type=int, default=DEFAULT_RESOLUTION,
                        help=f"particles per unit length (default {DEFAULT_RESOLUTION}; even)")
    parser.add_argument("--gamma", type=float, default=GAMMA,
                        help="adiabatic index (default 1.4, Toro's)")


def make_ic(*, resolution: int = DEFAULT_RESOLUTION, gamma: float = GAMMA) -> SceneIC:
    """The strong-shock tube (layout of :mod:`galsph.scenes.sod`).

    Parameters
    ----------
    resolution : int
        Particles per unit length on both sides, even. 64: 51 200 particles.
    gamma : float
        Adiabatic index.
    """
    return tube_ic(NAME, LEFT, RIGHT, gamma, resolution, recommended_parameters(gamma))


def make_ic_from_args(args) -> SceneIC:
    """:func:`make_ic` with the options parsed by :func:`add_arguments`."""
    return make_ic(**options_from_args(make_ic, args))


def compare(outdir) -> dict:
    """The metrics of a run in ``outdir`` at t = 0.012 against the exact Riemann solution.

    The keys of :func:`galsph.scenes.sod.compare`.
    """
    return compare_tube(NAME, outdir, LEFT, RIGHT, TIME_END)
