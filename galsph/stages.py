"""Force stages: what a scene's physics switches build (DESIGN §1, STYLE rule 6).

A stage owns the resolved parameters of one piece of physics and offers three verbs to the
simulation: ``compute`` (forces on the active particles), ``timestep`` (their wanted steps) and
``record`` (the resolved choices written into snapshots). A switch that is off builds no stage, so
a pure N-body run never touches SPH and a hydro-only run never builds gravity.

Parameters read: the ``Gravity`` section and ``TimeIntegration: eta``.
"""

from __future__ import annotations

import numpy as np

from galsph.gravity.tree import tree_gravity
from galsph.integrate.criteria import gravity_timestep

OPENING_CRITERIA = ("geometric", "relative")


class GravityStage:
    """Barnes-Hut tree gravity (isolated boundaries) on the active particles."""

    name = "gravity"

    def __init__(self, parameters: dict, G: float):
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

    def compute(self, particles, tree, active, timers, acc_old):
        """Accelerations (added to ``particles.Acceleration``) and potentials of the active set.

        ``acc_old`` is last step's |a| of the active particles (total acceleration, as GADGET-2
        uses); the relative criterion needs it. Where it is missing (the first computation),
        a geometric pass gives it and the relative pass is done with that, as GADGET-2 does on
        its first step: so the first step's forces and potentials (and the energy every later
        one is compared with) have the accuracy of all the others.
        """
        self.calls += 1
        with timers("gravity walk"):
            # tree_gravity does the geometric pass itself where acc_old is not positive
            acc, pot, counts = tree_gravity(tree, active, self.G, opening=self.opening,
                                            theta=self.theta, alpha=self.alpha, acc_old=acc_old)
            particles.Acceleration[active] += acc
            particles.Potential[active] = pot
        for name, value in counts.items():
            timers.add_count(f"gravity {name}", value)

    def timestep(self, particles, active):
        """sqrt(2 eta eps / |a|) for the active particles."""
        return gravity_timestep(particles.Acceleration[active], particles.Softening[active],
                                self.eta)

    def record(self) -> dict:
        return {"gravity": "isolated", "gravity_method": "barnes_hut_quadrupole",
                "gravity_opening": self.opening}


