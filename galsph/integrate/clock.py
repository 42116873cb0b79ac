"""What a step of the integer timeline means in time: Newtonian or comoving (DESIGN §2.4, §2.5).

Purpose
-------
The :class:`~galsph.integrate.timeline.Timeline` counts integer ticks of a variable tau that it
does not interpret. A clock says what tau is and turns an interval [tau_0, tau_1] into the
factors the leapfrog multiplies by:

=================  ==========================  ==========================================
                   :class:`NewtonianClock`     :class:`ComovingClock`
=================  ==========================  ==========================================
tau                time t                      ln a (a time bin is a Delta ln a)
drift              t_1 - t_0                   int dt / a^2            (x' += p * factor)
gravity kick       t_1 - t_0                   int dt / a              (p += g' * factor)
hydro kick         t_1 - t_0                   int dt / a^(3 (gamma - 1))
time               t_1 - t_0                   t(a_1) - t(a_0)  (cosmic time: entropy, alpha)
=================  ==========================  ==========================================

Comoving runs integrate comoving positions x' and the canonical momentum p = a^2 dx'/dt
(GADGET-2's ``P.Vel``, SWIFT's v'), with the comoving gravitational acceleration
g' = -G sum_j m_j (x'_i - x'_j) / |x'_ij|^3 and the comoving SPH acceleration of Springel &
Hernquist (2002) / GADGET-2 in primed variables; the equations of motion are then
dx'/dt = p / a^2, dp/dt = g' / a + a_hydro' / a^(3 (gamma - 1)) (Springel 2005, §3.3-4; SWIFT
``theory/Cosmology``), hence the three integrals. They come from
:class:`galsph.cosmology.Cosmology`, whose tables are uniform in ln a (GADGET-2 ``driftfac.c``,
SWIFT ``cosmology.c``). For gamma = 5/3 the hydro kick equals the drift.

Every factor of the Newtonian clock is the plain difference tau_1 - tau_0, computed exactly as
the integrator did before clocks existed, so non-comoving runs are bit-identical.

Parameters read: none (the caller builds the clock from ``Cosmology`` and ``SPH: gamma``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from galsph.integrate.criteria import gravity_timestep
from galsph.integrate.kdk import kick


@dataclass(frozen=True)
class KickFactors:
    """The factors of one kick interval per particle (arrays of the same shape).

    ``gravity`` multiplies the gravitational acceleration, ``hydro`` the SPH acceleration,
    ``time`` the rates of scalars (dA/dt) and is the elapsed cosmic time.
    """

    gravity: np.ndarray
    hydro: np.ndarray
    time: np.ndarray


class NewtonianClock:
    """tau is time; every factor is tau_1 - tau_0."""

    comoving = False
    tau = 0.0  # set by the integrator (the comoving clock's criteria need a)

    def time(self, tau):
        """Time at tau (tau itself)."""
        return tau

    def scale_factor(self, tau):
        """1: no expansion."""
        return 1.0

    def tau_of_time(self, time):
        """The timeline variable of a time (the time itself)."""
        return time

    def drift_factor(self, tau_0, tau_1):
        return tau_1 - tau_0

    def kick_factors(self, timeline, ticks_0, ticks_1) -> KickFactors:
        """The factors from ``ticks_0`` to ``ticks_1`` (float arrays) of the current segment:
        the tick difference times the tick (exact for the half-integer ticks of mid-steps)."""
        dt = (np.asarray(ticks_1) - np.asarray(ticks_0)) * timeline.tick
        return KickFactors(dt, dt, dt)

    def kick(self, particles, indices, factors: KickFactors) -> None:
        """Velocities of ``indices`` by the total acceleration times the factor."""
        kick(particles.Velocities, particles.Acceleration, indices, factors.gravity)

    def predicted_velocities(self, particles, factors: KickFactors) -> np.ndarray:
        """Every particle's velocity kicked by ``factors`` (a copy; the state is unchanged)."""
        return particles.Velocities + particles.Acceleration * factors.gravity[:, None]

    def gravity_timestep(self, particles, active, eta) -> np.ndarray:
        """sqrt(2 eta eps / |a|) with the total acceleration (Springel 2005 eq. 34)."""
        return gravity_timestep(particles.Acceleration[active], particles.Softening[active], eta)

    def write_snapshot(self, path, particles, tau, **keywords) -> None:
        """A snapshot at time tau (:func:`galsph.io.snapshot.write_snapshot`)."""
        from galsph.io.snapshot import write_snapshot

        write_snapshot(path, particles, time=float(tau), flag_entropy=0, **keywords)

    def describe(self) -> str:
        return "Newtonian time"


