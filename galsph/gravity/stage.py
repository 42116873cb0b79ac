"""The gravity stages: Barnes-Hut tree gravity with isolated boundaries, and TreePM in a
periodic cube (hooks of :mod:`galsph.stages`).

The stage keeps its own acceleration, ``particles.GravityAcceleration`` (GADGET's
``GravAccel``), apart from the hydrodynamic one, because GADGET-2's relative opening criterion
(Springel 2005, eq. 18) compares a node's force error with the particle's *gravitational*
acceleration of the last step (``OldAcc``): shocked gas must not loosen its own gravity.
The gravity step is GADGET-2's ``sqrt(2 eta eps / |a|)`` with the total acceleration
(Springel 2005, eq. 34).

:class:`PeriodicGravityStage` is its sibling for ``Physics: gravity = periodic``: the same
hooks, the forces from :func:`galsph.gravity.treepm.treepm_gravity` (the tree's short range
plus the mesh's long range), the potential with the mean density subtracted (the Ewald
convention), which the statistics' potential energy uses as the isolated run uses its own. In
a comoving run its step also obeys GADGET-2's global displacement limit
(``TimeIntegration: max_dt_RMS_factor``, SWIFT's name).

Parameters read: ``Gravity: opening, theta, alpha`` (periodic also ``mesh_side_length,
a_smooth, r_cut_max, mesh_interlacing``), ``TimeIntegration: eta`` (periodic also
``max_dt_RMS_factor``).
"""

from __future__ import annotations

import numba
import numpy as np

from galsph.config import ParameterError
from galsph.gravity.tree import OPENING_CRITERIA, tree_gravity
from galsph.gravity.treepm import mesh_scales, treepm_gravity
from galsph.integrate.criteria import displacement_timestep
from galsph.physics import comoving_softening
from galsph.stages import Stage


class GravityStage(Stage):
    """Barnes-Hut tree gravity (isolated boundaries) on the active particles."""

    name = "gravity"

    def __init__(self, parameters: dict, G: float, clock=None):
        from galsph.integrate.clock import NewtonianClock

        self.clock = NewtonianClock() if clock is None else clock
        self.comoving_parameters = parameters if self.clock.comoving else None
        gravity = parameters["Gravity"]
        if gravity["opening"] not in OPENING_CRITERIA:
            raise ValueError(f"Gravity:opening = {gravity['opening']!r} is unknown; choose one "
                             f"of {', '.join(OPENING_CRITERIA)}")
        self.G = float(G)
        self.opening = gravity["opening"]
        self.theta = float(gravity["theta"])
        self.alpha = float(gravity["alpha"])
        self.eta = float(parameters["TimeIntegration"]["eta"])
        self.calls = 0

    def compute(self, particles, tree, active, time, timers):
        """Gravitational accelerations and potentials of the active particles.

        The relative criterion takes last step's |a_grav| of each active particle; where it
        is zero (the first computation) :func:`tree_gravity` does a geometric pass first, as
        GADGET-2 does on its first step, so the first forces and the energy every later one is
        compared with have the accuracy of all the others.
        """
        self.calls += 1
        with timers("gravity walk"):
            old = particles.GravityAcceleration[active]
            acc_old = np.sqrt(np.einsum("ij,ij->i", old, old))
            acc, pot, counts = self.forces(tree, active, acc_old)
            particles.GravityAcceleration[active] = acc
            particles.Potential[active] = pot
        for name, value in counts.items():
            timers.add_count(f"gravity {name}", value)

    def forces(self, tree, active, acc_old):
        """``(acc, pot, counts)`` of the active particles (isolated: the tree alone)."""
        return tree_gravity(tree, active, self.G, opening=self.opening, theta=self.theta,
                            alpha=self.alpha, acc_old=acc_old)

    def drift(self, particles, factor):
        """In a comoving run the softening follows a: min(comoving, max physical / a)."""
        if self.comoving_parameters is not None:
            comoving_softening(particles, self.comoving_parameters,
                               float(np.exp(-self.clock.tau)))

    def add_acceleration(self, particles, active):
        particles.Acceleration[active] += particles.GravityAcceleration[active]

    def timestep(self, particles, active):
        """sqrt(2 eta eps / |a|) of the active particles, a the total acceleration (physical
        eps and a, the step in the clock's tau, in a comoving run)."""
        return self.clock.gravity_timestep(particles, active, self.eta)

    def record(self) -> dict:
        return {"gravity_method": "barnes_hut_quadrupole", "gravity_opening": self.opening}


class PeriodicGravityStage(GravityStage):
    """TreePM gravity in a periodic cube: tree short range plus mesh long range."""

    def __init__(self, parameters: dict, G: float, box_size, clock=None):
        super().__init__(parameters, G, clock)
        box = np.broadcast_to(np.asarray(box_size, dtype=float), (3,))
        if not (np.all(box == box[0]) and box[0] > 0):
            raise ParameterError(f"Physics:gravity = periodic needs a cubic box (TreePM's mesh "
                                 f"is cubic), got BoxSize {box.tolist()}; a hydro-only run of "
                                 f"this box: Physics:gravity:off")
        self.box_size = float(box[0])
        gravity = parameters["Gravity"]
        self.mesh = {"mesh_side_length": int(gravity["mesh_side_length"]),
                     "a_smooth": float(gravity["a_smooth"]),
                     "r_cut_max": float(gravity["r_cut_max"]),
                     "mesh_interlacing": bool(gravity["mesh_interlacing"])}
        # a bad mesh fails when the run is built; r_s sets the comoving displacement limit
        self.mesh_scale, _ = mesh_scales(self.box_size, self.mesh["mesh_side_length"],
                                         self.mesh["a_smooth"], self.mesh["r_cut_max"])
        self.workers = numba.get_num_threads()
        self.max_rms_factor = float(parameters["TimeIntegration"]["max_dt_RMS_factor"])

    def forces(self, tree, active, acc_old):
        """TreePM forces; the relative criterion compares with the last total |a_grav|."""
        return treepm_gravity(tree, active, self.G, self.box_size, opening=self.opening,
                              theta=self.theta, alpha=self.alpha, acc_old=acc_old,
                              workers=self.workers, **self.mesh)

    def timestep(self, particles, active):
        """The per-particle criterion of :class:`GravityStage` and, in a comoving run, the
        global displacement limit (:func:`galsph.integrate.criteria.displacement_timestep`)
        with the mesh scale r_s."""
        dt = super().timestep(particles, active)
        if self.clock.comoving:
            a = float(np.exp(self.clock.tau))
            dt = np.minimum(dt, displacement_timestep(
                particles.Velocities, particles.Masses, particles.n_gas, self.box_size ** 3, a,
                float(self.clock.cosmology.hubble(a)), self.max_rms_factor, self.mesh_scale))
        return dt

    def record(self) -> dict:
        return {"gravity_method": "treepm", "gravity_opening": self.opening,
                "gravity_mesh": f"{self.mesh['mesh_side_length']}^3 CIC"
                                + (" interlaced" if self.mesh["mesh_interlacing"] else "")}
