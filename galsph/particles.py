"""The particle container: one struct of arrays for every particle type.

Layout (DESIGN §1, STYLE rule 8)
--------------------------------
All particles live in one set of arrays, **gas first (type 0), then dark matter (type 1)**, so
the gas-only fields (``InternalEnergy``, ``Entropy``, ``Density``, ``SmoothingLength``) index
the first ``n_gas`` entries of the all-particle arrays directly. Field names are the snapshot's
dataset names. The container is reordered only as a whole (:meth:`Particles.reorder`), so it is
never half-sorted; the tree keeps its own permutation and never reorders the particles.

An N-body scene has ``n_gas == 0`` and allocates no gas fields at all (STYLE rule 6).

Fields (internal units, float64 unless stated)
----------------------------------------------
Coordinates (N, 3), Velocities (N, 3), Masses (N,), ParticleIDs (N,) uint64, PartType (N,) int8,
Softening (N,) Plummer-equivalent gravitational softening epsilon, Acceleration (N, 3) the total
that the kicks use, Potential (N,), GravityAcceleration (N, 3) the gravitational part (kept
apart for the relative opening criterion, as GADGET's GravAccel); gas only (n_gas,):
InternalEnergy, Entropy (A = P / rho^gamma), Density, SmoothingLength (kernel support radius),
Pressure (the scheme's own: A rho^gamma, or A rho_bar^gamma in pressure-entropy SPH, filled
when an output is written), and the per-step SPH state HydroAcceleration (n_gas, 3), EntropyRate (dA/dt), GradH
(the grad-h factor f), VelocityDivergence, VelocityCurl, SignalVelocity (largest v_sig), ViscosityAlpha (the particle's
artificial-viscosity alpha), DensityTime (when its density pass last ran, for d(div v)/dt),
and for pressure-entropy SPH WeightedDensity (rho_bar = sum_j m_j A_j^(1/gamma) W_ij /
A_i^(1/gamma), written to its snapshots) and WeightedGradH (its correction g,
:mod:`galsph.sph.forces`), and for SPHENIX's conduction DiffusionAlpha (alpha_D, written to
its snapshots), EnergyLaplacian (lap u) and NeighbourViscosityMax (the largest neighbour
viscosity alpha) of the particle's last force pass (:mod:`galsph.sph.conduction`).
"""

from __future__ import annotations

import numpy as np

GAS = 0
DARK_MATTER = 1
TYPE_NAMES = {GAS: "gas", DARK_MATTER: "dark matter"}

ALL_TYPE_FIELDS = {
    "Coordinates": (3, np.float64),
    "Velocities": (3, np.float64),
    "Masses": (None, np.float64),
    "ParticleIDs": (None, np.uint64),
    "PartType": (None, np.int8),
    "Softening": (None, np.float64),
    "Acceleration": (3, np.float64),
    "Potential": (None, np.float64),
    "GravityAcceleration": (3, np.float64),
}
#: Per-step state of every type: not written to snapshots, kept for restart files.
ALL_TYPE_STATE_FIELDS = ("GravityAcceleration",)
GAS_FIELDS = {
    "InternalEnergy": (None, np.float64),
    "Entropy": (None, np.float64),
    "Density": (None, np.float64),
    "SmoothingLength": (None, np.float64),
    "Pressure": (None, np.float64),
}
#: Per-step SPH state: not written to snapshots (derived again from them), kept for the
#: prediction of inactive particles and for restart files.
GAS_STATE_FIELDS = {
    "HydroAcceleration": (3, np.float64),
    "EntropyRate": (None, np.float64),
    "GradH": (None, np.float64),
    "VelocityDivergence": (None, np.float64),
    "VelocityCurl": (None, np.float64),
    "SignalVelocity": (None, np.float64),
    "ViscosityAlpha": (None, np.float64),
    "DensityTime": (None, np.float64),
    "WeightedDensity": (None, np.float64),
    "WeightedGradH": (None, np.float64),
    "DiffusionAlpha": (None, np.float64),
    "EnergyLaplacian": (None, np.float64),
    "NeighbourViscosityMax": (None, np.float64),
}
GAS_FIELDS = {**GAS_FIELDS, **GAS_STATE_FIELDS}


def _empty(n, shape_and_dtype):
    width, dtype = shape_and_dtype
    return np.zeros((n, width) if width else n, dtype=dtype)


