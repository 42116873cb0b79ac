"""The Simulation object: builds the stages a scene's physics needs and narrates the KDK step.

A REBOUND-like front for scripts (DESIGN §3.1); the command line uses it too::

    sim = Simulation.from_ic("ics/plummer.hdf5", overrides=["TimeIntegration:time_end:1"])
    sim.run()
    print(sim.energy())

Algorithm (DESIGN §2.4): kick-drift-kick leapfrog with power-of-two time bins on the integer
timeline of :mod:`galsph.integrate.timeline`. One :meth:`Simulation.step` moves the clock to
the next tick at which some particles end their step; only those receive new forces and kicks,
every particle is drifted. Outputs (statistics rows, snapshots) happen at segment ends, where
every particle is synchronised.

Parameters read: all sections of :mod:`galsph.config` (each stage reads its own).
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time as wallclock
from pathlib import Path

import numpy as np

from galsph.errors import RunError
from galsph.config import (ParameterError, parse_override, read_parameter_file,
                           resolve_parameters, write_parameter_file)
from galsph.integrate.kdk import drift, kick, kick_scalar, wrap_into_box
from galsph.integrate.timeline import Timeline, output_times, synchronisation_points
from galsph.io.ic import read_ic
from galsph.io.restart import read_restart, restart_path, write_restart
from galsph.io.snapshot import write_snapshot
from galsph.particles import DARK_MATTER, GAS, Particles
from galsph.stages import GravityStage, HydroStage
from galsph.statistics import (STATISTICS_COLUMNS, STATISTICS_UNITS, TIMESTEP_COLUMNS,
                               TIMESTEP_UNITS, conserved_quantities, table_header)
from galsph.timers import Timers
from galsph.tree import build_tree
from galsph.units import UnitSystem

#: Saitoh & Makino (2009): a gas particle's bin stays within this many levels of its
#: neighbours' (a factor 2**2 = 4 in step, DESIGN §2.4).
LIMITER_LEVELS = 2

PHYSICS_SWITCHES = {"gravity": ("off", "isolated", "periodic"),
                    "hydro": ("off", "density_entropy"),
                    "cosmology": ("off", "comoving")}


def resolve_physics(particles: Particles, parameters: dict, requested: dict | None = None):
    """The physics switches, derived from the particles and parameters (DESIGN §1).

    Gas present => hydro; ``InitialConditions: periodic`` => periodic gravity. ``requested``
    overrides single switches (e.g. ``{"gravity": "off"}`` for a hydro-only test).
    """
    periodic = bool(parameters["InitialConditions"]["periodic"])
    requested = dict(requested or {})
    if requested.get("gravity") in ("isolated", "periodic"):
        requested.pop("gravity")  # on/off is the request; periodicity comes from the parameters
    physics = {"gravity": "periodic" if periodic else "isolated",
               "hydro": "density_entropy" if particles.n_gas else "off",
               "cosmology": "off"}
    for name, value in requested.items():
        if name not in PHYSICS_SWITCHES or value not in PHYSICS_SWITCHES[name]:
            raise ParameterError(f"physics switch {name}={value!r} is unknown; switches: "
                                 + "; ".join(f"{k}: {'/'.join(v)}"
                                             for k, v in PHYSICS_SWITCHES.items()))
        physics[name] = value
    if physics["hydro"] != "off" and not particles.n_gas:
        physics["hydro"] = "off"
    if physics["hydro"] == "off" and particles.n_gas:
        raise RunError("the IC holds gas particles but hydro is switched off")
    if physics["gravity"] == "periodic":
        raise RunError("periodic gravity (Ewald/TreePM) is not built yet; run a periodic box "
                       "with gravity off (a hydro-only scene) or set InitialConditions:periodic:0")
    if physics["cosmology"] != "off":
        raise RunError("comoving integration is not built yet")
    return physics


def assign_softening(particles: Particles, parameters: dict, source: str) -> None:
    """Per-type Plummer-equivalent softening from ``Gravity: softening_gas/softening_dm``.

    A parameter left at its default (None) keeps the IC's per-particle ``Softening``; if that is
    missing too the run cannot start and the error says which parameter to set.
    """
    for part_type, key in ((GAS, "softening_gas"), (DARK_MATTER, "softening_dm")):
        part = particles.type_slice(part_type)
        if part.stop == part.start:
            continue
        value = parameters["Gravity"][key]
        if value is not None:
            if not value > 0:
                raise ParameterError(f"Gravity:{key} must be positive, got {value}")
            particles.Softening[part] = value
        elif not np.all(particles.Softening[part] > 0):
            raise ParameterError(f"{source}: no softening for the {key.split('_')[1]} "
                                 f"particles: set Gravity:{key} (Plummer-equivalent, internal "
                                 f"length units)")


def check_gas(particles: Particles, source: str, flag_entropy: int) -> None:
    """Bad gas ICs fail here with the particle named, not deep inside the SPH kernels."""
    if not particles.n_gas:
        return
    ids = particles.ParticleIDs
    thermal = particles.Entropy if flag_entropy else particles.InternalEnergy
    name = "Entropy" if flag_entropy else "InternalEnergy"
    bad = np.flatnonzero(~(thermal > 0))
    if bad.size:
        raise ParameterError(f"{source}: /PartType0/{name} must be positive: particle ID "
                             f"{int(ids[bad[0]])} (index {bad[0]}) has {thermal[bad[0]]!r}"
                             + (f" ({bad.size - 1} more)" if bad.size > 1 else ""))
    positions = particles.Coordinates[: particles.n_gas]
    order = np.lexsort(positions.T[::-1])
    same = np.flatnonzero(np.all(positions[order[1:]] == positions[order[:-1]], axis=1))
    if same.size:
        a, b = order[same[0]], order[same[0] + 1]
        raise ParameterError(f"{source}: gas particles ID {int(ids[a])} and {int(ids[b])} sit "
                             f"at the same position {positions[a]} (SPH cannot separate "
                             f"coincident particles)" + (f"; {same.size - 1} more pairs"
                                                         if same.size > 1 else ""))


class Simulation:
    """A gravity (+ later SPH) simulation with individual power-of-two time steps.

    Build one with :meth:`from_ic` or :meth:`from_arrays`; then :meth:`run`, :meth:`step`,
    :meth:`energy`, :meth:`save`.

    Parameters
    ----------
    particles : Particles
        In internal units, with ``Softening`` set.
    parameters : dict
        A resolved parameter tree (:func:`galsph.config.resolve_parameters`).
    output_dir : path or None
        Where snapshots and logs go; ``None`` writes nothing (for scripts and tests).
    physics : dict, optional
        Switch overrides (see :func:`resolve_physics`).
    verbose : bool
        Print the banner, progress lines and the timing table.
    """

    def __init__(self, particles, parameters, output_dir=None, physics=None, box_size=None,
                 verbose=True, source="<arrays>", flag_entropy=0):
        self.particles = particles
        self.flag_entropy = int(flag_entropy)
        self.parameters = parameters
        self.units = UnitSystem.from_parameters(parameters)
        self.physics = resolve_physics(particles, parameters, physics)
        self.periodic = bool(parameters["InitialConditions"]["periodic"])
        if self.periodic and box_size is None:
            raise ParameterError(f"{source}: InitialConditions:periodic is set but the IC has "
                                 f"no BoxSize")
        self.box_size = None if box_size is None else \
            np.broadcast_to(np.asarray(box_size, float), (3,)).copy()
        if self.periodic:
            # documented fix-up: particles outside the periodic box are wrapped into it
            wrap_into_box(particles.Coordinates, self.box_size)
        self.source = source
        check_gas(particles, source, self.flag_entropy)
        self.verbose = verbose
        self.output_dir = None if output_dir is None else Path(output_dir)
        self.stages = self._build_stages()
        integration = parameters["TimeIntegration"]
        self.time_begin = float(integration["time_begin"])
        self.time_end = float(integration["time_end"])
        self.timers = Timers()
        self.step_count = 0
        self.started = False
        self.energy_initial = None
        self.energy_error = 0.0
        self._last_progress = -np.inf
        self._stop_requested = None
        self.stopped = False
        self.restarts_enabled = bool(parameters["Restarts"]["enable"])

    # --- construction -------------------------------------------------------------------
    @classmethod
    def from_ic(cls, path, parameter_file=None, overrides=(), output_dir=None, **kwargs):
        """Read an IC file; parameters from its ``/Parameters``, a YAML file and overrides."""
        ic = read_ic(path)
        layers = [(ic.parameters, f"{path}:/Parameters")]
        if parameter_file is not None:
            layers.append((read_parameter_file(parameter_file), str(parameter_file)))
        layers += [(parse_override(text), f"-P {text}") for text in overrides]
        parameters = resolve_parameters(*layers)
        units = UnitSystem.from_parameters(parameters)
        if ic.units is not None:
            ic.convert_to(units)
        if ic.time and parameters["TimeIntegration"]["time_begin"] == 0.0:
            parameters["TimeIntegration"]["time_begin"] = float(ic.time)
        physics = {k: v for k, v in ic.physics.items() if k in PHYSICS_SWITCHES}
        physics.update(kwargs.pop("physics", None) or {})
        if physics.get("gravity") != "off":
            assign_softening(ic.particles, parameters, str(path))
        return cls(ic.particles, parameters, output_dir=output_dir, box_size=ic.box_size,
                   source=str(path), physics=physics, flag_entropy=ic.flag_entropy, **kwargs)

    @classmethod
    def from_arrays(cls, positions, velocities, masses, softening, G=1.0, parameters=None,
                    output_dir=None, **kwargs):
        """Dark-matter particles from arrays, in units with the given G (default N-body units).

        ``parameters`` is a partial tree, e.g. ``{"TimeIntegration": {"time_end": 2.0}}``.
        """
        particles = Particles.from_arrays(positions, velocities, masses, softening=softening)
        unit_layer = {"InternalUnitSystem": {"UnitLength_in_cgs": 1.0, "UnitMass_in_cgs": 1.0,
                                             "UnitVelocity_in_cgs": 1.0},
                      "PhysicalConstants": {"G": G}}
        resolved = resolve_parameters((unit_layer, "from_arrays"),
                                      (parameters or {}, "parameters"))
        if not np.all(particles.Softening > 0):
            raise ParameterError("softening must be positive for every particle")
        return cls(particles, resolved, output_dir=output_dir, **kwargs)

    def _build_stages(self):
        stages = []
        if self.physics["gravity"] != "off":
            stages.append(GravityStage(self.parameters, self.units.G))
        if self.physics["hydro"] != "off":
            stages.append(HydroStage(self.parameters, self.box_size if self.periodic else None))
        return stages

    @property
    def has_gravity(self) -> bool:
        return self.physics["gravity"] != "off"

    @property
    def hydro(self):
        """The SPH stage, or None for a scene without gas."""
        return next((s for s in self.stages if s.name == "hydro"), None)

    # --- the algorithm ------------------------------------------------------------------
    def start(self):
        """Forces on every particle, first outputs, first bins and the first half kick."""
        if self.started:
            return
        self.started = True
        with self.timers("io"):
            self._prepare_outputs()
            self.print_banner()
        everyone = np.arange(self.particles.n)
        if self.hydro is not None:
            self.initialise_gas()
        self.compute_forces(everyone)
        with self.timers("statistics"):
            self.energy_initial = conserved_quantities(
                self.particles, with_gravity=self.has_gravity)["E_total"]
        self.write_outputs()
        self.assign_time_bins(everyone)
        self.kick_half(everyone)

    def step(self):
        """One step of the block-step KDK leapfrog; returns the active particle indices."""
        self.start()
        self.step_count += 1
        with self.timers("timeline"):
            ti_next = self.timeline.next_tick()
        self.drift_to(ti_next)
        with self.timers("timeline"):
            active = self.timeline.active_at(ti_next)
        self.compute_forces(active)
        with self.timers("run guards"):
            self.check_state(active)
        self.kick_half(active)
        if self.timeline.at_segment_end:
            self.write_outputs()
            if not self.timeline.finished:
                self.timeline.start_next_segment()
        if not self.timeline.finished:
            self.assign_time_bins(active)
            self.kick_half(active)
        with self.timers("io"):
            self.log_step(active)
        with self.timers("run guards"):
            self.check_state(active)
        return active

    def run(self, t_end=None):
        """Run to ``t_end`` (default ``TimeIntegration:time_end``), print the timing table."""
        if t_end is not None:
            if self.started:
                raise RunError("run(t_end) sets the end time before the run starts; call run() "
                               "to continue a started run")
            self.time_end = float(t_end)
            self.parameters["TimeIntegration"]["time_end"] = self.time_end
        try:
            self.start()
        except RunError as error:
            error.args = (f"{error.args[0]}; this happened before the first step, so the "
                          f"initial conditions ({self.source}) are the last good state",)
            raise
        previous_handlers = self._install_stop_signals()
        last_restart = wallclock.perf_counter()
        restart_seconds = 60.0 * float(self.parameters["Restarts"]["delta_minutes"])
        try:
            while not self.timeline.finished:
                with self.timers("run guards"):
                    self._remember_good_state()
                try:
                    self.step()
                except RunError as error:
                    self._save_last_good_state(error)
                    raise
                with self.timers("io"):
                    stop = self._stop_requested or self._stop_file_present()
                due = (self.restarts_enabled
                       and wallclock.perf_counter() - last_restart >= restart_seconds)
                if (stop or due) and self.output_dir is not None and \
                        not self.timeline.finished:
                    with self.timers("io"):
                        self.write_restart()
                    last_restart = wallclock.perf_counter()
                if stop:
                    if self.verbose:
                        print(f"stopped at step {self.step_count}, t = {self.time:.10g} "
                              f"({self._stop_reason()}); resume with galsph run --restart",
                              flush=True)
                    self.stopped = True
                    break
        finally:
            self._restore_signals(previous_handlers)
        if self.verbose and not self.stopped:
            print(f"done: {self.step_count} steps to t = {self.time:.6g} in "
                  f"{self.timers.elapsed:.2f} s; |dE/E0| = {self.energy_error:.3e}")
        if self.verbose:
            print(self.timers.table())
        self._write_timers()
        return self

    # --- the verbs of a step ------------------------------------------------------------
    def drift_to(self, ti):
        """Drift every particle to tick ``ti``."""
        with self.timers("drift"):
            dt = self.timeline.advance_to(ti)
            p = self.particles
            drift(p.Coordinates, p.Velocities, dt)
            if self.periodic:
                wrap_into_box(p.Coordinates, self.box_size)
            if p.n_gas:
                # predicted density and h of the gas (exact for homologous flow, GADGET-2);
                # the active particles get theirs recomputed in the density pass
                expansion = np.exp(p.VelocityDivergence * dt)
                p.Density /= expansion
                p.SmoothingLength *= np.cbrt(expansion)

    def compute_forces(self, active):
        """Every stage's forces on the active particles (one shared tree)."""
        p = self.particles
        with self.timers("force setup"):
            acc_old = np.sqrt(np.einsum("ij,ij->i", p.Acceleration[active],
                                        p.Acceleration[active]))
        if self.hydro is not None:
            # before the accelerations are reset: the prediction uses last step's a and dA/dt
            with self.timers("prediction"):
                velocities, entropy = self.predict_gas()
        with self.timers("force setup"):
            p.Acceleration[active] = 0.0
        tree = self.tree = self.build_tree()
        for stage in self.stages:
            if stage.name == "hydro":
                stage.compute(p, tree, active, self.timers, velocities, entropy, self.time)
            else:
                stage.compute(p, tree, active, self.timers, acc_old)

    def initialise_gas(self):
        """First density pass of all gas; the entropy A from the IC's u (unless it gave A)."""
        p = self.particles
        self.hydro.initialise_state(p, self.time)
        self.hydro.compute_density(p, self.build_tree(), np.arange(p.n_gas), self.timers,
                                   p.Velocities)
        if not self.flag_entropy:
            p.Entropy[:] = self.hydro.entropy_from_internal_energy(p)
        p.InternalEnergy[:] = self.hydro.internal_energy(p)

    def predict_gas(self):
        """Velocities and entropies at the current time, for the SPH passes.

        The leapfrog stores v and A at the middle of each particle's step; the state at time t
        is v + a (t - t_mid) (and the same for A), exact at the end of a step.
        """
        p = self.particles
        offset = self.timeline.time_since_mid_step()
        velocities = p.Velocities + p.Acceleration * offset[:, None]
        entropy = p.Entropy + p.EntropyRate * offset[: p.n_gas]
        return velocities, entropy

    def build_tree(self):
        """One octree over all particles, shared by every stage (DESIGN §1)."""
        with self.timers("tree build"):
            p = self.particles
            return build_tree(p.Coordinates, p.Masses, p.Softening,
                              leaf_size=int(self.parameters["Gravity"]["leaf_size"]))

    def kick_half(self, active):
        """Half a kick with each active particle's current step."""
        with self.timers("kick"):
            dt_half = 0.5 * self.timeline.step_length(active)
            kick(self.particles.Velocities, self.particles.Acceleration, active, dt_half)
            if self.hydro is not None:
                gas = active < self.particles.n_gas
                kick_scalar(self.particles.Entropy, self.particles.EntropyRate, active[gas],
                            dt_half[gas])

    def assign_time_bins(self, active):
        """New power-of-two bins from the strictest criterion of all stages, then the limiter."""
        with self.timers("time bins"):
            wanted = np.full(len(active), np.inf)
            for stage in self.stages:
                wanted = np.minimum(wanted, stage.timestep(self.particles, active))
            self.timeline.assign_bins(active, wanted, ids=self.particles.ParticleIDs)
        if self.hydro is not None and self.parameters["TimeIntegration"]["limiter"]:
            self.limit_time_bins(active)

    def limit_time_bins(self, active):
        """Saitoh & Makino (2009): no gas bin more than 2 levels above a neighbour's.

        The active gas just got its bins: those are capped at (smallest neighbour bin + 2);
        inactive gas whose neighbours now sit more than 2 levels below is woken up: its step
        ends at the next tick that fits the allowed bin, and the half kick it received for
        the longer step is corrected (velocity and entropy), so the kicks still add up to
        exactly its step length.
        """
        from galsph.sph.limiter import min_neighbour_bin

        p, line = self.particles, self.timeline
        with self.timers("time-step limiter"):
            box = self.box_size if self.periodic else None
            active_gas = active[active < p.n_gas]
            if not active_gas.size:
                return
            is_active = np.zeros(p.n_gas, bool)
            is_active[active_gas] = True
            bins = line.time_bin[: p.n_gas]  # a view: it follows every change below
            # the active gas: capped by the smallest bin among all its neighbours. Only a
            # particle more than LIMITER_LEVELS above the smallest gas bin can be capped, so
            # only those are searched (the same result, most steps without a walk)
            capped = active_gas[bins[active_gas] > bins.min() + LIMITER_LEVELS]
            if capped.size:
                limit = min_neighbour_bin(self.tree, p.SmoothingLength, bins, p.n_gas, box,
                                          targets=capped) + LIMITER_LEVELS
                line.limit_bins(capped, limit[capped])
            # everybody else: woken by a neighbour on a much shorter step. Only particles whose
            # bin changed can break the rule, so only they are searched as neighbours: first the
            # active ones, then (a cascade) those just woken, until nobody else wakes up; and
            # only particles more than LIMITER_LEVELS above the smallest changed bin can wake
            changed = is_active
            while True:
                targets = np.flatnonzero(~is_active & (bins > bins[changed].min()
                                                       + LIMITER_LEVELS))
                if not targets.size:
                    break
                limit = min_neighbour_bin(self.tree, p.SmoothingLength, bins, p.n_gas, box,
                                          targets=targets, candidates=changed) + LIMITER_LEVELS
                woken = targets[bins[targets] > limit[targets]]
                if not woken.size:
                    break
                change = line.wake_up(woken, limit[woken])
                p.Velocities[woken] += 0.5 * change[:, None] * p.Acceleration[woken]
                p.Entropy[woken] += 0.5 * change * p.EntropyRate[woken]
                self.timers.add_count("limiter wake-ups", woken.size)
                changed = np.zeros(p.n_gas, bool)
                changed[woken] = True

    def check_state(self, active):
        """Run guard: stop with a diagnosis on NaN/inf or non-positive gas quantities.

        Checked after every step: positions and velocities of all particles, accelerations of
        the active ones, entropy, density and smoothing length of the gas; and, where
        ``Statistics: energy_error_alarm`` is set, the energy error at synchronisation points.
        """
        p = self.particles
        checks = [("Coordinates", p.Coordinates, None), ("Velocities", p.Velocities, None),
                  ("Acceleration", p.Acceleration[active], active)]
        if p.n_gas:
            checks += [(name, getattr(p, name), None)
                       for name in ("Entropy", "Density", "SmoothingLength")]
        for name, values, index in checks:
            bad = ~np.isfinite(values)
            if values.ndim == 2:
                bad = bad.any(axis=1)
            if name in ("Entropy", "Density", "SmoothingLength"):
                bad |= ~(values > 0)
            if np.any(bad):
                where = np.flatnonzero(bad)
                i = where[0] if index is None else index[where[0]]
                value = getattr(p, name)[i]
                raise RunError(f"run guard at step {self.step_count}, t = {self.time:.10g}: "
                               f"{name} of particle ID {int(p.ParticleIDs[i])} (index {i}) is "
                               f"{value}" + (f" ({where.size - 1} more particles)"
                                             if where.size > 1 else ""))
        alarm = self.parameters["Statistics"]["energy_error_alarm"]
        if alarm is not None and self.energy_error > alarm:
            raise RunError(f"run guard at step {self.step_count}, t = {self.time:.10g}: energy "
                           f"error |dE/E0| = {self.energy_error:.3e} exceeds "
                           f"Statistics:energy_error_alarm = {alarm:g}")

    def _remember_good_state(self):
        """Keep a copy of the state a step starts from (what a failing step falls back to)."""
        if self.output_dir is None:
            return
        line = self.timeline
        self._good_state = (self.particles.copy(), line.state(), self.step_count,
                            self.snapshot_index, self._next_snapshot, self._next_statistics,
                            self.energy_error)

    def _save_last_good_state(self, error):
        """Write a snapshot and a restart file of the last good state; say where they are."""
        state = getattr(self, "_good_state", None)
        if state is None:
            return
        particles, line_state, self.step_count, self.snapshot_index, self._next_snapshot, \
            self._next_statistics, self.energy_error = state
        self.particles = particles
        line = self.timeline
        for name, value in line_state.items():
            if isinstance(value, np.ndarray):
                getattr(line, name)[:] = value
            else:
                setattr(line, name, value)
        basename = self.parameters["Snapshots"]["basename"]
        snapshot = self.output_dir / f"{basename}_last_good.hdf5"
        self.save(snapshot)
        restart = self.write_restart()
        error.args = (f"{error.args[0]}; the last good state (step {self.step_count}, t = "
                      f"{self.time:.10g}) is in {snapshot} and {restart}",)

    # --- outputs ------------------------------------------------------------------------
    def _prepare_outputs(self, resume_step=None):
        """Output times, the timeline and the log files (kept up to ``resume_step`` on resume)."""
        p = self.parameters
        self.snapshot_times = output_times(p["Snapshots"]["time_first"],
                                           p["Snapshots"]["delta_time"],
                                           self.time_begin, self.time_end)
        stats_delta = p["Statistics"]["delta_time"]
        if stats_delta is None:
            stats_delta = p["Snapshots"]["delta_time"]
        self.statistics_times = output_times(self.time_begin, stats_delta, self.time_begin,
                                             self.time_end)
        sync = synchronisation_points(self.time_begin, self.time_end, self.snapshot_times,
                                      self.statistics_times)
        integration = p["TimeIntegration"]
        self.timeline = Timeline(sync, self.time_begin, self.particles.n,
                                 max_bins=integration["max_bins"], dt_min=integration["dt_min"],
                                 dt_max=integration["dt_max"])
        self.snapshot_index = 0
        self._next_snapshot = 0
        self._next_statistics = 0
        if self.output_dir is None:
            return
        self.output_dir.mkdir(parents=True, exist_ok=True)
        if resume_step is not None:
            _truncate_log(self.output_dir / "statistics.txt", resume_step)
            _truncate_log(self.output_dir / "timesteps.txt", resume_step)
            return
        write_parameter_file(p, self.output_dir / "used_parameters.yml")
        with open(self.output_dir / "statistics.txt", "w") as handle:
            handle.write(table_header(STATISTICS_COLUMNS, STATISTICS_UNITS,
                                      f"galsph statistics of {self.source}; "
                                      + self.units.describe()))
        with open(self.output_dir / "timesteps.txt", "w") as handle:
            handle.write(table_header(TIMESTEP_COLUMNS, TIMESTEP_UNITS,
                                      f"galsph time steps of {self.source}"))

    @property
    def time(self) -> float:
        return self.timeline.time if self.started else self.time_begin

    def _due(self, times, index):
        span = self.time_end - self.time_begin
        return index < len(times) and abs(times[index] - self.time) <= 1e-9 * span

    def write_outputs(self):
        """Statistics row and snapshot if one is due at this synchronisation point."""
        with self.timers("statistics"):
            if self.hydro is not None:
                self.particles.InternalEnergy[:] = self.hydro.internal_energy(self.particles)
            quantities = conserved_quantities(self.particles, with_gravity=self.has_gravity)
            self.energy_error = abs(quantities["E_total"] - self.energy_initial) / \
                max(abs(self.energy_initial), 1e-300)
        if self._due(self.statistics_times, self._next_statistics):
            self._next_statistics += 1
            if self.output_dir is not None:
                with self.timers("io"):
                    row = {"step": self.step_count, "time": self.time, "a": 1.0,
                           "wallclock_s": self.timers.elapsed, **quantities}
                    with open(self.output_dir / "statistics.txt", "a") as handle:
                        handle.write(" ".join(
                            f"{row[c]:d}" if c == "step" else f"{row[c]:.12e}"
                            for c in STATISTICS_COLUMNS) + "\n")
        while self._due(self.snapshot_times, self._next_snapshot):
            self._next_snapshot += 1
            if self.output_dir is not None:
                basename = self.parameters["Snapshots"]["basename"]
                self.save(self.output_dir / f"{basename}_{self.snapshot_index:04d}.hdf5")
            self.snapshot_index += 1

    def log_step(self, active):
        n_gas = int(np.count_nonzero(active < self.particles.n_gas))
        bins = self.timeline.time_bin
        dt = float(self.timeline.dt_of_bin(bins.min())) if not self.timeline.finished else 0.0
        if self.output_dir is not None:
            with open(self.output_dir / "timesteps.txt", "a") as handle:
                handle.write(f"{self.step_count:d} {self.time:.12e} {dt:.6e} {bins.min():d} "
                             f"{bins.max():d} {n_gas:d} {len(active) - n_gas:d} "
                             f"{1e3 * self.timers.elapsed:.3f}\n")
        now = wallclock.perf_counter()
        if self.verbose and sys.stdout.isatty():
            self._update_progress_bar(active, dt)
        elif self.verbose and (now - self._last_progress >= 1.0 or self.timeline.finished):
            self._last_progress = now
            elapsed = self.timers.elapsed
            done = (self.time - self.time_begin) / (self.time_end - self.time_begin)
            eta = elapsed * (1 - done) / done if done > 0 else float("nan")
            print(f"step {self.step_count:7d}  t = {self.time:.6g}  dt = {dt:.3e}  active "
                  f"{len(active):7d}/{self.particles.n}  |dE/E0| = {self.energy_error:.2e}  "
                  f"wall {elapsed:8.1f} s  ETA {eta:7.1f} s", flush=True)

    def _update_progress_bar(self, active, dt):
        """On a terminal: a tqdm bar over simulated time, with ETA (logs get the text line)."""
        from tqdm import tqdm

        span = self.time_end - self.time_begin
        if getattr(self, "_progress_bar", None) is None:
            self._progress_bar = tqdm(total=span, unit="time", unit_scale=False,
                                      bar_format="{l_bar}{bar}| t {n:.4g}/{total:.4g} "
                                                 "[{elapsed}<{remaining}{postfix}]")
        bar = self._progress_bar
        bar.update((self.time - self.time_begin) - bar.n)
        bar.set_postfix_str(f"step {self.step_count}, dt {dt:.2e}, active {len(active)}, "
                            f"|dE/E0| {self.energy_error:.1e}", refresh=False)
        if self.timeline.finished:
            bar.close()
            self._progress_bar = None

    def print_banner(self):
        if not self.verbose:
            return
        switches = ", ".join(f"{k} {v}" for k, v in self.physics.items())
        print(f"galsph: {self.source}: {self.particles.n_gas} gas, {self.particles.n_dm} dark "
              f"matter particles; t = {self.time_begin:g} -> {self.time_end:g}")
        print(self.units.describe())
        print(f"physics: {switches}; stages: {', '.join(s.name for s in self.stages) or 'none'}")
        print(f"outputs: {len(self.snapshot_times)} snapshots, {len(self.statistics_times)} "
              f"statistics rows -> {self.output_dir if self.output_dir else '(none)'}")
        sys.stdout.flush()

    def _write_timers(self):
        if self.output_dir is not None:
            with open(self.output_dir / "timers.txt", "w") as handle:
                handle.write(self.timers.table() + "\n")

    def physics_record(self) -> dict:
        """The resolved choices written into every snapshot's ``/Parameters``."""
        record = dict(self.physics)
        for stage in self.stages:
            record.update(stage.record())
        record["integrator"] = "kdk_power_of_two_bins"
        return record

    # --- restarts and stopping ----------------------------------------------------------
    def _install_stop_signals(self):
        """SIGTERM/SIGINT finish the current step, write a restart file and stop."""
        if threading.current_thread() is not threading.main_thread():
            return {}
        def request_stop(number, frame):
            self._stop_requested = signal.Signals(number).name
        return {number: signal.signal(number, request_stop)
                for number in (signal.SIGTERM, signal.SIGINT)}

    @staticmethod
    def _restore_signals(previous):
        for number, handler in previous.items():
            signal.signal(number, handler)

    def _stop_file_present(self) -> bool:
        return self.output_dir is not None and (self.output_dir / "stop").exists()

    def _stop_reason(self) -> str:
        return f"signal {self._stop_requested}" if self._stop_requested else "stop file"

    def write_restart(self):
        """The full state into ``OUTDIR/restart/restart.hdf5`` (atomic, previous kept)."""
        line = self.timeline
        scalars = {"segment": line.segment, "segment_begin": line.segment_begin,
                   "ti_current": line.ti_current, "step_count": self.step_count,
                   "snapshot_index": self.snapshot_index,
                   "next_snapshot": self._next_snapshot,
                   "next_statistics": self._next_statistics,
                   "energy_initial": self.energy_initial, "energy_error": self.energy_error,
                   "wallclock_s": self.timers.elapsed, "parameters": self.parameters,
                   "physics": self.physics, "source": self.source,
                   "flag_entropy": self.flag_entropy,
                   "box_size": None if self.box_size is None else self.box_size.tolist()}
        with self.timers("io"):
            path = write_restart(self.output_dir, self.particles,
                                 {"time_bin": line.time_bin, "ti_begin": line.ti_begin,
                                  "ti_end": line.ti_end},
                                 scalars)
        if self.verbose:
            print(f"restart file written: {path} (step {self.step_count})", flush=True)
        return path

    @classmethod
    def from_restart(cls, output_dir, **kwargs):
        """Resume the run whose restart file is in ``OUTDIR/restart/`` (bit-identical)."""
        path = restart_path(output_dir)
        if not path.exists():
            raise FileNotFoundError(f"no restart file {path}: run without --restart first "
                                    f"(with Restarts:enable:1, or stop it by signal or a "
                                    f"'stop' file)")
        particles, arrays, scalars = read_restart(path)
        sim = cls(particles, scalars["parameters"], output_dir=output_dir,
                  physics=scalars["physics"], box_size=scalars["box_size"],
                  source=scalars["source"], flag_entropy=scalars["flag_entropy"], **kwargs)
        sim.started = True
        sim._prepare_outputs(resume_step=scalars["step_count"])
        line = sim.timeline
        line.segment = scalars["segment"]
        line.segment_begin = scalars["segment_begin"]
        line.ti_current = scalars["ti_current"]
        line.time_bin[:] = arrays["time_bin"]
        line.ti_begin[:] = arrays["ti_begin"]
        line.ti_end[:] = arrays["ti_end"]
        sim.step_count = scalars["step_count"]
        sim.snapshot_index = scalars["snapshot_index"]
        sim._next_snapshot = scalars["next_snapshot"]
        sim._next_statistics = scalars["next_statistics"]
        sim.energy_initial = scalars["energy_initial"]
        sim.energy_error = scalars["energy_error"]
        sim.timers.started -= scalars["wallclock_s"]
        if sim.output_dir is not None:
            (sim.output_dir / "stop").unlink(missing_ok=True)
        if sim.verbose:
            print(f"galsph: resumed {sim.source} from {path} at step {sim.step_count}, "
                  f"t = {sim.time:.10g}", flush=True)
        return sim

    # --- inspection ---------------------------------------------------------------------
    def energy(self) -> dict:
        """Kinetic, thermal, potential and total energy now (exact at synchronisation points)."""
        return conserved_quantities(self.particles, with_gravity=self.has_gravity)

    def save(self, path):
        """Write the current state as a snapshot (atomically)."""
        with self.timers("io"):
            write_snapshot(os.fspath(path), self.particles, time=self.time, units=self.units,
                           parameters=self.parameters, physics=self.physics_record(),
                           box_size=self.box_size if self.periodic else None,
                           flag_entropy=0, extra_header=self.timers.header_attributes())


def _truncate_log(path, last_step):
    """Keep a log's header and its rows up to ``last_step`` (a resumed run rewrites the rest)."""
    if not path.exists():
        return
    kept = []
    with open(path) as handle:
        for line in handle:
            if line.startswith("#") or int(line.split()[0]) <= last_step:
                kept.append(line)
    with open(path, "w") as handle:
        handle.writelines(kept)
