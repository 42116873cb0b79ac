"""Run guards: stop a run that blows up with a diagnosis, and keep its last good state.

Purpose
-------
After every step :func:`check_state` looks for NaN/inf in positions, velocities and the active
particles' accelerations, and for non-positive (or non-finite) gas entropy, density and
smoothing length; where ``Statistics: energy_error_alarm`` is set, it also stops a run whose
energy error exceeds it. The error names the step, the time, the field and the particle (ID
and index).

:class:`StateBackup` keeps what a failing step falls back to: the fields a step changes
(positions, velocities, accelerations, the gas state) in buffers allocated once, copied in
place at the start of each step; masses, IDs, types and softenings never change during a run
and are not copied. The simulation writes the restored state as a snapshot and a restart
file, so nothing is lost.

Parameters read (by the simulation): ``Statistics: energy_error_alarm``.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import njit, prange

from galsph.errors import RunError
from galsph.tree.build import gather_rows

#: Fields no step changes (not backed up).
CONSTANT_FIELDS = ("Masses", "ParticleIDs", "PartType", "Softening")
POSITIVE_GAS_FIELDS = ("Entropy", "Density", "SmoothingLength")


@njit(cache=True, parallel=True)
def _all_good(values, positive, n_chunks):
    """Whether every entry of ``values`` ((n, k) float) is finite (and, with ``positive``,
    > 0): the guard's fast path, branch-free so it vectorises (v * 0 is NaN exactly for a
    non-finite v; a NaN also fails ``min > 0``), ~10x faster than :func:`_bad_rows`, which
    runs only when this finds a bad entry."""
    flat = values.reshape(-1)
    n = flat.shape[0]
    sums = np.zeros(n_chunks)
    smallest = np.full(n_chunks, np.inf)
    for chunk in prange(n_chunks):
        total = 0.0
        low = np.inf
        for i in range(chunk * n // n_chunks, (chunk + 1) * n // n_chunks):
            v = flat[i]
            total += v * 0.0
            low = min(low, v)
        sums[chunk] = total
        smallest[chunk] = low
    for chunk in range(n_chunks):
        if not sums[chunk] == 0.0:
            return False
        if positive and not smallest[chunk] > 0.0:
            return False
    return True


@njit(cache=True, parallel=True)
def _bad_rows(values, positive, n_chunks):
    """(first row index, number of rows) of ``values`` ((n, k) float) with a non-finite entry,
    or (with ``positive``) an entry that is not > 0; (-1, 0) when all are good. One parallel
    pass, no temporaries (the guard runs every step)."""
    n = values.shape[0]
    firsts = np.full(n_chunks, -1, dtype=np.int64)
    counts = np.zeros(n_chunks, dtype=np.int64)
    for chunk in prange(n_chunks):
        first = -1
        count = 0
        for i in range(chunk * n // n_chunks, (chunk + 1) * n // n_chunks):
            bad = False
            for k in range(values.shape[1]):
                v = values[i, k]
                if not np.isfinite(v) or (positive and not v > 0.0):
                    bad = True
            if bad:
                count += 1
                if first < 0:
                    first = i
        firsts[chunk] = first
        counts[chunk] = count
    for chunk in range(n_chunks):
        if firsts[chunk] >= 0:
            return firsts[chunk], counts.sum()
    return -1, 0


def check_state(particles, active, step: int, time: float, forces_only: bool = False) -> None:
    """RunError naming the first particle with a non-finite or non-positive state.

    ``forces_only``: just the active particles' accelerations (the integrator's check between
    the force computation and the kicks; the whole state is checked after the kicks)."""
    p = particles
    checks = [("Acceleration", gather_rows(p.Acceleration, active) if active.size < p.n
               else p.Acceleration, None if active.size == p.n else active)]
    if not forces_only:
        checks = [("Coordinates", p.Coordinates, None), ("Velocities", p.Velocities, None)] \
            + checks
        if p.n_gas:
            checks += [(name, getattr(p, name), None) for name in POSITIVE_GAS_FIELDS]
    for name, values, index in checks:
        rows = values.reshape(values.shape[0], -1)
        positive = name in POSITIVE_GAS_FIELDS
        n_chunks = max(1, min(rows.shape[0], 8 * numba.get_num_threads()))
        if _all_good(rows, positive, n_chunks):
            continue
        where, count = _bad_rows(rows, positive, n_chunks)
        if where >= 0:
            i = where if index is None else index[where]
            value = getattr(p, name)[i]
            raise RunError(f"run guard at step {step}, t = {time:.10g}: {name} of particle "
                           f"ID {int(p.ParticleIDs[i])} (index {i}) is {value}"
                           + (f" ({count - 1} more particles)" if count > 1 else ""))


def check_energy(energy_error: float, alarm, step: int, time: float) -> None:
    """RunError when ``|dE/E0|`` exceeds ``Statistics: energy_error_alarm`` (if set)."""
    if alarm is not None and energy_error > alarm:
        raise RunError(f"run guard at step {step}, t = {time:.10g}: energy error |dE/E0| = "
                       f"{energy_error:.3e} exceeds Statistics:energy_error_alarm = {alarm:g}")


class StateBackup:
    """The changing fields of the particles and the timeline, copied in place each step."""

    def __init__(self, particles):
        self.names = tuple(n for n in particles.field_names if n not in CONSTANT_FIELDS)
        self.arrays = {name: np.empty_like(getattr(particles, name)) for name in self.names}
        self.timeline = None
        self.counters = None

    def remember(self, particles, timeline, counters: dict) -> None:
        for name in self.names:
            np.copyto(self.arrays[name], getattr(particles, name))
        self.timeline = timeline.state()
        self.counters = dict(counters)

    def restore(self, particles, timeline) -> dict:
        """Put the remembered state back; returns the remembered counters."""
        for name in self.names:
            np.copyto(getattr(particles, name), self.arrays[name])
        timeline.restore(self.timeline)
        return self.counters


def keep_last_good_state(sim, error) -> None:
    """After a failed step: put the state before it back, write it as a snapshot and a restart
    file, and say where they are in the error's message (runs without an output dir: no-op)."""
    if sim.backup is None or sim.backup.counters is None:
        return
    counters = sim.backup.restore(sim.particles, sim.timeline)
    sim.step_count, sim.energy_error = counters["step_count"], counters["energy_error"]
    sim.outputs.set_counters(counters)
    snapshot = sim.output_dir / f"{sim.outputs.basename}_last_good.hdf5"
    sim.save(snapshot)
    restart = sim.write_restart()
    error.args = (f"{error.args[0]}; the last good state (step {sim.step_count}, t = "
                  f"{sim.time:.10g}) is in {snapshot} and {restart}",)