class Particles:
    """Struct of arrays holding every particle, gas first.

    Build one with :meth:`from_arrays`; the constructor only allocates.

    Parameters
    ----------
    n_gas, n_dm : int
        Number of gas (type 0) and dark-matter (type 1) particles.
    """

    def __init__(self, n_gas: int, n_dm: int):
        self.n_gas = int(n_gas)
        self.n_dm = int(n_dm)
        n = self.n_gas + self.n_dm
        for name, spec in ALL_TYPE_FIELDS.items():
            setattr(self, name, _empty(n, spec))
        self.PartType[: self.n_gas] = GAS
        self.PartType[self.n_gas:] = DARK_MATTER
        self.gas_field_names = tuple(GAS_FIELDS) if self.n_gas else ()
        for name in self.gas_field_names:
            setattr(self, name, _empty(self.n_gas, GAS_FIELDS[name]))

    @property
    def n(self) -> int:
        """Total number of particles."""
        return self.n_gas + self.n_dm

    @property
    def snapshot_field_names(self) -> tuple:
        """The fields a snapshot stores (everything but the per-step SPH state)."""
        return tuple(name for name in self.field_names
                     if name not in GAS_STATE_FIELDS and name not in ALL_TYPE_STATE_FIELDS)

    @property
    def field_names(self) -> tuple:
        """Names of the arrays this container holds (gas fields only when there is gas)."""
        return tuple(ALL_TYPE_FIELDS) + self.gas_field_names

    def type_slice(self, part_type: int) -> slice:
        """Index range of one particle type in the all-particle arrays."""
        return slice(0, self.n_gas) if part_type == GAS else slice(self.n_gas, self.n)

    @classmethod
    def from_arrays(cls, coordinates, velocities, masses, part_type=None, ids=None,
                    softening=None, **gas_fields):
        """Build a container from per-particle arrays (any order of types).

        Particles are stably sorted so gas comes first; gas fields (``InternalEnergy`` etc.)
        are given for the gas particles only, in their input order.
        """
        coordinates = np.asarray(coordinates, dtype=np.float64).reshape(-1, 3)
        n = len(coordinates)
        part_type = np.full(n, DARK_MATTER, np.int8) if part_type is None \
            else np.asarray(part_type, dtype=np.int8)
        order = np.argsort(part_type, kind="stable")
        n_gas = int(np.count_nonzero(part_type == GAS))
        p = cls(n_gas, n - n_gas)
        p.Coordinates[:] = coordinates[order]
        p.Velocities[:] = np.asarray(velocities, dtype=np.float64).reshape(-1, 3)[order]
        p.Masses[:] = np.broadcast_to(np.asarray(masses, dtype=np.float64), (n,))[order]
        p.ParticleIDs[:] = (np.arange(1, n + 1, dtype=np.uint64) if ids is None
                            else np.asarray(ids).astype(np.uint64))[order]
        if softening is not None:
            p.Softening[:] = np.broadcast_to(np.asarray(softening, np.float64), (n,))[order]
        for name, values in gas_fields.items():
            if name not in GAS_FIELDS:
                raise KeyError(f"unknown gas field {name!r}; known: {', '.join(GAS_FIELDS)}")
            if n_gas:
                getattr(p, name)[:] = np.broadcast_to(np.asarray(values, np.float64), (n_gas,))
        return p

    def reorder(self, order: np.ndarray) -> None:
        """Apply one permutation to every array; ``order`` must keep gas before dark matter."""
        order = np.asarray(order)
        if self.n_gas and not np.all(order[: self.n_gas] < self.n_gas):
            raise ValueError("a reordering must keep gas particles first")
        for name in ALL_TYPE_FIELDS:
            setattr(self, name, getattr(self, name)[order])
        for name in self.gas_field_names:
            setattr(self, name, getattr(self, name)[order[: self.n_gas]])

    def copy(self) -> "Particles":
        """A deep copy."""
        p = Particles(self.n_gas, self.n_dm)
        for name in self.field_names:
            setattr(p, name, getattr(self, name).copy())
        return p

    def total_mass(self, part_type: int | None = None) -> float:
        """Total mass of all particles, or of one type."""
        m = self.Masses if part_type is None else self.Masses[self.type_slice(part_type)]
        return float(m.sum())

    def __repr__(self):
        return f"Particles(n_gas={self.n_gas}, n_dm={self.n_dm})"
