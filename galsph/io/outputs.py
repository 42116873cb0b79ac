"""A run's outputs: the schedule of snapshots and statistics rows, and the text logs.

Purpose
-------
DESIGN §3.2: snapshots ``OUTDIR/<basename>_NNNN.hdf5`` at ``Snapshots: time_first`` and every
``delta_time`` after (or at the start and the end), ``statistics.txt`` rows every
``Statistics: delta_time`` (default: the snapshot interval), one ``timesteps.txt`` row per
step, ``timers.txt`` at the end and ``used_parameters.yml`` at the start. The output times are
synchronisation points of the timeline (every particle is synchronised there), so the
integrator asks :meth:`RunOutputs.sync_times` for them and, at each segment end,
:meth:`RunOutputs.statistics_due` / :meth:`RunOutputs.snapshots_due`.

A resumed run keeps its logs up to the restart's step and appends from there; an extended one
(a raised ``time_end``) keeps the output times it had up to its old end and adds the later
ones.

Parameters read: ``Snapshots: basename, time_first, delta_time``, ``Statistics: delta_time``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from galsph.config import write_parameter_file
from galsph.integrate.timeline import output_times, synchronisation_points
from galsph.statistics import (STATISTICS_COLUMNS, STATISTICS_UNITS, TIMESTEP_COLUMNS,
                               TIMESTEP_UNITS, table_header)


class RunOutputs:
    """Output times, counters and log files of one run (``output_dir`` None: no files)."""

    def __init__(self, parameters: dict, time_begin: float, time_end: float, output_dir=None,
                 previous_end=None, comoving=False):
        self.output_dir = None if output_dir is None else Path(output_dir)
        self.basename = parameters["Snapshots"]["basename"]
        self.time_begin, self.time_end = float(time_begin), float(time_end)
        self.comoving = bool(comoving)
        (snap_first, snap_delta), (stats_first, stats_delta) = output_schedule(
            parameters, self.time_begin, comoving)
        if parameters["Snapshots"].get("output_list_on"):
            listed = read_output_list(parameters["Snapshots"]["output_list"], comoving)
            span = 1e-12 * (self.time_end - self.time_begin)
            self.snapshot_times = listed[(listed >= self.time_begin - span)
                                         & (listed <= self.time_end + span)]
        else:
            self.snapshot_times = output_times(snap_first, snap_delta, self.time_begin,
                                               self.time_end)
        if comoving:
            # SWIFT and GADGET write a comoving run's last snapshot at a_end; a listed time
            # within rounding of it (a ratio chosen to land there) is that snapshot
            tolerance = 1e-12 * (self.time_end - self.time_begin)
            if self.snapshot_times.size and self.snapshot_times[-1] >= self.time_end - tolerance:
                self.snapshot_times[-1] = self.time_end
            else:
                self.snapshot_times = np.append(self.snapshot_times, self.time_end)
        self.statistics_times = output_times(stats_first, stats_delta, self.time_begin,
                                             self.time_end)
        self.previous_end = previous_end
        if previous_end is not None and previous_end < self.time_end:
            # an extended run keeps the outputs (and so the segments) it had up to its old end
            old = RunOutputs(parameters, time_begin, previous_end, comoving=comoving)
            self.snapshot_times = np.concatenate(
                (old.snapshot_times, self.snapshot_times[self.snapshot_times > previous_end]))
            self.statistics_times = np.concatenate(
                (old.statistics_times,
                 self.statistics_times[self.statistics_times > previous_end]))
        self.snapshot_index = 0
        self.next_snapshot = 0
        self.next_statistics = 0

    # --- the schedule -------------------------------------------------------------------
    def sync_times(self):
        """Segment ends of the timeline: every output time and ``time_end``."""
        extra = [] if self.previous_end is None else [self.previous_end]
        return synchronisation_points(self.time_begin, self.time_end, self.snapshot_times,
                                      self.statistics_times, extra)

    def _due(self, times, index, time) -> bool:
        span = self.time_end - self.time_begin
        return index < len(times) and abs(times[index] - time) <= 1e-9 * span

    def statistics_due(self, time) -> bool:
        """Whether a statistics row is due at ``time`` (and count it)."""
        due = self._due(self.statistics_times, self.next_statistics, time)
        self.next_statistics += int(due)
        return due

    def snapshots_due(self, time) -> list:
        """Paths of the snapshots due at ``time`` (counted; empty without an output dir)."""
        paths = []
        while self._due(self.snapshot_times, self.next_snapshot, time):
            self.next_snapshot += 1
            if self.output_dir is not None:
                paths.append(self.output_dir / f"{self.basename}_{self.snapshot_index:04d}.hdf5")
            self.snapshot_index += 1
        return paths

    def counters(self) -> dict:
        return {"snapshot_index": self.snapshot_index, "next_snapshot": self.next_snapshot,
                "next_statistics": self.next_statistics}

    def set_counters(self, counters: dict) -> None:
        self.snapshot_index = int(counters["snapshot_index"])
        self.next_snapshot = int(counters["next_snapshot"])
        self.next_statistics = int(counters["next_statistics"])

    def banner(self, sim) -> str:
        """What a run prints at its start: particles, times, units, physics, outputs."""
        switches = ", ".join(f"{k} {v}" for k, v in sim.physics.items())
        return (f"galsph: {sim.source}: {sim.particles.n_gas} gas, {sim.particles.n_dm} dark "
                f"matter particles; t = {sim.time_begin:g} -> {sim.time_end:g}\n"
                f"{sim.units.describe()}\nphysics: {switches}; stages: "
                f"{', '.join(s.name for s in sim.stages) or 'none'}\noutputs: "
                f"{len(self.snapshot_times)} snapshots, {len(self.statistics_times)} "
                f"statistics rows -> {self.output_dir if self.output_dir else '(none)'}")

    # --- the files ----------------------------------------------------------------------
    def open_logs(self, parameters: dict, source: str, units_text: str, resume_step=None):
        """Create the output directory and the logs (on resume: keep rows <= resume_step)."""
        if self.output_dir is None:
            return
        self.output_dir.mkdir(parents=True, exist_ok=True)
        if resume_step is not None:
            truncate_log(self.output_dir / "statistics.txt", resume_step)
            truncate_log(self.output_dir / "timesteps.txt", resume_step)
            return
        write_parameter_file(parameters, self.output_dir / "used_parameters.yml")
        with open(self.output_dir / "statistics.txt", "w") as handle:
            handle.write(table_header(STATISTICS_COLUMNS, STATISTICS_UNITS,
                                      f"galsph statistics of {source}; {units_text}"))
        with open(self.output_dir / "timesteps.txt", "w") as handle:
            handle.write(table_header(TIMESTEP_COLUMNS, TIMESTEP_UNITS,
                                      f"galsph time steps of {source}"))

    def write_statistics(self, sim, quantities: dict) -> None:
        """A ``statistics.txt`` row of ``quantities`` if one is due now."""
        if not self.statistics_due(sim.tau) or self.output_dir is None:
            return
        row = {"step": sim.step_count, "time": sim.time, "a": sim.scale_factor,
               "wallclock_s": sim.timers.elapsed, **quantities}
        with open(self.output_dir / "statistics.txt", "a") as handle:
            handle.write(" ".join(f"{row[c]:d}" if c == "step" else f"{row[c]:.12e}"
                                  for c in STATISTICS_COLUMNS) + "\n")

    def write_timestep(self, sim, active) -> float:
        """The ``timesteps.txt`` row of the step just done; returns the smallest step now."""
        line = sim.timeline
        bins = line.time_bin
        dt = 0.0 if line.finished else float(line.dt_of_bin(bins.min()))
        if self.output_dir is not None:
            n_gas = int(np.count_nonzero(active < sim.particles.n_gas))
            with open(self.output_dir / "timesteps.txt", "a") as handle:
                handle.write(f"{sim.step_count:d} {sim.time:.12e} {dt:.6e} {bins.min():d} "
                             f"{bins.max():d} {n_gas:d} {len(active) - n_gas:d} "
                             f"{1e3 * sim.timers.elapsed:.3f}\n")
        return dt

    def write_timers(self, table: str) -> None:
        if self.output_dir is not None:
            with open(self.output_dir / "timers.txt", "w") as handle:
                handle.write(table + "\n")


OUTPUT_LIST_KINDS = {"time": False, "scale factor": True, "redshift": True}
"""The header of a SWIFT output list, and whether it belongs to a comoving run."""


def read_output_list(path, comoving: bool) -> np.ndarray:
    """The sorted output times of a SWIFT-format list, in the timeline's variable (time, or
    ln a in a comoving run); errors name the file and the line."""
    if path is None:
        raise ValueError("Snapshots:output_list_on is 1 but Snapshots:output_list names no file")
    try:
        with open(path) as handle:
            lines = [line.strip() for line in handle if line.strip()]
    except OSError as error:
        raise ValueError(f"Snapshots:output_list: cannot read {path}: {error}") from None
    kind = lines[0].lstrip("#").strip().lower() if lines and lines[0].startswith("#") else None
    if kind not in OUTPUT_LIST_KINDS or OUTPUT_LIST_KINDS[kind] != comoving:
        allowed = ", ".join(f"'# {k.title()}'" for k, c in OUTPUT_LIST_KINDS.items()
                            if c == comoving)
        raise ValueError(f"{path}: line 1 must be the header {allowed} in a "
                         f"{'comoving' if comoving else 'non-comoving'} run, got "
                         f"{lines[0] if lines else 'an empty file'!r}")
    values = []
    for number, line in enumerate(lines[1:], start=2):
        try:
            values.append(float(line.split(",")[0]))
        except ValueError:
            raise ValueError(f"{path}: line {number} is not a number: {line!r}") from None
    values = np.array(values)
    if kind == "scale factor":
        values = np.log(values)
    elif kind == "redshift":
        values = -np.log1p(values)
    return np.sort(values)


def output_schedule(parameters: dict, tau_begin: float, comoving: bool):
    """((first, delta), (first, delta)) of the snapshots and the statistics rows, in the
    timeline's variable: times, or in a comoving run ln a from SWIFT's ``scale_factor_first``
    (default a_begin) and ``delta_time`` read as a ratio of scale factors."""
    snapshots, statistics = parameters["Snapshots"], parameters["Statistics"]
    stats_delta = statistics["delta_time"]
    if stats_delta is None:
        stats_delta = snapshots["delta_time"]
    if not comoving:
        return (snapshots["time_first"], snapshots["delta_time"]), (tau_begin, stats_delta)
    schedule = []
    for section, values, delta in (("Snapshots", snapshots, snapshots["delta_time"]),
                                   ("Statistics", statistics, stats_delta)):
        first = values["scale_factor_first"]
        first = tau_begin if first is None else float(np.log(first))
        if delta is not None and not delta > 1.0:
            raise ValueError(f"{section}:delta_time = {delta!r}: in a comoving run it is the "
                             f"ratio of successive scale factors and must exceed 1")
        schedule.append((first, None if delta is None else float(np.log(delta))))
    return tuple(schedule)


def truncate_log(path, last_step):
    """Keep a log's header and its rows up to ``last_step`` (a resumed run rewrites the rest)."""
    path = Path(path)
    if not path.exists():
        return
    kept = []
    with open(path) as handle:
        for line in handle:
            if line.startswith("#") or int(line.split()[0]) <= last_step:
                kept.append(line)
    with open(path, "w") as handle:
        handle.writelines(kept)
