"""The internal unit system (DESIGN §2.1) and the physical constants galsph uses.

Internal units are three cgs numbers (length, mass, velocity) plus the gravitational constant G
expressed in them. The default is GADGET's: 1 kpc, 1e10 Msun, 1 km/s (time unit ~0.978 Gyr,
G ~ 43009). Idealised scenes use ``UnitLength_in_cgs = UnitMass_in_cgs = UnitVelocity_in_cgs = 1``
with ``PhysicalConstants: G: 1`` (SWIFT convention), stored in their IC's ``/Parameters``.

The gas temperature, ``T = (gamma - 1) mu m_p u / k_B`` (:func:`gas_temperature`), and its mean
molecular weight (:data:`MEAN_MOLECULAR_WEIGHT`, fully ionised primordial gas) are defined here
once for the scenes and the analysis.

Conversions are built with astropy.units/constants, never with hand-typed constants.

Parameters read: ``InternalUnitSystem: UnitLength_in_cgs, UnitMass_in_cgs, UnitVelocity_in_cgs``
and ``PhysicalConstants: G`` (see :mod:`galsph.config`).
"""

from __future__ import annotations

from dataclasses import dataclass

import astropy.constants as const
import astropy.units as u
import numpy as np

KPC_IN_CM = float(u.kpc.to(u.cm))
MSUN_IN_G = float(u.Msun.to(u.g))
MPC_IN_CM = float(u.Mpc.to(u.cm))
KM_S_IN_CM_S = float((u.km / u.s).to(u.cm / u.s))
GYR_IN_S = float(u.Gyr.to(u.s))
GRAVITATIONAL_CONSTANT_CGS = float(const.G.cgs.value)
PROTON_MASS_G = float(const.m_p.cgs.value)
BOLTZMANN_ERG_K = float(const.k_B.cgs.value)
#: mu of fully ionised primordial gas (X = 0.76, Y = 0.24).
MEAN_MOLECULAR_WEIGHT = 0.59


def gas_temperature(specific_energy_cgs, gamma, mu=MEAN_MOLECULAR_WEIGHT):
    """Temperature ``T = (gamma - 1) mu m_p u / k_B`` in K of gas with specific energy u.

    Parameters
    ----------
    specific_energy_cgs : array_like of float
        Specific internal energy u in erg/g.
    gamma : float
        Adiabatic index.
    mu : float, optional
        Mean molecular weight (default :data:`MEAN_MOLECULAR_WEIGHT`).

    Returns
    -------
    ndarray
    """
    return (gamma - 1.0) * mu * PROTON_MASS_G * np.asarray(specific_energy_cgs) / BOLTZMANN_ERG_K


def mean_molecular_weight(temperature, hydrogen_fraction, ionization_temperature):
    """mu of primordial gas of hydrogen mass fraction X: fully ionised above
    ``ionization_temperature`` (4 / (8 - 5 (1 - X))), neutral below (4 / (1 + 3 X)); SWIFT's
    rule for ``SPH: initial_temperature, minimal_temperature``."""
    x = float(hydrogen_fraction)
    ionised = 4.0 / (8.0 - 5.0 * (1.0 - x))
    neutral = 4.0 / (1.0 + 3.0 * x)
    return np.where(np.asarray(temperature, dtype=np.float64) > ionization_temperature,
                    ionised, neutral)


def specific_energy_of_temperature(temperature, gamma, mu):
    """u = k_B T / ((gamma - 1) mu m_p) in erg/g (the inverse of :func:`gas_temperature`)."""
    return BOLTZMANN_ERG_K * np.asarray(temperature, dtype=np.float64) \
        / ((gamma - 1.0) * np.asarray(mu) * PROTON_MASS_G)


@dataclass(frozen=True)
class UnitSystem:
    """Length, mass and velocity units in cgs, plus G in these units.

    Parameters
    ----------
    length_cgs, mass_cgs, velocity_cgs : float
        The size of one internal unit in cm, g and cm/s.
    G : float or None
        Gravitational constant in internal units; ``None`` derives it from astropy's G.
    """

    length_cgs: float = KPC_IN_CM
    mass_cgs: float = 1e10 * MSUN_IN_G
    velocity_cgs: float = KM_S_IN_CM_S
    G: float | None = None

    def __post_init__(self):
        for name in ("length_cgs", "mass_cgs", "velocity_cgs"):
            value = getattr(self, name)
            if not value > 0:
                raise ValueError(f"InternalUnitSystem: {name} must be positive, got {value!r}")
        if self.G is None:
            object.__setattr__(self, "G", GRAVITATIONAL_CONSTANT_CGS * self.mass_cgs
                               / (self.length_cgs * self.velocity_cgs ** 2))

    @property
    def time_cgs(self) -> float:
        """The internal time unit in seconds."""
        return self.length_cgs / self.velocity_cgs

    @classmethod
    def from_parameters(cls, parameters: dict) -> "UnitSystem":
        """Build the unit system from a resolved parameter tree (see :mod:`galsph.config`)."""
        units = parameters["InternalUnitSystem"]
        g = parameters["PhysicalConstants"].get("G")
        return cls(float(units["UnitLength_in_cgs"]), float(units["UnitMass_in_cgs"]),
                   float(units["UnitVelocity_in_cgs"]), None if g is None else float(g))

    def describe(self) -> str:
        """One line for the start-up banner."""
        t_gyr = self.time_cgs / GYR_IN_S
        return (f"units: length {self.length_cgs:.6g} cm ({self.length_cgs / KPC_IN_CM:.6g} kpc), "
                f"mass {self.mass_cgs:.6g} g ({self.mass_cgs / MSUN_IN_G:.6g} Msun), "
                f"velocity {self.velocity_cgs:.6g} cm/s, time {self.time_cgs:.6g} s "
                f"({t_gyr:.6g} Gyr), G = {self.G:.8g}")


def conversion_factors(source: UnitSystem, target: UnitSystem) -> dict:
    """Multiplicative factors taking values in ``source`` units to ``target`` units.

    Keys: ``length``, ``mass``, ``velocity``, ``time``, ``specific_energy`` (velocity squared),
    ``density`` and ``acceleration``.
    """
    length = source.length_cgs / target.length_cgs
    mass = source.mass_cgs / target.mass_cgs
    velocity = source.velocity_cgs / target.velocity_cgs
    time = source.time_cgs / target.time_cgs
    return {"length": length, "mass": mass, "velocity": velocity, "time": time,
            "specific_energy": velocity ** 2, "density": mass / length ** 3,
            "acceleration": velocity / time, "potential": velocity ** 2}