class ComovingClock:
    """tau = ln a; the factors are the comoving integrals of ``cosmology``.

    Parameters
    ----------
    cosmology : galsph.cosmology.Cosmology
        The background (its tables span the run's a_begin .. a_end, and its ``gamma`` is the
        hydro kick's exponent 3 (gamma - 1)).
    """

    comoving = True

    def __init__(self, cosmology):
        self.cosmology = cosmology
        self.tau = cosmology.log_a_begin  # ln a now; the integrator keeps it current

    def time(self, tau):
        """Cosmic time at ln a = tau."""
        return self.cosmology.cosmic_time(np.exp(tau))

    def scale_factor(self, tau):
        return np.exp(tau)

    def tau_of_time(self, time):
        """ln a at cosmic time ``time``."""
        return np.log(self.cosmology.scale_factor(time))

    def drift_factor(self, tau_0, tau_1):
        """int_{a_0}^{a_1} dt / a^2."""
        return self.cosmology.drift_factor(np.exp(tau_0), np.exp(tau_1))

    def kick_factors(self, timeline, ticks_0, ticks_1) -> KickFactors:
        """The integrals from ``ticks_0`` to ``ticks_1`` (float arrays) of the current segment."""
        a_0 = np.exp(timeline.tau_at(ticks_0))
        a_1 = np.exp(timeline.tau_at(ticks_1))
        c = self.cosmology
        return KickFactors(np.atleast_1d(c.gravity_kick_factor(a_0, a_1)),
                           np.atleast_1d(c.hydro_kick_factor(a_0, a_1)),
                           np.atleast_1d(c.cosmic_time(a_1) - c.cosmic_time(a_0)))

    def kick(self, particles, indices, factors: KickFactors) -> None:
        """p of ``indices`` by g' times the gravity factor and, for gas, the SPH acceleration
        times the hydro factor."""
        _kick_comoving(particles.Velocities, particles.GravityAcceleration,
                       _hydro_acceleration(particles), particles.n_gas, indices,
                       factors.gravity, factors.hydro)

    def gravity_timestep(self, particles, active, eta) -> np.ndarray:
        """GADGET-2's criterion in physical variables, as a step in ln a: dt = sqrt(2 eta
        a eps' / |a_phys|), a_phys = g' / a^2 + a'_hydro / a^(3 gamma - 2) (Springel 2005 eq.
        34 and §4; GADGET-2 ``timestep.c``), times H(a)."""
        a = float(np.exp(self.tau))
        c = self.cosmology
        acceleration = particles.GravityAcceleration[active] / a ** 2
        gas = active < particles.n_gas
        if np.any(gas):
            acceleration[gas] += (particles.HydroAcceleration[active[gas]]
                                  / a ** (3.0 * c.gamma - 2.0))
        dt = gravity_timestep(acceleration, a * particles.Softening[active], eta)
        return dt * float(c.hubble(a))

    def predicted_velocities(self, particles, factors: KickFactors) -> np.ndarray:
        """Every particle's p kicked by ``factors`` (a copy)."""
        p = particles.Velocities + particles.GravityAcceleration * factors.gravity[:, None]
        n_gas = particles.n_gas
        p[:n_gas] += _hydro_acceleration(particles) * factors.hydro[:n_gas, None]
        return p

    def write_snapshot(self, path, particles, tau, *, units, parameters, physics, box_size,
                       extra_header=None) -> None:
        """A snapshot at ln a = tau as GADGET-4 writes a comoving run's
        (:func:`galsph.io.comoving_snapshot.write_comoving_snapshot`: lengths and masses in
        units / h, velocities sqrt(a) dx/dt, Time = a, Redshift, Omega0, OmegaLambda,
        OmegaBaryon, HubbleParam), with ``InitialConditions: cleanup_h_factors 1,
        cleanup_velocity_factors 1`` in its ``/Parameters``."""
        from galsph.io.comoving_snapshot import write_comoving_snapshot

        c = self.cosmology
        # the snapshot states its own convention, so that a run started from it reads it right
        parameters = {**parameters, "InitialConditions": {
            **parameters["InitialConditions"], "cleanup_h_factors": 1,
            "cleanup_velocity_factors": 1}}
        write_comoving_snapshot(path, particles, a=float(np.exp(tau)), cosmology=c,
                                box_size=box_size, units=units, parameters=parameters,
                                physics=physics, gamma=c.gamma, extra_header=extra_header)

    def describe(self) -> str:
        return f"comoving, time line in ln a; {self.cosmology.describe()}"


def _hydro_acceleration(particles) -> np.ndarray:
    """The SPH acceleration of the gas ((0, 3) without gas: the field is not allocated)."""
    return particles.HydroAcceleration if particles.n_gas else np.zeros((0, 3))


@numba.njit(parallel=True, cache=True)
def _kick_comoving(momenta, gravity, hydro, n_gas, active, gravity_factor, hydro_factor):
    """p_i += g'_i K_grav,i (+ a'_hydro,i K_hydro,i for gas) for the active particles."""
    for n in numba.prange(active.shape[0]):
        i = active[n]
        for k in range(3):
            momenta[i, k] += gravity[i, k] * gravity_factor[n]
        if i < n_gas:
            for k in range(3):
                momenta[i, k] += hydro[i, k] * hydro_factor[n]


def build_clock(physics: dict, parameters: dict, units):
    """The run's clock and its timeline's begin and end (in tau).

    Newtonian: ``TimeIntegration: time_begin, time_end``. Comoving (``Physics: cosmology``
    comoving): ln of ``Cosmology: a_begin, a_end``, as SWIFT takes a cosmological run's span
    from its ``Cosmology`` section.
    """
    if physics.get("cosmology", "off") != "comoving":
        integration = parameters["TimeIntegration"]
        return (NewtonianClock(), float(integration["time_begin"]),
                float(integration["time_end"]))
    from galsph.cosmology import Cosmology

    cosmology = Cosmology.from_parameters(parameters, units)
    return ComovingClock(cosmology), cosmology.log_a_begin, cosmology.log_a_end