class HydroStage:
    """Density-entropy SPH (Springel & Hernquist 2002) on the active gas particles.

    Each call: the density pass (smoothing lengths at fixed kernel mass, density, grad-h factor,
    velocity divergence and curl) for the active gas, then the force pass (pressure gradient,
    artificial viscosity with the Balsara switch, dA/dt and the largest signal velocity).
    Inactive neighbours enter with their predicted state (see ``Simulation.predict_gas``).

    The artificial viscosity's alpha is per particle (``ViscosityAlpha``): fixed at
    ``viscosity_alpha`` (GADGET-2) or raised in shocks by the Cullen & Dehnen switch
    (:mod:`galsph.sph.viscosity`), updated after each density pass.

    Parameters read: ``SPH: kernel, neighbours, CFL_condition, viscosity_alpha,
    viscosity_switch, viscosity_alpha_max, viscosity_alpha_min, viscosity_length,
    h_tolerance, gamma``.
    """

    name = "hydro"

    def __init__(self, parameters: dict, box_size=None):
        from galsph.sph.kernels import kernel_by_name

        sph = parameters["SPH"]
        self.kernel = kernel_by_name(sph["kernel"])
        self.neighbours = float(sph["neighbours"] if sph["neighbours"] is not None
                                else self.kernel.default_neighbours)
        self.cfl = float(sph["CFL_condition"])
        from galsph.sph.viscosity import check_switch_parameters

        self.viscosity_alpha = float(sph["viscosity_alpha"])
        self.viscosity_switch = sph["viscosity_switch"]
        self.alpha_max = float(sph["viscosity_alpha_max"])
        self.alpha_min = float(sph["viscosity_alpha_min"])
        self.viscosity_length = float(sph["viscosity_length"])
        check_switch_parameters(self.viscosity_switch, self.viscosity_alpha, self.alpha_max,
                                self.alpha_min, self.viscosity_length)
        self.h_tolerance = float(sph["h_tolerance"])
        self.gamma = float(sph["gamma"])
        self.box_size = None if box_size is None else np.asarray(box_size, float)
        self.calls = 0

    def internal_energy(self, particles):
        """u = A rho^(gamma - 1) / (gamma - 1) of every gas particle."""
        return particles.Entropy * particles.Density ** (self.gamma - 1) / (self.gamma - 1)

    def entropy_from_internal_energy(self, particles):
        """A = (gamma - 1) u / rho^(gamma - 1): ICs give u, the scheme evolves A."""
        return (self.gamma - 1) * particles.InternalEnergy / particles.Density ** (self.gamma - 1)

    def initialise_state(self, particles, time: float) -> None:
        """Every gas particle's starting alpha, and its first density time (before any pass)."""
        alpha = self.viscosity_alpha
        if self.viscosity_switch == "cullen_dehnen":
            alpha = min(max(alpha, self.alpha_min), self.alpha_max)
        particles.ViscosityAlpha[:] = alpha
        particles.DensityTime[:] = time

    def compute_density(self, particles, tree, active_gas, timers, velocities):
        """Smoothing lengths, densities and grad-h factors of the active gas."""
        from galsph.sph.density import compute_density

        with timers("sph density"):
            result = compute_density(tree, particles.Coordinates, velocities,
                                     particles.Masses, particles.SmoothingLength, active_gas,
                                     particles.n_gas, self.kernel.id, self.neighbours,
                                     h_tolerance=self.h_tolerance, box_size=self.box_size)
        if not np.all(result.converged):
            from galsph.errors import RunError

            failed = np.flatnonzero(~result.converged)[:5]
            ids = ", ".join(str(int(i)) for i in particles.ParticleIDs[active_gas[failed]])
            lengths = ", ".join(f"{h:.3g}" for h in result.smoothing_length[failed])
            raise RunError(f"smoothing length did not converge for gas particle(s) ID {ids} "
                           f"(h = {lengths})")
        particles.SmoothingLength[active_gas] = result.smoothing_length
        particles.Density[active_gas] = result.density
        particles.GradH[active_gas] = result.grad_h
        particles.VelocityDivergence[active_gas] = result.div_v
        particles.VelocityCurl[active_gas] = result.curl_v
        timers.add_count("sph density neighbours", int(np.sum(result.n_neighbours)))

    def update_viscosity(self, particles, active_gas, div_old, sound_speed, time, timers):
        """The Cullen & Dehnen alpha of the active gas after their density pass (a no-op for
        ``balsara``): d(div v)/dt from the previous pass."""
        if self.viscosity_switch == "cullen_dehnen":
            from galsph.sph.viscosity import update_alpha

            with timers("sph viscosity switch"):
                update_alpha(particles.ViscosityAlpha, active_gas, div_old,
                             particles.VelocityDivergence[active_gas],
                             time - particles.DensityTime[active_gas],
                             particles.SmoothingLength, particles.SignalVelocity, sound_speed,
                             self.alpha_max, self.alpha_min, self.viscosity_length)
        particles.DensityTime[active_gas] = time

    def compute(self, particles, tree, active, timers, velocities, entropy, time):
        """SPH accelerations (added to ``particles.Acceleration``) and dA/dt of the active gas.

        ``velocities`` (all particles) and ``entropy`` (all gas) are predicted to the current
        ``time`` (the stored ones are half a step off for the leapfrog).
        """
        from galsph.sph.forces import balsara_factor, compute_hydro_forces

        self.calls += 1
        active_gas = active[active < particles.n_gas]
        if active_gas.size == 0:
            return
        div_old = particles.VelocityDivergence[active_gas].copy()
        self.compute_density(particles, tree, active_gas, timers, velocities)
        pressure = entropy * particles.Density ** self.gamma
        sound_speed = np.sqrt(self.gamma * pressure / particles.Density)
        self.update_viscosity(particles, active_gas, div_old, sound_speed, time, timers)
        # alpha_i F_i per particle, so the pair factor is (alpha_i F_i + alpha_j F_j) / 2
        balsara = particles.ViscosityAlpha * balsara_factor(
            particles.VelocityDivergence, particles.VelocityCurl, sound_speed,
            particles.SmoothingLength)
        with timers("sph forces"):
            result = compute_hydro_forces(
                tree, particles.Coordinates, velocities, particles.Masses,
                particles.SmoothingLength, particles.Density, particles.GradH, pressure,
                sound_speed, balsara, active_gas, particles.n_gas, self.kernel.id,
                1.0, self.gamma, box_size=self.box_size)
        particles.Acceleration[active_gas] += result.acceleration
        particles.EntropyRate[active_gas] = result.entropy_rate
        particles.SignalVelocity[active_gas] = result.max_signal_velocity
        timers.add_count("sph force pairs", int(result.pair_count))

    def timestep(self, particles, active):
        """Courant step C h / max v_sig (h the kernel support radius); DM gets no limit."""
        dt = np.full(len(active), np.inf)
        gas = active < particles.n_gas
        i = active[gas]
        with np.errstate(divide="ignore"):
            dt[gas] = self.cfl * particles.SmoothingLength[i] / particles.SignalVelocity[i]
        return dt

    def record(self) -> dict:
        return {"hydro": "density_entropy", "scheme": "density_entropy_sph_gradh",
                "kernel": self.kernel.name, "neighbours": self.neighbours,
                "viscosity": ("gadget2_signal_velocity_balsara"
                              if self.viscosity_switch == "balsara"
                              else "signal_velocity_cullen_dehnen_balsara")}
