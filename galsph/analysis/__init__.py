"""Analysis: leaves that read snapshots and run outputs, never run simulations (DESIGN §1).

:mod:`galsph.analysis.profiles`
    Radial profiles of particle quantities, gas fields of a snapshot, the snapshot closest to a
    time in an output directory, and ``statistics.txt`` as a dict of columns.
:mod:`galsph.analysis.render`
    Kernel-smoothed projections of the gas onto a pixel grid (mass-conserving, numba).
:mod:`galsph.analysis.maps`
    Projected gas maps of a snapshot, and the display units, field of view, colour scales and
    atomic writes the other figures share.
:mod:`galsph.analysis.movie`
    A movie of a run's snapshots (GIF, or MP4 through ffmpeg).
:mod:`galsph.analysis.figures`
    Radial profiles over time and energy curves of a run.

The last three are imported on use: they load matplotlib.
"""

from galsph.analysis.profiles import (radial_profile, radial_velocity, read_gas,
                                      read_statistics, read_timesteps, snapshot_closest_to,
                                      snapshot_times)

__all__ = ["radial_profile", "radial_velocity", "read_gas", "read_statistics", "read_timesteps",
           "snapshot_closest_to", "snapshot_times"]
