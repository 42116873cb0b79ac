"""Global conserved quantities of the particle system (energies, momentum, angular momentum).

Used for ``statistics.txt`` (DESIGN §3.2) and for the energy-error figure of the progress line.
The potential energy is ½ Σ m_i φ_i with φ from the same gravity walk that gives the forces;
at a synchronisation point every particle is active, so all φ_i are current.
"""

from __future__ import annotations

import numpy as np

from galsph.particles import DARK_MATTER, GAS

STATISTICS_COLUMNS = ("step", "time", "a", "E_kin", "E_thermal", "E_potential", "E_total",
                      "px", "py", "pz", "Lx", "Ly", "Lz", "mass_gas", "mass_dm", "wallclock_s")
STATISTICS_UNITS = ("-", "time", "-", "energy", "energy", "energy", "energy", "mass*velocity",
                    "mass*velocity", "mass*velocity", "mass*length*velocity",
                    "mass*length*velocity", "mass*length*velocity", "mass", "mass", "s")
TIMESTEP_COLUMNS = ("step", "time", "dt", "bin_min", "bin_max", "active_gas", "active_dm",
                    "wallclock_ms")
TIMESTEP_UNITS = ("-", "time", "time", "-", "-", "-", "-", "ms")


def conserved_quantities(particles, with_gravity=True) -> dict:
    """Energies, momentum and angular momentum of all particles (internal units).

    Returns a dict with the energy and momentum columns of :data:`STATISTICS_COLUMNS`.
    """
    m = particles.Masses
    x = particles.Coordinates
    v = particles.Velocities
    momentum = (m[:, None] * v).sum(axis=0)
    angular = (m[:, None] * np.cross(x, v)).sum(axis=0)
    e_kin = 0.5 * float(np.sum(m * np.einsum("ij,ij->i", v, v)))
    e_thermal = float(np.sum(m[: particles.n_gas] * particles.InternalEnergy)) \
        if particles.n_gas else 0.0
    e_pot = 0.5 * float(np.sum(m * particles.Potential)) if with_gravity else 0.0
    return {"E_kin": e_kin, "E_thermal": e_thermal, "E_potential": e_pot,
            "E_total": e_kin + e_thermal + e_pot,
            "px": momentum[0], "py": momentum[1], "pz": momentum[2],
            "Lx": angular[0], "Ly": angular[1], "Lz": angular[2],
            "mass_gas": particles.total_mass(GAS), "mass_dm": particles.total_mass(DARK_MATTER)}


def table_header(columns, units, title) -> str:
    """The ``#`` header of a text table: a title line, then names with units."""
    named = "  ".join(f"{c}[{u}]" for c, u in zip(columns, units))
    return f"# {title}\n# columns: {named}\n# " + " ".join(columns) + "\n"


class LayzerIrvine:
    """The cosmic energy equation of a comoving run, d[a (K + U + W)]/da = -(K + (3 gamma - 4)
    U) (Layzer 1963, Irvine 1961; with the gas thermal energy U, which falls as a^(-3 (gamma -
    1)) in adiabatic expansion: -(K + U) for gamma = 5/3, where U falls as a^-2, like K).

    K = sum m |p / a|^2 / 2 is the peculiar kinetic energy (p = a^2 dx'/dt), W = sum m phi' / 2 / a
    the peculiar potential energy (phi' the comoving potential of the mean-subtracted density,
    galsph's periodic ``Potential``), U = sum m u with the physical u = a^(-3 (gamma - 1)) u'.
    Why: d(K + U + W)/dt = -H (2 K + 3 (gamma - 1) U + W), the viscosity only moving energy
    from K to U. Integrated from the first statistics row:
    C(a) = a (K + U + W) + int_{a_0}^{a} (K + (3 gamma - 4) U) da' is constant; the integral is
    the trapezoid rule over the rows (every row is at a synchronisation point). :meth:`update`
    returns |C(a) - C(a_0)| / max over the rows of |a W - a_0 W_0|, the relative error the run
    reports as its energy error. The normalisation is the change of a W, not a W itself: the
    periodic potential of a (near-)lattice holds a large constant (the Madelung energy, fixed in
    comoving coordinates, so a W keeps it unchanged), which would make any error look small.
    """

    def __init__(self, gamma: float = 5.0 / 3.0):
        self.gamma = float(gamma)
        self.previous = None  # (a, K + (3 gamma - 4) U) of the last row
        self.integral = 0.0
        self.start = self.potential_start = None
        self.scale = 0.0

    def peculiar(self, quantities: dict, a: float) -> dict:
        """``quantities`` (from :func:`conserved_quantities`) with the energies made peculiar
        and physical: E_kin / a^2, E_potential / a, E_thermal / a^(3 (gamma - 1)); E_total
        their sum."""
        out = dict(quantities)
        out["E_kin"] = quantities["E_kin"] / a ** 2
        out["E_potential"] = quantities["E_potential"] / a
        out["E_thermal"] = quantities["E_thermal"] / a ** (3.0 * (self.gamma - 1.0))
        out["E_total"] = out["E_kin"] + out["E_thermal"] + out["E_potential"]
        return out

    def update(self, a: float, quantities: dict) -> float:
        """Add the row at scale factor ``a`` (peculiar energies); returns the relative error."""
        source = quantities["E_kin"] + (3.0 * self.gamma - 4.0) * quantities["E_thermal"]
        if self.previous is not None:
            a_old, source_old = self.previous
            self.integral += 0.5 * (source + source_old) * (a - a_old)
        self.previous = (a, source)
        value = a * quantities["E_total"] + self.integral
        potential = a * quantities["E_potential"]
        if self.start is None:
            self.start, self.potential_start = value, potential
        self.scale = max(self.scale, abs(potential - self.potential_start))
        return abs(value - self.start) / self.scale if self.scale > 0 else 0.0

    def restore(self, state: dict) -> None:
        """Set the state :meth:`state` returned (a restart)."""
        previous = state["previous"]
        self.previous = None if previous is None else (float(previous[0]), float(previous[1]))
        self.integral, self.scale = float(state["integral"]), float(state["scale"])
        self.start, self.potential_start = state["start"], state["potential_start"]

    def state(self) -> dict:
        return {"previous": self.previous, "integral": self.integral, "start": self.start,
                "potential_start": self.potential_start, "scale": self.scale}
