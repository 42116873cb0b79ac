"""The Evrard (1988) collapse by a 1D spherical Lagrangian hydrodynamics solver: the reference.

Purpose
-------
An independent, converged solution of the adiabatic collapse of a self-gravitating gas sphere,
against which galsph's SPH runs are compared (energies against time, and radial profiles). The
problem, in units G = M = R = 1: density rho(r) = M / (2 pi R^2 r) for r < R (so that
M(<r) = M r^2 / R^2), uniform specific internal energy u0 = 0.05 G M / R, at rest, ideal gas with
gamma = 5/3. Initially E_potential = -2/3, E_thermal = 0.05, E_kin = 0.

Method
------
*Staggered Lagrangian grid.* N shells j = 0..N-1 of fixed mass ``dm[j]`` lie between boundaries
(nodes) i = 0..N with radius ``r[i]`` and velocity ``v[i]``; shells carry density (from the
node radii: rho_j = dm_j / (4 pi / 3 (r_{j+1}^3 - r_j^3))), specific internal energy u_j and
pressure P_j = (gamma - 1) rho_j u_j. Node i carries the momentum of half of each neighbouring
shell, ``node_mass[i] = (dm[i-1] + dm[i]) / 2`` (the surface node: ``dm[N-1] / 2``) (Richtmyer &
Morton 1967, ch. 12; Bowers & Wilson 1991, ch. 4).

*Boundaries.* A reflecting centre: r_0 = 0 and v_0 = 0 for ever; the innermost shell is a full
sphere. A free surface: the pressure outside the last shell is zero.

*Resolution.* The shipped reference uses 6400 shells; halving it changes the E_thermal maximum
by 1.3e-3 (its time by 2e-5) and the t = 0.8 density by 5e-4 dex (mean over 0.05 < r < 0.8);
the scheme converges at first order through the shocks (``scripts/make_evrard_reference.py``).

*Mass grid* (``spacing``). ``"radius"`` (the default): the initial boundaries are equally spaced
in radius, r_i = i / N, so dm_j = (2 j + 1) / N^2: the innermost shell holds 1/N^2 of the mass,
which resolves the rho ~ 1/r centre and the bounce far better than equal masses do, at the same
cost per shell. ``"mass"``: equal-mass shells, r_i = sqrt(i / N).

*Gravity.* Exact enclosed-mass (monopole) gravity at each boundary, g_i = -G M_i / r_i^2 with
M_i = sum_{j < i} dm_j the mass strictly inside boundary i; in a spherical Lagrangian flow
without shell crossing M_i is constant. The shells' own mass is handled by the node masses:
the node mass straddles boundary i (half of the shell inside it, half of the shell outside), and
feels only the mass inside r_i. That force is exactly minus the gradient, with respect to the node
radii, of the discrete potential energy

    E_potential = -sum_{i=1..N} G M_i node_mass_i / r_i,

the trapezoidal (node) quadrature of -int G M(r) dm / r. So gravity is conservative in the
discrete system, and this E_potential is the one conserved together with the kinetic and thermal
energies. For the initial "radius" grid it equals -2/3 + 1/(6 N^2) exactly (-2/3 as N grows).

*Artificial viscosity.* A von Neumann & Richtmyer (1950) shell viscosity with a quadratic and a
linear (Landshoff) term, only in compression (dv_j = v_{j+1} - v_j < 0):
q_j = rho_j (c_quadratic dv_j^2 + c_linear c_s,j |dv_j|); it is added to the pressure everywhere
the pressure acts, so the shock heating it produces is exactly the kinetic energy it removes.

*Time integration.* The predictor-corrector of Caramana, Burton, Shashkov & Whalen (1998, J.
Comput. Phys. 146, 227) with their compatible energy discretisation. Predictor: the forces at t^n
give r, u at t^{n+1/2} (half a step with v^n) and v^{n+1/2}; corrector: with the pressures,
viscosities and node areas A_i = 4 pi r_i^2 of t^{n+1/2},

    v_i^{n+1}  = v_i^n + dt a_i^{n+1/2},
    vbar_i     = (v_i^n + v_i^{n+1}) / 2,
    u_j^{n+1}  = u_j^n - dt (P_j + q_j)^{n+1/2} (A_{j+1} vbar_{j+1} - A_j vbar_j) / dm_j,
    r_i^{n+1}  = r_i^n + dt vbar_i.

The work of each shell's pressure on its two nodes is, term by term, the kinetic energy those
nodes gain, so kinetic plus thermal energy is conserved to round-off by the pressure and viscous
forces; the only energy error left is the second-order one of the gravitational work
(midpoint rule): measured max |dE/E0| to t = 3 of 7.5e-7 at 200 shells, 9e-10 at 6400.

*Time step.* dt = min over shells of ``courant`` times: dr_j / (c_s,j + c_linear c_s,j +
2 c_quadratic |dv_j|) (sound and viscous signal speed; Courant, Friedrichs & Lewy), and
sqrt(dr_j / |a_{j+1} - a_j|) (no shell is squeezed by relative acceleration within a step); and
over nodes, ``courant`` * sqrt(r_i / |a_i|) (free-fall accuracy). Steps are shortened to land
exactly on the output times.

References
----------
Evrard A. E. (1988), MNRAS 235, 911 (the problem). von Neumann J. & Richtmyer R. D. (1950), J.
Appl. Phys. 21, 232 (artificial viscosity). Richtmyer R. D. & Morton K. W. (1967), Difference
Methods for Initial-Value Problems, 2nd ed., ch. 12 (Lagrangian staggered scheme). Bowers R. L. &
Wilson J. R. (1991), Numerical Modeling in Applied Physics and Astrophysics, ch. 4 (spherical
Lagrangian hydrodynamics with gravity). Caramana E. J., Burton D. E., Shashkov M. J. & Whalen P. P.
(1998), J. Comput. Phys. 146, 227 (compatible energy discretisation, predictor-corrector).

Parameters (keywords of :func:`solve_evrard`; units G = M = R = 1)
-------------------------------------------------------------------
``n_shells`` (2000), ``t_end`` (3.0), ``profile_times`` ((0.8,)), ``energy_interval`` (0.01),
``gamma`` (5/3), ``u0`` (0.05 G M / R), ``spacing`` ("radius"), ``courant`` (0.25),
``viscosity_quadratic`` (2.0), ``viscosity_linear`` (0.25), ``max_steps`` (5e7). Dependencies:
numpy, numba. Nothing else in galsph is used.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numba import njit

G_NEWTON = 1.0  # units G = M = R = 1 throughout
SPACINGS = ("radius", "mass")
ENERGY_COLUMNS = ("time", "E_kin", "E_thermal", "E_potential", "E_total")
PROFILE_COLUMNS = ("r", "rho", "v_r", "P", "A", "mass")
ENERGY_FILE = "evrard1d_energy.txt"
PROFILE_FILE_PATTERN = "evrard1d_profiles_t{time:.2f}.txt"
REGENERATE_COMMAND = "python scripts/make_evrard_reference.py"
DEFAULT_DIRECTORY = Path(__file__).resolve().parents[2] / "tests" / "data"

# Status codes returned by the advance kernel (0: reached t_stop).
_STATUS_MESSAGES = {
    1: "a specific internal energy became non-positive",
    2: "two shell boundaries crossed (a shell's thickness became non-positive)",
    3: "max_steps was exceeded",
    4: "the time step became non-finite or non-positive",
}


# --------------------------------------------------------------------------------------------
# numba kernels over plain arrays
# --------------------------------------------------------------------------------------------

@njit(cache=True)
def _shell_pressures(r, v, u, dm, gamma, c_quadratic, c_linear, total_pressure):
    """Fill ``total_pressure[j] = P_j + q_j``: ideal-gas pressure plus artificial viscosity.

    P_j = (gamma - 1) rho_j u_j with rho_j = dm_j / shell volume; q_j is the von Neumann &
    Richtmyer (1950) quadratic term plus a linear term, in compression only (see module notes).
    """
    n = dm.shape[0]
    four_pi_3 = 4.0 * math.pi / 3.0
    for j in range(n):
        volume = four_pi_3 * (r[j + 1] ** 3 - r[j] ** 3)
        rho = dm[j] / volume
        p = (gamma - 1.0) * rho * u[j]
        dv = v[j + 1] - v[j]
        q = 0.0
        if dv < 0.0:
            sound_speed = math.sqrt(gamma * (gamma - 1.0) * max(u[j], 0.0))
            q = rho * (c_quadratic * dv * dv - c_linear * sound_speed * dv)
        total_pressure[j] = p + q


@njit(cache=True)
def _node_accelerations(r, total_pressure, node_mass, enclosed_mass, G, acc):
    """Fill ``acc[i]``: pressure-gradient plus enclosed-mass gravity at boundary i.

    a_i = 4 pi r_i^2 ((P+q)_{i-1} - (P+q)_i) / node_mass_i - G M_i / r_i^2, with zero pressure
    outside the surface; the centre (i = 0) is fixed.
    """
    n = total_pressure.shape[0]
    acc[0] = 0.0
    for i in range(1, n + 1):
        outer = total_pressure[i] if i < n else 0.0
        area = 4.0 * math.pi * r[i] * r[i]
        acc[i] = (area * (total_pressure[i - 1] - outer) / node_mass[i]
                  - G * enclosed_mass[i] / (r[i] * r[i]))


@njit(cache=True)
def _time_step(r, v, u, acc, gamma, c_quadratic, c_linear, courant):
    """Courant (sound + viscous signal), relative-acceleration and free-fall time-step limit."""
    n = u.shape[0]
    dt = np.inf
    for j in range(n):
        dr = r[j + 1] - r[j]
        sound_speed = math.sqrt(gamma * (gamma - 1.0) * max(u[j], 0.0))
        dv = v[j + 1] - v[j]
        signal = sound_speed
        if dv < 0.0:
            signal += c_linear * sound_speed - 2.0 * c_quadratic * dv
        if signal > 0.0:
            dt = min(dt, courant * dr / signal)
        relative_acc = abs(acc[j + 1] - acc[j])
        if relative_acc > 0.0:
            dt = min(dt, courant * math.sqrt(dr / relative_acc))
        if abs(acc[j + 1]) > 0.0:
            dt = min(dt, courant * math.sqrt(r[j + 1] / abs(acc[j + 1])))
    return dt


@njit(cache=True)
def _advance(r, v, u, dm, node_mass, enclosed_mass, t, t_stop, gamma, G, courant,
             c_quadratic, c_linear, max_steps):
    """Advance the state (r, v, u, in place) from ``t`` to exactly ``t_stop``.

    One step is the compatible predictor-corrector of Caramana et al. (1998) (module notes).
    Returns ``(t, steps, status)``; status 0 means ``t_stop`` was reached, other values are
    keys of ``_STATUS_MESSAGES`` (the state is then that of the failed step).
    """
    n = dm.shape[0]
    total_pressure = np.empty(n)
    acc = np.empty(n + 1)
    r_half = np.empty(n + 1)
    v_half = np.empty(n + 1)
    u_half = np.empty(n)
    v_new = np.empty(n + 1)
    four_pi = 4.0 * math.pi
    steps = 0
    while t < t_stop:
        if steps >= max_steps:
            return t, steps, 3
        _shell_pressures(r, v, u, dm, gamma, c_quadratic, c_linear, total_pressure)
        _node_accelerations(r, total_pressure, node_mass, enclosed_mass, G, acc)
        dt = _time_step(r, v, u, acc, gamma, c_quadratic, c_linear, courant)
        if not (dt > 0.0 and dt < np.inf):
            return t, steps, 4
        remaining = t_stop - t
        last = False
        if dt >= remaining:
            dt = remaining
            last = True
        elif 2.0 * dt > remaining:
            dt = 0.5 * remaining  # two equal steps rather than a sliver at the end

        # predictor: half a step with the forces and velocities of t^n
        for i in range(n + 1):
            v_half[i] = v[i] + 0.5 * dt * acc[i]
            r_half[i] = r[i] + 0.5 * dt * v[i]
        for j in range(n):
            work = total_pressure[j] * four_pi * (r[j + 1] ** 2 * v[j + 1] - r[j] ** 2 * v[j])
            u_half[j] = u[j] - 0.5 * dt * work / dm[j]
            if u_half[j] <= 0.0:
                return t, steps, 1
        for j in range(n):
            if r_half[j + 1] <= r_half[j]:
                return t, steps, 2

        # corrector: forces of t^{n+1/2}, compatible energy update with vbar
        _shell_pressures(r_half, v_half, u_half, dm, gamma, c_quadratic, c_linear,
                         total_pressure)
        _node_accelerations(r_half, total_pressure, node_mass, enclosed_mass, G, acc)
        v_new[0] = 0.0
        for i in range(1, n + 1):
            v_new[i] = v[i] + dt * acc[i]
        for j in range(n):
            vbar_inner = 0.5 * (v[j] + v_new[j])
            vbar_outer = 0.5 * (v[j + 1] + v_new[j + 1])
            work = total_pressure[j] * four_pi * (r_half[j + 1] ** 2 * vbar_outer
                                                  - r_half[j] ** 2 * vbar_inner)
            u[j] -= dt * work / dm[j]
        for i in range(n + 1):
            r[i] += dt * 0.5 * (v[i] + v_new[i])
            v[i] = v_new[i]
        for j in range(n):
            if u[j] <= 0.0:
                return t, steps, 1
            if r[j + 1] <= r[j]:
                return t, steps, 2
        t = t_stop if last else t + dt
        steps += 1
    return t, steps, 0


# --------------------------------------------------------------------------------------------
# Python layer
# --------------------------------------------------------------------------------------------

@dataclass
class EvrardSolution:
    """The result of :func:`solve_evrard`.

    Attributes
    ----------
    energy : dict of str to ndarray
        ``time``, ``E_kin``, ``E_thermal``, ``E_potential``, ``E_total`` at every
        ``energy_interval`` from 0 to ``t_end`` (``t_end`` included).
    profiles : dict of float to dict of str to ndarray
        For each requested time, ``r``, ``rho``, ``v_r``, ``P``, ``A`` (entropy P / rho^gamma) and
        ``mass`` (enclosed mass), at shell centres (radius enclosing half the shell's volume,
        enclosed mass at half the shell's mass, v_r the mean of the two boundary velocities).
    settings : dict
        The solver settings used (every keyword of :func:`solve_evrard`).
    n_steps : int
        Number of time steps taken.
    wall_seconds : float
        Wall-clock time of the solve (numba compilation or cache load included).
    final_state : dict of str to ndarray
        The grid at ``t_end``: ``r`` and ``v`` (the N + 1 boundaries), ``u`` and ``shell_mass``
        (the N shells).
    """

    energy: dict
    profiles: dict
    settings: dict
    n_steps: int = 0
    wall_seconds: float = 0.0
    final_state: dict = field(default_factory=dict)


def _initial_grid(n_shells, spacing):
    """Boundary radii, shell masses for the Evrard sphere (M(<r) = r^2), by ``spacing``."""
    index = np.arange(n_shells + 1, dtype=np.float64)
    if spacing == "radius":
        radius = index / n_shells
        enclosed = radius ** 2
    else:  # "mass"
        enclosed = index / n_shells
        radius = np.sqrt(enclosed)
    radius[-1] = 1.0
    enclosed[-1] = 1.0
    dm = np.diff(enclosed)
    return radius, dm


def _node_masses(dm):
    """Half of each neighbouring shell's mass on each boundary (the centre node included)."""
    node_mass = np.empty(dm.shape[0] + 1)
    node_mass[0] = 0.5 * dm[0]
    node_mass[1:-1] = 0.5 * (dm[:-1] + dm[1:])
    node_mass[-1] = 0.5 * dm[-1]
    return node_mass


def _energies(r, v, u, dm, node_mass, enclosed_mass, G):
    """E_kin (nodes), E_thermal (shells), E_potential (the discrete potential of the forces)."""
    e_kin = 0.5 * float(np.sum(node_mass[1:] * v[1:] ** 2))
    e_thermal = float(np.sum(dm * u))
    e_potential = -G * float(np.sum(enclosed_mass[1:] * node_mass[1:] / r[1:]))
    return e_kin, e_thermal, e_potential


def _profile(r, v, u, dm, enclosed_mass, gamma):
    """Shell-centred profile arrays (see :class:`EvrardSolution`)."""
    volume = 4.0 * np.pi / 3.0 * (r[1:] ** 3 - r[:-1] ** 3)
    rho = dm / volume
    pressure = (gamma - 1.0) * rho * u
    return {
        "r": np.cbrt(0.5 * (r[1:] ** 3 + r[:-1] ** 3)),
        "rho": rho,
        "v_r": 0.5 * (v[1:] + v[:-1]),
        "P": pressure,
        "A": pressure / rho ** gamma,
        "mass": enclosed_mass[:-1] + 0.5 * dm,
    }


def _output_times(t_end, energy_interval):
    n_intervals = int(math.floor(t_end / energy_interval + 1e-9))
    times = energy_interval * np.arange(n_intervals + 1)
    if t_end - times[-1] > 1e-9 * max(1.0, t_end):
        times = np.append(times, t_end)
    return times


def solve_evrard(n_shells=2000, t_end=3.0, profile_times=(0.8,), energy_interval=0.01,
                 gamma=5.0 / 3.0, u0=0.05, *, spacing="radius", courant=0.25,
                 viscosity_quadratic=2.0, viscosity_linear=0.25, max_steps=50_000_000):
    """Solve the Evrard collapse with the 1D spherical Lagrangian scheme of this module.

    Parameters
    ----------
    n_shells : int
        Number of Lagrangian shells (>= 10).
    t_end : float
        End time in units of sqrt(R^3 / (G M)).
    profile_times : sequence of float
        Times (0 <= t <= t_end) at which radial profiles are recorded.
    energy_interval : float
        Interval of the energy samples (0 and t_end always included).
    gamma : float
        Adiabatic index (> 1).
    u0 : float
        Initial specific internal energy in units of G M / R (> 0).
    spacing : {"radius", "mass"}
        Initial mass grid: boundaries equally spaced in radius (better resolved at the centre) or
        equal-mass shells.
    courant : float
        Safety factor of every time-step criterion (0 < courant <= 0.5).
    viscosity_quadratic, viscosity_linear : float
        Coefficients of the quadratic and linear artificial viscosity (>= 0).
    max_steps : int
        Failure threshold on the number of steps.

    Returns
    -------
    EvrardSolution

    Raises
    ------
    ValueError
        For a bad parameter (named in the message), or if the integration fails (non-positive
        internal energy, crossed shells, too many steps).
    """
    n_shells = int(n_shells)
    if n_shells < 10:
        raise ValueError(f"n_shells must be >= 10, got {n_shells}")
    if spacing not in SPACINGS:
        raise ValueError(f"spacing must be one of {SPACINGS}, got {spacing!r}")
    for name, value in (("t_end", t_end), ("energy_interval", energy_interval), ("u0", u0),
                        ("courant", courant)):
        if not (np.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    if not gamma > 1.0:
        raise ValueError(f"gamma must be > 1, got {gamma!r}")
    if courant > 0.5:
        raise ValueError(f"courant must be <= 0.5, got {courant!r}")
    if viscosity_quadratic < 0 or viscosity_linear < 0:
        raise ValueError("viscosity_quadratic and viscosity_linear must be >= 0, got "
                         f"{viscosity_quadratic!r}, {viscosity_linear!r}")
    profile_times = tuple(float(tp) for tp in profile_times)
    for tp in profile_times:
        if not 0.0 <= tp <= t_end:
            raise ValueError(f"profile_times: {tp!r} is outside [0, t_end={t_end!r}]")
    settings = dict(n_shells=n_shells, t_end=float(t_end), profile_times=profile_times,
                    energy_interval=float(energy_interval), gamma=float(gamma), u0=float(u0),
                    spacing=spacing, courant=float(courant),
                    viscosity_quadratic=float(viscosity_quadratic),
                    viscosity_linear=float(viscosity_linear), max_steps=int(max_steps))

    start = _time.perf_counter()
    r, dm = _initial_grid(n_shells, spacing)
    v = np.zeros(n_shells + 1)
    u = np.full(n_shells, float(u0))
    node_mass = _node_masses(dm)
    enclosed_mass = np.concatenate(([0.0], np.cumsum(dm)))

    energy_times = _output_times(float(t_end), float(energy_interval))
    event_times = np.union1d(energy_times, np.asarray(profile_times, dtype=np.float64))
    records = {name: [] for name in ENERGY_COLUMNS}
    profiles = {}
    t = 0.0
    total_steps = 0
    for t_event in event_times:
        if t_event > t:
            t, steps, status = _advance(r, v, u, dm, node_mass, enclosed_mass, t,
                                        float(t_event), float(gamma), G_NEWTON,
                                        float(courant), float(viscosity_quadratic),
                                        float(viscosity_linear), int(max_steps) - total_steps)
            total_steps += steps
            if status != 0:
                raise ValueError(f"Evrard solve failed at t = {t:.6g} after {total_steps} "
                                 f"steps: {_STATUS_MESSAGES[status]}")
        if np.any(np.isclose(t_event, energy_times, rtol=0.0, atol=1e-12)):
            e_kin, e_thermal, e_potential = _energies(r, v, u, dm, node_mass, enclosed_mass,
                                                      G_NEWTON)
            for name, value in zip(ENERGY_COLUMNS, (t_event, e_kin, e_thermal, e_potential,
                                                    e_kin + e_thermal + e_potential)):
                records[name].append(value)
        for tp in profile_times:
            if abs(tp - t_event) <= 1e-12:
                profiles[tp] = _profile(r, v, u, dm, enclosed_mass, gamma)
    energy = {name: np.asarray(values) for name, values in records.items()}
    return EvrardSolution(energy=energy, profiles=profiles, settings=settings,
                          n_steps=total_steps, wall_seconds=_time.perf_counter() - start,
                          final_state={"r": r, "v": v, "u": u, "shell_mass": dm})


# --------------------------------------------------------------------------------------------
# reference files
# --------------------------------------------------------------------------------------------

def log_density_difference(profile, reference_profile, r_range=(0.05, 0.8)):
    """Mean |log10(rho / rho_ref)| over the shells of ``profile`` with r inside ``r_range``.

    ``rho_ref`` is ``reference_profile``'s density interpolated linearly in (log r, log rho) to
    the radii of ``profile``. This is the profile metric of the comparisons (N against 2N
    shells here; SPH against this reference elsewhere).

    Parameters
    ----------
    profile, reference_profile : dict of str to ndarray
        At least ``r`` and ``rho``; ``reference_profile["r"]`` increasing.
    r_range : (float, float)
        Radii compared, ``r_min < r < r_max``.

    Returns
    -------
    float
    """
    r = np.asarray(profile["r"], dtype=np.float64)
    rho = np.asarray(profile["rho"], dtype=np.float64)
    inside = (r > r_range[0]) & (r < r_range[1])
    if not inside.any():
        raise ValueError(f"profile has no radius inside r_range={r_range!r}")
    log_rho_ref = np.interp(np.log(r[inside]), np.log(reference_profile["r"]),
                            np.log10(reference_profile["rho"]))
    return float(np.mean(np.abs(np.log10(rho[inside]) - log_rho_ref)))


def energy_maxima(energy):
    """Time and value of the maxima of E_kin and E_thermal, refined by a parabola.

    Parameters
    ----------
    energy : dict of str to ndarray
        At least ``time``, ``E_kin``, ``E_thermal`` (as from :func:`solve_evrard` or
        :func:`load_reference`, or an SPH run's energy history).

    Returns
    -------
    dict
        ``{"E_kin": {"time": t, "value": e}, "E_thermal": {"time": t, "value": e}}``: the
        vertex of the parabola through the largest sample and its two neighbours (the sample
        itself if it is the first or last).
    """
    time = np.asarray(energy["time"], dtype=np.float64)
    maxima = {}
    for name in ("E_kin", "E_thermal"):
        values = np.asarray(energy[name], dtype=np.float64)
        k = int(np.argmax(values))
        t_max, e_max = float(time[k]), float(values[k])
        if 0 < k < values.shape[0] - 1:
            a, b, c = np.polyfit(time[k - 1:k + 2] - time[k], values[k - 1:k + 2], 2)
            if a < 0:
                offset = -b / (2.0 * a)
                t_max = float(time[k] + offset)
                e_max = float(c - b * b / (4.0 * a))
        maxima[name] = {"time": t_max, "value": e_max}
    return maxima
