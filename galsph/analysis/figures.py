"""Figures of a run over time: its radial profiles at several times and its energy curves.

Purpose
-------
- :func:`plot_profiles`: gas density, temperature, radial velocity and entropy against radius at
  several times (PNG).
- :func:`plot_energy`: energy components and the relative energy error of ``statistics.txt``
  against simulation time and against wall-clock time (PNG).

Units are shown as in :mod:`galsph.analysis.maps` (physical units: kpc, Msun/kpc^3, km/s, Gyr,
erg; else internal units, said so on the axes), and files are written atomically as there.

Parameters read
---------------
From each snapshot, those of :mod:`galsph.analysis.maps`. From ``OUTDIR/statistics.txt``: the
columns ``time``, ``E_kin``, ``E_thermal``, ``E_potential``, ``E_total``, ``wallclock_s``.

Dependencies
------------
matplotlib (:class:`matplotlib.figure.Figure` on the Agg canvas, no pyplot).
:mod:`galsph.analysis.maps`, :mod:`galsph.analysis.profiles`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.figure import Figure

from galsph.analysis.maps import (_centre_of_mass, _read_snapshot, _save_figure,
                                  _temperature_label, _time_text, snapshot_units, temperature)
from galsph.analysis.profiles import (DEFAULT_GAMMA, radial_profile, radial_velocity,
                                      read_statistics, snapshot_closest_to, snapshot_times)


PROFILE_SNAPSHOTS = 6
PROFILE_BINS = 25
STATISTICS_COLUMNS = ("time", "E_kin", "E_thermal", "E_potential", "E_total", "wallclock_s")
ENERGY_COMPONENTS = (("E_kin", "kinetic"), ("E_thermal", "thermal"),
                     ("E_potential", "potential"), ("E_total", "total"))


# --- radial profiles ----------------------------------------------------------------------------

def _profile_snapshots(outdir, times):
    found = snapshot_times(outdir)
    if not found:
        raise FileNotFoundError(f"{outdir}: no snapshot_*.hdf5 snapshots")
    if times is None:
        picks = np.unique(np.linspace(0, len(found) - 1, min(PROFILE_SNAPSHOTS, len(found)))
                          .round().astype(int))
        return [found[k][1] for k in picks]
    paths = []
    for time in times:
        path, _ = snapshot_closest_to(outdir, float(time))
        if path not in paths:
            paths.append(path)
    return paths


def _entropy(internal_energy, density, gamma, path):
    """A = (gamma - 1) u / rho^(gamma - 1); a ValueError naming the particle for rho <= 0."""
    bad = ~(density > 0)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(f"{path}: /PartType0/Density[{i}] = {density[i]!r} is not positive")
    return (gamma - 1.0) * internal_energy / density ** (gamma - 1.0)


def plot_profiles(outdir, output, times=None, centre=None) -> dict:
    """Radial profiles of the gas at several times, one PNG of four panels (log radius).

    Panels: SPH density (mass-weighted mean of ``Density`` in each bin), temperature (as in
    :func:`galsph.analysis.maps.plot_map`, mass-weighted), radial velocity about the centre in
    the gas centre-of-mass frame (:func:`galsph.analysis.profiles.radial_velocity`,
    mass-weighted) and the entropy function A = (gamma - 1) u / rho^(gamma - 1) (mass-weighted,
    internal units). The same :data:`PROFILE_BINS` logarithmic bins for all times, from the
    smallest 0.5 % to the largest 99.5 % radius quantile over the chosen snapshots; empty bins
    are left out.

    Parameters
    ----------
    outdir : str or os.PathLike
        A run's output directory.
    output : str or os.PathLike
        The image file; written atomically.
    times : sequence of float, optional
        Show the snapshots closest to these times. Default: up to 6 snapshots spread evenly
        (by index) over the run, first and last included.
    centre : array (3,), optional
        Centre of the profiles (internal length units). Default: each snapshot's gas centre
        of mass.

    Returns
    -------
    dict
        ``times``, ``paths``, ``radius`` (bin centres, display units) and per time a dict of
        ``density``, ``temperature``, ``radial_velocity``, ``entropy`` (display units) under
        ``profiles``.
    """
    snapshots = [_read_snapshot(path) for path in _profile_snapshots(outdir, times)]
    radii, centres = [], []
    for gas in snapshots:
        own_centre = (_centre_of_mass(gas["Coordinates"], gas["Masses"]) if centre is None
                      else np.asarray(centre, dtype=np.float64))
        centres.append(own_centre)
        radii.append(np.sqrt(np.sum((gas["Coordinates"] - own_centre) ** 2, axis=1)))
    inner = min(np.percentile(r[r > 0], 0.5) for r in radii)
    outer = max(np.percentile(r, 99.5) for r in radii)
    if not outer > inner:
        raise ValueError(f"plot_profiles: {outdir}: the gas has no radial extent to bin")
    bins = np.geomspace(inner, outer, PROFILE_BINS + 1)

    units = snapshots[0]["units"]
    panels = (("density", f"SPH density [{units['density_label']}]", "log"),
              ("temperature", _temperature_label(units), "log"),
              ("radial_velocity", f"$v_r$ [{units['velocity_label']}]", "linear"),
              ("entropy", r"$A = (\gamma - 1)\,u / \rho^{\gamma - 1}$ [internal units]", "log"))
    figure = Figure(figsize=(10, 7.5))
    axes = figure.subplots(2, 2, sharex=True).ravel()
    colours = colormaps["viridis"](np.linspace(0.0, 0.9, len(snapshots)))
    result = {"times": [], "paths": [], "radius": None, "profiles": []}
    for gas, own_centre, colour in zip(snapshots, centres, colours):
        gamma = gas.get("gamma", DEFAULT_GAMMA)
        own_units = gas["units"]
        quantities = {
            "density": gas["Density"] * own_units["density"],
            "temperature": temperature(gas["InternalEnergy"], gamma, own_units),
            "radial_velocity": radial_velocity(gas["Coordinates"], gas["Velocities"], own_centre,
                                               gas["Masses"]) * own_units["velocity"],
            "entropy": _entropy(gas["InternalEnergy"], gas["Density"], gamma, gas["path"]),
        }
        radius = None
        profiles = {}
        for name, values in quantities.items():
            profile = radial_profile(gas["Coordinates"], values, gas["Masses"], own_centre, bins)
            profiles[name] = profile["mean"]
            radius = profile["r_centre"] * own_units["length"]
        label = _time_text(gas["time"], own_units)
        for ax, (name, _, _) in zip(axes, panels):
            filled = np.isfinite(profiles[name])  # empty bins: joined over, not broken
            ax.plot(radius[filled], profiles[name][filled], "o-", color=colour, markersize=2.5,
                    linewidth=1.2, label=label)
        result["times"].append(gas["time"])
        result["paths"].append(Path(gas["path"]))
        result["profiles"].append(profiles)
        result["radius"] = radius
    for ax, (_, ylabel, yscale) in zip(axes, panels):
        ax.set_xscale("log")
        ax.set_yscale(yscale)
        ax.set_ylabel(ylabel)
        ax.grid(True, which="major", alpha=0.3)
    axes[2].axhline(0.0, color="0.5", linewidth=0.8)
    for ax in axes[2:]:
        ax.set_xlabel(f"r [{units['length_label']}]")
    axes[0].legend(fontsize=8)
    figure.suptitle(f"{Path(outdir).name}: gas radial profiles", fontsize=10)
    figure.tight_layout()
    _save_figure(figure, output)
    return result


# --- energies -------------------------------------------------------------------------------------

def plot_energy(outdir, output) -> dict:
    """Energy components and relative energy error of a run, one PNG of two columns.

    Left column (a): the energy components of ``OUTDIR/statistics.txt`` (kinetic, thermal,
    potential, total) and |E - E0| / |E0| (log axis) against simulation time; right column (b):
    the same against wall-clock time (``wallclock_s``). E0 is the first row's ``E_total``
    (the sum of the components' magnitudes when that is 0). Energies and times are shown in
    erg and Gyr when the run's first snapshot has physical units, else in internal units.

    Parameters
    ----------
    outdir : str or os.PathLike
        A run's output directory (or its ``statistics.txt``).
    output : str or os.PathLike
        The image file; written atomically.

    Returns
    -------
    dict
        ``time``, ``wallclock_s``, ``relative_error`` and the energy columns (internal units).

    Raises
    ------
    ValueError
        When ``statistics.txt`` has no rows or lacks a needed column (named).
    """
    statistics = read_statistics(outdir)
    source = Path(outdir) / "statistics.txt" if Path(outdir).is_dir() else Path(outdir)
    missing = [name for name in STATISTICS_COLUMNS if name not in statistics]
    if missing:
        raise ValueError(f"plot_energy: {source}: no column {', '.join(missing)}")
    if statistics["time"].size == 0:
        raise ValueError(f"plot_energy: {source}: no rows")
    run_dir = source.parent
    found = snapshot_times(run_dir)
    units = snapshot_units(found[0][1]) if found else {
        "physical": False, "time": 1.0, "energy": 1.0, "time_label": "internal units",
        "energy_label": "internal units"}
    e_total = statistics["E_total"]
    scale = abs(e_total[0])
    if scale == 0:
        scale = abs(statistics["E_kin"][0]) + abs(statistics["E_thermal"][0]) \
            + abs(statistics["E_potential"][0])
    relative = np.abs(e_total - e_total[0]) / (scale if scale > 0 else 1.0)
    shown_error = np.where(relative > 0, relative, np.nan)  # log axis: the exact 0 at t0 left out

    figure = Figure(figsize=(11, 6.5))
    axes = figure.subplots(2, 2, sharex="col")
    abscissae = ((statistics["time"] * units["time"], f"time [{units['time_label']}]",
                  "(a) against simulation time"),
                 (statistics["wallclock_s"], "wall-clock time [s]", "(b) against wall-clock time"))
    for column, (x, xlabel, title) in enumerate(abscissae):
        top, bottom = axes[0, column], axes[1, column]
        for name, label in ENERGY_COMPONENTS:
            top.plot(x, statistics[name] * units["energy"], label=label,
                     linewidth=2.0 if name == "E_total" else 1.2)
        top.set_ylabel(f"energy [{units['energy_label']}]")
        top.set_title(title, fontsize=10)
        top.axhline(0.0, color="0.6", linewidth=0.6)
        top.legend(fontsize=8)
        bottom.plot(x, shown_error, color="k", linewidth=1.2)
        bottom.set_yscale("log")
        bottom.set_ylabel(r"$|E - E_0| / |E_0|$")
        bottom.set_xlabel(xlabel)
        for ax in (top, bottom):
            ax.grid(True, alpha=0.3)
    figure.suptitle(f"{source}: energy conservation", fontsize=10)
    figure.tight_layout()
    _save_figure(figure, output)
    result = {name: statistics[name] for name in STATISTICS_COLUMNS}
    result["relative_error"] = relative
    return result

__all__ = ["plot_energy", "plot_profiles"]
