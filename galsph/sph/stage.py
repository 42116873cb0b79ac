"""The hydro stage: density-entropy SPH (Springel & Hernquist 2002) or pressure-entropy SPH
(Hopkins 2013) on the active gas (hooks of :mod:`galsph.stages`).

Each ``compute``: the density pass (smoothing lengths at fixed kernel mass, density, grad-h
factor, velocity divergence and curl) of the active gas, then the force pass (pressure
gradient, artificial viscosity with the Balsara factor, dA/dt and the largest signal
velocity). Inactive neighbours enter with their predicted state (``predict``: v and A at the
current time from their half-step values; ``drift``: rho and h of homologous flow).

The entropy A is the integrated variable. An IC gives u (unless ``Flag_Entropy_ICs``): A is
set from u on the first density pass, which is the only density pass of the start-up, so the
initial energy and the first snapshot see the same u.

Pressure-entropy SPH (``SPH: scheme: pressure_entropy``; Hopkins 2013, SWIFT's
PressureEntropy scheme)
--------------------------------------------------------------------------------------
The same passes, with the entropy weights a_j = A_j^(1/gamma) (of the predicted A) in the
density pass: it also gives y_i = sum_j m_j a_j W_ij(h_i) and dy_i/dh_i
(:mod:`galsph.sph.density`). The weighted density rho_bar_i = y_i / a_i (``WeightedDensity``)
replaces rho in the thermodynamics: P_i = A_i rho_bar_i^gamma = y_i^gamma, c_i = sqrt(gamma
P_i / rho_bar_i), u_i = A_i rho_bar_i^(gamma - 1) / (gamma - 1) (the thermal energy the
statistics report, and the snapshots' ``InternalEnergy``), the entropy floor. h stays set by the
mass density rho at fixed kernel mass (as SWIFT), so the equation of motion carries the
correction g_i = (h_i / 3 rho_i) f_i dy_i/dh_i (``WeightedGradH``; :mod:`galsph.sph.forces`).
Inactive neighbours enter with rho_bar drifted as rho (homologous flow) and their last g.

An IC's u gives A only through rho_bar, which depends on every neighbour's A: the start-up
iterates A_i = (gamma - 1) u_i / rho_bar_i^(gamma - 1) with rho_bar from the previous A (a
density pass at the same h each time) until A changes by less than :data:`ENTROPY_TOLERANCE`
(relative). Each iteration shrinks the error by at most (gamma - 1) / gamma (0.4; exact for
a uniform change of A, faster for short-wavelength ones), so it takes ~25 passes.

The artificial viscosity's alpha is per particle (``ViscosityAlpha``): fixed at
``viscosity_alpha`` (GADGET-2) or raised in shocks by the Cullen & Dehnen switch
(:mod:`galsph.sph.viscosity`), updated after each density pass.

The Courant step is GADGET-2's and SWIFT's ``dt = 2 C H / v_sig,max`` (H the kernel support
radius, C = ``CFL_condition``; Springel 2005, eq. 16).

Comoving runs (DESIGN §2.5; GADGET-2 ``hydra.c``/``timestep.c``, SWIFT's Gadget-2 scheme)
----------------------------------------------------------------------------------------
The state is held in primed variables: comoving x', h', rho' = a^3 rho, the velocity variable
p = a^2 dx'/dt, A' = A, and the comoving u' = a^(3 (gamma - 1)) u in ``InternalEnergy`` (the
IC's physical u is converted when it is read, :func:`galsph.io.ic.prepare_comoving_ic`; the
snapshots write the physical u). The density pass is unchanged (its div and curl are those of
p); the force pass gets P' = A rho'^gamma, c' = sqrt(gamma P' / rho') and the Hubble-flow and mu
factors of :mod:`galsph.sph.forces`, and returns the comoving acceleration (kicked with int dt /
a^(3 (gamma - 1)) by the clock) and mu a^2 dA/dt, which is divided here. The viscosity
switches see the physical flow (:meth:`HydroStage.physical_flow`): div v = div' p / a^2 + 3 H,
|curl v| = |curl' p| / a^2, c and H = a H'. The Courant step is the physical one as a step in
ln a: 2 C a H' a^(3 (gamma - 1) / 2) / v_sig' times H(a). dA/dt is per unit cosmic time (the
clock's time factor kicks it). Without viscosity A is constant: entropy is exactly conserved
in adiabatic flow.

``SPH: initial_temperature`` (> 0) replaces the IC's u at the start; ``minimal_temperature``
(> 0) is a floor on A at the particle's density after every kick; both in K with SWIFT's mean
molecular weight (``H_mass_fraction``, ``H_ionization_temperature``).

Artificial conduction (``SPH: conduction: price2008``, coefficient ``diffusion_alpha``) adds
Price (2008)'s diffusion of u to dA/dt (:mod:`galsph.sph.forces`); since it can lower A, a
kick (and the prediction of an inactive particle) never takes A below half its value (SWIFT's
pressure-entropy rule). ``sphenix`` is SWIFT's SPHENIX form, with a per-particle coefficient
(``DiffusionAlpha``) that the Laplacian of u raises and the viscosity switch turns off in
shocks (:mod:`galsph.sph.conduction`); it is advanced before each force pass from the previous
pass's Laplacian.

Parameters read: ``SPH: scheme`` (through the physics switch), ``conduction,
diffusion_alpha, diffusion_beta, diffusion_alpha_min, diffusion_alpha_max, kernel,
neighbours, CFL_condition, viscosity_alpha, viscosity_switch, viscosity_alpha_max,
viscosity_alpha_min, viscosity_length, h_tolerance, h_min, h_max, gamma, initial_temperature,
minimal_temperature, H_mass_fraction, H_ionization_temperature``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from galsph.errors import RunError
from galsph.integrate.kdk import kick_scalar
from galsph.sph.conduction import update_diffusion_alpha
from galsph.sph.density import compute_density
from galsph.sph.forces import balsara_factor, compute_hydro_forces
from galsph.sph.kernels import kernel_by_name
from galsph.sph.viscosity import check_switch_parameters, update_alpha
from galsph.physics import PHYSICS_SWITCHES
from galsph.stages import Stage

SCHEMES = PHYSICS_SWITCHES["hydro"][1:]  # the physics switch's values other than "off"
CONDUCTION = ("off", "price2008", "sphenix")
#: Starting (sphenix) or fixed (price2008) conduction coefficient when SPH:diffusion_alpha is
#: not given: Price (2008)'s 1 and SWIFT's SPHENIX 0.
DIFFUSION_ALPHA_DEFAULT = {"price2008": 1.0, "sphenix": 0.0}
#: Relative change of A at which the start-up's u -> A iteration of pressure-entropy SPH stops.
ENTROPY_TOLERANCE = 1e-10
#: Most density passes of that iteration before the run stops with a diagnosis.
ENTROPY_ITERATIONS = 200
#: Relative tolerance of h in that iteration's density passes.
H_TOLERANCE_TIGHT = 1e-12


def temperature_energies(parameters: dict, gamma: float):
    """The physical specific energies (internal units) of ``SPH: initial_temperature`` and
    ``minimal_temperature`` (0 where the key is 0), with SWIFT's mean molecular weight rule
    (:func:`galsph.units.mean_molecular_weight`)."""
    from galsph.config import ParameterError
    from galsph.units import (UnitSystem, mean_molecular_weight,
                              specific_energy_of_temperature)

    sph = parameters["SPH"]
    velocity = UnitSystem.from_parameters(parameters).velocity_cgs
    energies = []
    for key in ("initial_temperature", "minimal_temperature"):
        temperature = float(sph[key])
        if not temperature >= 0:
            raise ParameterError(f"SPH:{key} must be >= 0 (K; 0: unset), got {sph[key]!r}")
        mu = mean_molecular_weight(temperature, float(sph["H_mass_fraction"]),
                                   float(sph["H_ionization_temperature"]))
        energies.append(float(specific_energy_of_temperature(temperature, gamma, mu))
                        / velocity ** 2)
    return tuple(energies)


class PhysicalFlow(NamedTuple):
    """Per gas particle, in physical variables (:meth:`HydroStage.physical_flow`)."""

    div_v: np.ndarray
    curl_v: np.ndarray
    sound_speed: np.ndarray
    support: np.ndarray


def guess_smoothing_lengths(particles, neighbours: float, box_size=None) -> None:
    """h = the distance to the ``neighbours``-th nearest gas particle, where h is not > 0.

    The density pass solves for h from any positive guess; this one is within a few per cent
    of the answer, so the solve takes its usual few iterations (scipy's k-d tree, periodic
    when there is a box).
    """
    from scipy.spatial import cKDTree

    h = particles.SmoothingLength
    missing = np.flatnonzero(~(h > 0) | ~np.isfinite(h))
    if not missing.size:
        return
    gas = particles.Coordinates[: particles.n_gas]
    k = int(min(max(round(neighbours), 2), particles.n_gas))
    tree = cKDTree(gas, boxsize=box_size)
    distance, _ = tree.query(gas[missing], k=k)
    h[missing] = distance[:, -1]


class HydroStage(Stage):
    """Density-entropy (or pressure-entropy) SPH with grad-h terms on the active gas."""

    name = "hydro"
    predicts = True

    def __init__(self, parameters: dict, box_size=None, flag_entropy: int = 0, clock=None,
                 scheme: str = "density_entropy"):
        from galsph.integrate.clock import NewtonianClock

        if scheme not in SCHEMES:
            raise ValueError(f"unknown SPH scheme {scheme!r}; options: {', '.join(SCHEMES)}")
        self.scheme = scheme
        self.pressure_entropy = scheme == "pressure_entropy"

        self.clock = NewtonianClock() if clock is None else clock
        sph = parameters["SPH"]
        self.kernel = kernel_by_name(sph["kernel"])
        self.neighbours = float(sph["neighbours"] if sph["neighbours"] is not None
                                else self.kernel.default_neighbours)
        self.cfl = float(sph["CFL_condition"])
        self.viscosity_alpha = float(sph["viscosity_alpha"])
        self.viscosity_switch = sph["viscosity_switch"]
        self.alpha_max = float(sph["viscosity_alpha_max"])
        self.alpha_min = float(sph["viscosity_alpha_min"])
        self.viscosity_length = float(sph["viscosity_length"])
        check_switch_parameters(self.viscosity_switch, self.viscosity_alpha, self.alpha_max,
                                self.alpha_min, self.viscosity_length)
        self.h_tolerance = float(sph["h_tolerance"])
        self.h_min = float(sph["h_min"])
        self.h_max = np.inf if sph["h_max"] is None else float(sph["h_max"])
        if not 0 <= self.h_min < self.h_max:
            raise ValueError(f"SPH:h_min ({self.h_min}) and SPH:h_max ({self.h_max}) must "
                             f"satisfy 0 <= h_min < h_max")
        self.gamma = float(sph["gamma"])
        self.conduction = sph["conduction"]
        if self.conduction not in CONDUCTION:
            from galsph.config import ParameterError
            raise ParameterError(f"SPH:conduction = {self.conduction!r} is unknown; choose one "
                                 f"of {', '.join(CONDUCTION)}")
        self.conducting = self.conduction != "off"
        self.sphenix = self.conduction == "sphenix"
        self.diffusion_alpha = 0.0
        if self.conducting:
            value = sph["diffusion_alpha"]
            self.diffusion_alpha = float(DIFFUSION_ALPHA_DEFAULT[self.conduction]
                                         if value is None else value)
        if not self.diffusion_alpha >= 0:
            raise ValueError(f"SPH:diffusion_alpha must be >= 0, got {sph['diffusion_alpha']}")
        if self.sphenix:
            from galsph.config import ParameterError
            self.diffusion_beta = float(sph["diffusion_beta"])
            self.diffusion_alpha_min = float(sph["diffusion_alpha_min"])
            self.diffusion_alpha_max = float(sph["diffusion_alpha_max"])
            if self.viscosity_switch != "cullen_dehnen":
                raise ParameterError("SPH:conduction sphenix turns conduction off where the "
                                     "viscosity switch has raised alpha (shocks); it needs "
                                     "SPH:viscosity_switch cullen_dehnen, got "
                                     f"{self.viscosity_switch!r}")
            if not (self.diffusion_beta >= 0
                    and 0 <= self.diffusion_alpha_min <= self.diffusion_alpha_max):
                raise ParameterError(
                    "SPHENIX conduction needs SPH:diffusion_beta >= 0 and 0 <= "
                    f"SPH:diffusion_alpha_min <= SPH:diffusion_alpha_max; got "
                    f"{self.diffusion_beta}, {self.diffusion_alpha_min}, "
                    f"{self.diffusion_alpha_max}")
            if self.clock.comoving:
                raise ParameterError("SPH:conduction sphenix is not validated in comoving "
                                     "runs (no comoving test covers its a-factors); use off "
                                     "or price2008")
        self.initial_energy, self.minimal_energy = temperature_energies(parameters, self.gamma)
        self.box_size = None if box_size is None else np.asarray(box_size, float)
        self.flag_entropy = int(flag_entropy)
        self._entropy_pending = False  # set by start(): A from the IC's u on the first pass
        self.calls = 0
        self._velocities = self._entropy = None

    # --- thermodynamics -----------------------------------------------------------------
    def thermal_density(self, particles):
        """The density of the thermodynamics: rho, or rho_bar in pressure-entropy SPH."""
        return particles.WeightedDensity if self.pressure_entropy else particles.Density

    def entropy_weights(self, entropy):
        """Pressure-entropy SPH's weights a = A^(1/gamma) of all gas (None in density-entropy
        SPH), computed once per step for both passes."""
        return entropy ** (1.0 / self.gamma) if self.pressure_entropy else None

    def internal_energy(self, particles):
        """u = A rho^(gamma - 1) / (gamma - 1) of every gas particle, rho the scheme's
        (:meth:`thermal_density`; comoving runs: u' from rho')."""
        return (particles.Entropy * self.thermal_density(particles) ** (self.gamma - 1)
                / (self.gamma - 1))

    def prepare_output(self, particles):
        particles.InternalEnergy[:] = self.internal_energy(particles)
        particles.Pressure[:] = particles.Entropy * self.thermal_density(particles) ** self.gamma
        particles.extra_gas_datasets = ((("WeightedDensity",) if self.pressure_entropy else ())
                                        + (("DiffusionAlpha",) if self.sphenix else ()))

    # --- hooks --------------------------------------------------------------------------
    def start(self, particles, time):
        """Every gas particle's starting alpha, its first density time and, where the IC gave
        no smoothing length (GADGET ICs carry none), a first guess of h."""
        guess_smoothing_lengths(particles, self.neighbours, self.box_size)
        alpha = self.viscosity_alpha
        if self.viscosity_switch == "cullen_dehnen":
            alpha = min(max(alpha, self.alpha_min), self.alpha_max)
        particles.ViscosityAlpha[:] = alpha
        particles.DensityTime[:] = time
        if self.sphenix:
            particles.DiffusionAlpha[:] = min(max(self.diffusion_alpha,
                                                  self.diffusion_alpha_min),
                                              self.diffusion_alpha_max)
            particles.EnergyLaplacian[:] = 0.0
            particles.NeighbourViscosityMax[:] = 0.0
        self._entropy_pending = not self.flag_entropy
        if self.initial_energy > 0:
            # SPH:initial_temperature replaces the IC's thermal state (u' in a comoving run)
            a, _ = self.expansion()
            particles.InternalEnergy[:] = self.initial_energy * self.comoving_energy_factor(a)
            self._entropy_pending = True

    def predict(self, particles, since_mid):
        """v and A at the current time: the leapfrog keeps them at the middle of each step,
        so the state at t is v + a (t - t_mid) (the same for A), exact at a step's end (the
        clock's kick factors from mid-step in a comoving run)."""
        self._velocities = self.clock.predicted_velocities(particles, since_mid)
        self._entropy = particles.Entropy + particles.EntropyRate * since_mid.time[: particles.n_gas]
        if self.conducting:
            # conduction can lower A: never predict below half of it (the kick's limit)
            self._entropy = np.maximum(self._entropy, 0.5 * particles.Entropy)

    def drift(self, particles, factor):
        """Predicted density and h of the gas (exact for homologous flow, GADGET-2); the
        active particles get theirs recomputed in the density pass."""
        expansion = np.exp(particles.VelocityDivergence * factor)
        particles.Density /= expansion
        if self.pressure_entropy:
            particles.WeightedDensity /= expansion
        particles.SmoothingLength *= np.cbrt(expansion)

    def kick_extra(self, particles, indices, dt):
        gas = indices < particles.n_gas
        before = particles.Entropy[indices[gas]] if self.conducting else None
        kick_scalar(particles.Entropy, particles.EntropyRate, indices[gas], dt[gas])
        if before is not None:
            # conduction can lower A; a kick never takes more than half of it (SWIFT's rule)
            particles.Entropy[indices[gas]] = np.maximum(particles.Entropy[indices[gas]],
                                                         0.5 * before)
        self.apply_entropy_floor(particles, indices[gas])

    def apply_entropy_floor(self, particles, gas):
        """A of the gas indices ``gas`` raised to that of ``SPH: minimal_temperature`` at their
        density, A_min = (gamma - 1) u'_min / rho'^(gamma - 1) (a no-op without a floor)."""
        if not self.minimal_energy > 0 or gas.size == 0:
            return
        a, _ = self.expansion()
        floor = ((self.gamma - 1) * self.minimal_energy * self.comoving_energy_factor(a)
                 / self.thermal_density(particles)[gas] ** (self.gamma - 1))
        particles.Entropy[gas] = np.maximum(particles.Entropy[gas], floor)

    def comoving_energy_factor(self, a):
        """u' / u = a^(3 (gamma - 1)) in a comoving run (DESIGN §2.5), 1 otherwise."""
        return a ** (3.0 * (self.gamma - 1.0)) if self.clock.comoving else 1.0

    def add_acceleration(self, particles, active):
        gas = active[active < particles.n_gas]
        particles.Acceleration[gas] += particles.HydroAcceleration[gas]

    def compute(self, particles, tree, active, time, timers):
        """SPH accelerations (``HydroAcceleration``) and dA/dt of the active gas."""
        self.calls += 1
        active_gas = active[active < particles.n_gas]
        if active_gas.size == 0:
            return
        div_old = particles.VelocityDivergence[active_gas].copy()
        # SPHENIX's alpha_D advances over the time since the particle's last force pass
        since_force = time - particles.DensityTime[active_gas] if self.sphenix else None
        entropy = self._entropy
        if self._entropy_pending:
            # the IC gave u: A from it with the start-up's density pass (module docstring)
            self._entropy_pending = False
            self.compute_density(particles, tree, active_gas, timers)
            particles.Entropy[:] = ((self.gamma - 1) * particles.InternalEnergy
                                    / particles.Density ** (self.gamma - 1))
            if self.pressure_entropy:
                self.entropy_from_energy(particles, tree, active_gas, timers)
            self.apply_entropy_floor(particles, np.arange(particles.n_gas))
            entropy = particles.Entropy
            weights = self.entropy_weights(entropy)
        else:
            weights = self.entropy_weights(entropy)
            self.compute_density(particles, tree, active_gas, timers, weights)
        # P' and c' in a comoving run (primed variables; module docstring)
        density = self.thermal_density(particles)
        pressure = entropy * density ** self.gamma
        sound_speed = np.sqrt(self.gamma * pressure / density)
        physical = self.physical_flow(particles, sound_speed)
        self.update_viscosity(particles, active_gas, div_old, physical, time, timers)
        # alpha_i F_i per particle, so the pair factor is (alpha_i F_i + alpha_j F_j) / 2
        balsara = particles.ViscosityAlpha * balsara_factor(
            physical.div_v, physical.curl_v, physical.sound_speed, physical.support)
        a, hubble = self.expansion()
        mu_factor = a ** (1.5 * self.gamma - 2.5) if self.clock.comoving else 1.0
        weighted = {}
        if self.conducting:
            energy = entropy * density ** (self.gamma - 1) / (self.gamma - 1)
            weighted = {"conduction_alpha": self.diffusion_alpha, "internal_energy": energy}
        if self.sphenix:
            with timers("sph conduction switch"):
                update_diffusion_alpha(particles.DiffusionAlpha, active_gas,
                                       particles.EnergyLaplacian, energy,
                                       particles.SmoothingLength, particles.SignalVelocity,
                                       particles.NeighbourViscosityMax, since_force,
                                       self.diffusion_beta, self.diffusion_alpha_min,
                                       self.diffusion_alpha_max, self.alpha_max)
            weighted.update(diffusion_alphas=particles.DiffusionAlpha,
                            viscosity_alphas=particles.ViscosityAlpha)
        if self.pressure_entropy:
            weighted.update(weighted_density=particles.WeightedDensity, weights=weights,
                            weight_correction=particles.WeightedGradH)
        with timers("sph forces"):
            result = compute_hydro_forces(
                tree, particles.Coordinates, self._velocities, particles.Masses,
                particles.SmoothingLength, particles.Density, particles.GradH, pressure,
                sound_speed, balsara, active_gas, particles.n_gas, self.kernel.id,
                1.0, self.gamma, box_size=self.box_size,
                hubble_a2=a * a * hubble if self.clock.comoving else 0.0, mu_factor=mu_factor,
                check_tree=False, **weighted)
        particles.HydroAcceleration[active_gas] = result.acceleration
        particles.EntropyRate[active_gas] = (result.entropy_rate / (mu_factor * a * a)
                                             if self.clock.comoving else result.entropy_rate)
        particles.SignalVelocity[active_gas] = result.max_signal_velocity
        if self.sphenix:
            particles.EnergyLaplacian[active_gas] = result.energy_laplacian
            particles.NeighbourViscosityMax[active_gas] = result.neighbour_viscosity_max
        timers.add_count("sph force pairs", int(result.pair_count))

    def timestep(self, particles, active):
        """Courant step 2 C H / max v_sig (H the kernel support radius); DM gets no limit.

        Comoving: the same physical step, 2 C a H' / (a^(-3 (gamma - 1) / 2) v_sig'), as a
        step in ln a (times H(a); GADGET-2 ``timestep.c``)."""
        dt = np.full(len(active), np.inf)
        gas = active < particles.n_gas
        i = active[gas]
        with np.errstate(divide="ignore"):
            dt[gas] = 2.0 * self.cfl * particles.SmoothingLength[i] / particles.SignalVelocity[i]
        if self.clock.comoving:
            a, hubble = self.expansion()
            dt[gas] *= a ** (1.5 * self.gamma - 0.5) * hubble
        return dt

    def record(self) -> dict:
        return {"scheme": ("density_entropy_sph_gradh" if not self.pressure_entropy
                           else "pressure_entropy_sph_gradh"), "kernel": self.kernel.name,
                "neighbours": self.neighbours,
                "viscosity": ("gadget2_signal_velocity_balsara"
                              if self.viscosity_switch == "balsara"
                              else "signal_velocity_cullen_dehnen_balsara"),
                "conduction": self.conduction}

    # --- the passes ---------------------------------------------------------------------
    def compute_density(self, particles, tree, active_gas, timers, weights=None,
                        h_tolerance=None):
        """Smoothing lengths, densities and grad-h factors of the active gas; with the entropy
        weights a = A^(1/gamma) of all gas (pressure-entropy SPH) also their weighted density
        y / a and correction g (module docstring)."""
        with timers("sph density"):
            result = compute_density(tree, particles.Coordinates, self._velocities,
                                     particles.Masses, particles.SmoothingLength, active_gas,
                                     particles.n_gas, self.kernel.id, self.neighbours,
                                     h_tolerance=(self.h_tolerance if h_tolerance is None
                                                  else h_tolerance), box_size=self.box_size,
                                     h_min=self.h_min, h_max=self.h_max, check_tree=False,
                                     weights=weights)
        if not np.all(result.converged):
            failed = np.flatnonzero(~result.converged)[:5]
            ids = ", ".join(str(int(i)) for i in particles.ParticleIDs[active_gas[failed]])
            lengths = ", ".join(f"{h:.3g}" for h in result.smoothing_length[failed])
            hint = ""
            if self.box_size is not None:
                shortest = float(np.min(self.box_size))
                if np.any(result.smoothing_length[failed] >= 0.45 * shortest):
                    hint = (f"; h reaches half the periodic box's shortest side ({shortest:g}):"
                            f" the kernel of SPH:neighbours = {self.neighbours:g} needs more "
                            f"particles across the box, or fewer neighbours")
            raise RunError(f"smoothing length did not converge for gas particle(s) ID {ids} "
                           f"(h = {lengths}; SPH:h_min = {self.h_min:g}, SPH:h_max = "
                           f"{self.h_max:g}){hint}")
        particles.SmoothingLength[active_gas] = result.smoothing_length
        particles.Density[active_gas] = result.density
        particles.GradH[active_gas] = result.grad_h
        particles.VelocityDivergence[active_gas] = result.div_v
        particles.VelocityCurl[active_gas] = result.curl_v
        if weights is not None:
            particles.WeightedDensity[active_gas] = result.weighted / weights[active_gas]
            particles.WeightedGradH[active_gas] = (result.smoothing_length * result.grad_h
                                                   * result.weighted_dh
                                                   / (3.0 * result.density))
        timers.add_count("sph density neighbours", int(np.sum(result.n_neighbours)))

    def entropy_from_energy(self, particles, tree, active_gas, timers):
        """Pressure-entropy SPH's A from the IC's u (module docstring): A = (gamma - 1) u /
        rho_bar^(gamma - 1), rho_bar from the previous A, until A changes by less than
        :data:`ENTROPY_TOLERANCE`; starts from the A of the mass density (in
        ``particles.Entropy``). Leaves rho_bar and g of the converged A."""
        energy = particles.InternalEnergy
        for _ in range(ENTROPY_ITERATIONS):
            entropy = particles.Entropy.copy()
            # h solved tightly: at SPH:h_tolerance every pass would move h (and rho_bar) by up
            # to that tolerance, and A would follow it instead of converging
            self.compute_density(particles, tree, active_gas, timers,
                                 entropy ** (1.0 / self.gamma), h_tolerance=H_TOLERANCE_TIGHT)
            particles.Entropy[:] = ((self.gamma - 1) * energy
                                    / particles.WeightedDensity ** (self.gamma - 1))
            change = np.max(np.abs(particles.Entropy / entropy - 1.0))
            if change < ENTROPY_TOLERANCE:
                # rho_bar of the A just set (one more pass: the forces see a consistent pair)
                self.compute_density(particles, tree, active_gas, timers,
                                     particles.Entropy ** (1.0 / self.gamma),
                                     h_tolerance=H_TOLERANCE_TIGHT)
                return
        worst = int(np.argmax(np.abs(particles.Entropy / entropy - 1.0)))
        raise RunError(f"pressure-entropy SPH: the entropy from the IC's InternalEnergy did not "
                       f"converge in {ENTROPY_ITERATIONS} density passes (largest relative "
                       f"change {change:.2e}, gas particle ID "
                       f"{int(particles.ParticleIDs[worst])})")

    def update_viscosity(self, particles, active_gas, div_old, physical, time, timers):
        """The Cullen & Dehnen alpha of the active gas after their density pass (a no-op for
        ``balsara``): d(div v)/dt from the previous pass, in physical variables (``physical``,
        :meth:`physical_flow`; ``div_old`` as stored at the previous pass, made physical with
        that pass's a)."""
        if self.viscosity_switch == "cullen_dehnen":
            with timers("sph viscosity switch"):
                before = particles.DensityTime[active_gas]
                if self.clock.comoving:
                    cosmology = self.clock.cosmology
                    a_old = cosmology.scale_factor(before)
                    div_old = div_old / a_old ** 2 + 3.0 * cosmology.hubble(a_old)
                update_alpha(particles.ViscosityAlpha, active_gas, div_old,
                             physical.div_v[active_gas], time - before, physical.support,
                             particles.SignalVelocity, physical.sound_speed,
                             self.alpha_max, self.alpha_min, self.viscosity_length)
        particles.DensityTime[active_gas] = time

    # --- comoving runs ------------------------------------------------------------------
    def expansion(self):
        """(a, H(a)) now; (1, 0) in a Newtonian run."""
        if not self.clock.comoving:
            return 1.0, 0.0
        a = float(self.clock.scale_factor(self.clock.tau))
        return a, float(self.clock.cosmology.hubble(a))

    def physical_flow(self, particles, sound_speed) -> PhysicalFlow:
        """div v, |curl v|, c and the support H of every gas particle in physical variables,
        as the viscosity switches need them: in a comoving run div v = div' p / a^2 + 3 H (the
        Hubble flow's divergence included), |curl v| = |curl' p| / a^2, c = a^(-3 (gamma - 1)
        / 2) c', H = a H' (SWIFT's Gadget-2 scheme); the stored fields otherwise."""
        if not self.clock.comoving:
            return PhysicalFlow(particles.VelocityDivergence, particles.VelocityCurl,
                                sound_speed, particles.SmoothingLength)
        a, hubble = self.expansion()
        return PhysicalFlow(particles.VelocityDivergence / a ** 2 + 3.0 * hubble,
                            particles.VelocityCurl / a ** 2,
                            sound_speed * a ** (-1.5 * (self.gamma - 1.0)),
                            a * particles.SmoothingLength)
