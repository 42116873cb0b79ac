"""Projected gas maps of one snapshot, and what the other figures of a run share: display
units, temperature, the field of view, colour scales and atomic writes.

Purpose
-------
- :func:`plot_map`: one snapshot's projected gas surface density, mass-weighted temperature or
  mass-weighted line-of-sight velocity (PNG).
- :func:`frame_grid`: the projected field of one map or movie frame, in display units;
  :func:`colour_limits`: one colour scale over one or more fields.
- :func:`snapshot_units` and :func:`display_units`: a snapshot's units and how to show them;
  :func:`temperature`: T from u.

Movies are made in :mod:`galsph.analysis.movie`, radial profiles and energy curves in
:mod:`galsph.analysis.figures`, both from the helpers here.

Maps are kernel-smoothed projections (:func:`galsph.analysis.render.project`, Price 2007), not
histograms. Every file (here, in the movies and in the figures) is written atomically
(:func:`_write_atomically`): to a temporary file in the destination's directory, then renamed
over it, so an interrupted call never leaves a half-written image.

Units
-----
A snapshot's units are *physical* when the gravitational constant of its run
(``PhysicalConstants:G`` in ``/Parameters``; astropy's G when absent or null) equals astropy's G
expressed in its ``/Units`` (to 1e-3). Then lengths are shown in kpc, surface densities in
Msun/kpc^2, densities in Msun/kpc^3, velocities in km/s, times in Gyr and energies in erg;
otherwise (the G = 1 idealised scenes) in internal units, said so on the axes. Temperatures are
always T = (gamma - 1) mu m_p u / k_B in K with u converted to cgs through ``/Units``
(``UnitVelocity_in_cm_per_s``^2); for non-physical units the colour bar says that ``/Units`` was
taken as cgs. gamma is the snapshot's ``SPH:gamma`` (5/3 when absent); mu = 0.59 is the mean
molecular weight of fully ionised primordial gas (X = 0.76, Y = 0.24).

References
----------
Price (2007), PASA 24, 159 (SPLASH: kernel-smoothed rendering of SPH data).

Parameters read
---------------
From each snapshot: ``/Header`` ``Time``, ``BoxSize``; ``/Units``; ``/Parameters``
``SPH:gamma``, ``SPH:kernel``, ``PhysicalConstants:G``.

Dependencies
------------
matplotlib (Agg canvas; figures are built as :class:`matplotlib.figure.Figure`, not through
pyplot, so nothing is left open), astropy (m_p, k_B; the unit constants come from
:mod:`galsph.units`), h5py, yaml. :mod:`galsph.analysis.profiles`,
:mod:`galsph.analysis.render`.
"""

from __future__ import annotations

import math
import os
import sys
import tempfile
from pathlib import Path

import h5py
import matplotlib
import numpy as np
import yaml
from matplotlib import colormaps
from matplotlib.colors import LogNorm, Normalize
from matplotlib.figure import Figure

from galsph.analysis.profiles import DEFAULT_GAMMA, read_gas
from galsph.analysis.render import AXES, AXIS_NAMES, project
from galsph.units import (GRAVITATIONAL_CONSTANT_CGS, GYR_IN_S, KM_S_IN_CM_S, KPC_IN_CM,
                          MEAN_MOLECULAR_WEIGHT, MPC_IN_CM, MSUN_IN_G, gas_temperature)

# pyplot is never used here (figures are Figure objects on the Agg canvas, which needs no
# display); the default backend is still set to Agg for headless runs, but only when no one has
# imported pyplot yet, so that an interactive session keeps its own.
if "matplotlib.pyplot" not in sys.modules:
    matplotlib.use("Agg")

QUANTITIES = ("density", "temperature", "velocity", "dm_density")
DM_NEIGHBOURS = 48
"""Neighbours inside the adaptive kernel of a dark-matter particle (``dm_density`` maps): its
support radius is the distance to its 48th nearest dark-matter neighbour, the gas's kernel
mass."""
MASS_FRACTION_IN_VIEW = 0.99
"""Default field of view: the square about the centre holding this fraction of the gas mass."""
LOG_RANGE = 1e6
"""Log colour scales span at most this factor below their maximum."""

SEQUENTIAL_MAP = "inferno"
DIVERGING_MAP = "RdBu_r"


# --- units and snapshot reading ---------------------------------------------------------------

def _parameter(attrs, key, default):
    if key not in attrs:
        return default
    text = attrs[key]
    value = yaml.safe_load(text.decode() if isinstance(text, bytes) else text)
    return default if value is None else value


def snapshot_units(path) -> dict:
    """The units of a snapshot and how to show them (module docstring, *Units*).

    Returns
    -------
    dict
        ``length_cgs``, ``mass_cgs``, ``velocity_cgs``, ``time_cgs`` (``/Units``),
        ``box_size`` (``Header/BoxSize``, 0 when not periodic), ``physical`` (bool), and the
        display factors and labels: ``length`` / ``length_label``, ``surface_density`` /
        ``surface_density_label``, ``density`` / ``density_label``, ``velocity`` /
        ``velocity_label``, ``time`` / ``time_label``, ``energy`` / ``energy_label``
        (multiply an internal value by the factor to get the labelled unit).
    """
    path = Path(path)
    with h5py.File(path, "r") as handle:
        if "Units" not in handle:
            raise ValueError(f"{path}: no /Units group")
        attrs = handle["Units"].attrs
        try:
            length, mass, velocity = (float(attrs[key]) for key in (
                "UnitLength_in_cm", "UnitMass_in_g", "UnitVelocity_in_cm_per_s"))
        except KeyError as missing:
            raise ValueError(f"{path}: /Units lacks {missing}") from None
        time_cgs = float(attrs["UnitTime_in_s"]) if "UnitTime_in_s" in attrs else None
        box = np.asarray(handle["Header"].attrs.get("BoxSize", 0.0), dtype=np.float64).ravel()
        parameters = handle["Parameters"].attrs if "Parameters" in handle else {}
        g_run = _parameter(parameters, "PhysicalConstants:G", None)
        header = handle["Header"].attrs
        comoving = ("HubbleParam" in header
                    and _parameter(parameters, "Physics:cosmology", None) == "comoving")
        a = float(header["Time"]) if comoving else None
        hubble = float(header["HubbleParam"]) if comoving else None
    # a non-cubic box (3-vector) has no single side: treated as not periodic for the defaults
    box_size = float(box[0]) if box.size and np.all(box == box[0]) else 0.0
    units = display_units(length, mass, velocity, time_cgs=time_cgs, box_size=box_size,
                          gravitational_constant=g_run)
    units["comoving"] = comoving
    if comoving:
        # GADGET's convention in the file (DESIGN §3.2): comoving lengths in UnitLength/h,
        # masses in UnitMass/h, velocities sqrt(a) dx/dt: shown in Mpc/h, Msun/h, km/s
        length_mpc_h = length / MPC_IN_CM
        mass_msun_h = mass / MSUN_IN_G
        units.update(a=a, redshift=1.0 / a - 1.0, h=hubble, length=length_mpc_h,
                     length_label="Mpc/h, comoving",
                     surface_density=mass_msun_h / length_mpc_h ** 2,
                     surface_density_label=r"$h$ M$_\odot$ Mpc$^{-2}$, comoving",
                     density=mass_msun_h / length_mpc_h ** 3,
                     density_label=r"$h^2$ M$_\odot$ Mpc$^{-3}$, comoving",
                     velocity=velocity / KM_S_IN_CM_S * math.sqrt(a),
                     velocity_label="km/s, peculiar")
    return units


def display_units(length_cgs, mass_cgs, velocity_cgs, *, time_cgs=None, box_size=0.0,
                  gravitational_constant=None) -> dict:
    """Units and how to show them, from the cgs sizes of the internal units (module docstring).

    Parameters
    ----------
    length_cgs, mass_cgs, velocity_cgs : float
        One internal unit in cm, g, cm/s.
    time_cgs : float, optional
        One internal time unit in s (default length / velocity).
    box_size : float
        Periodic box side (internal units), 0 when not periodic.
    gravitational_constant : float, optional
        The run's G in internal units (``PhysicalConstants:G``); None: astropy's, i.e.
        physical units.

    Returns
    -------
    dict
        As :func:`snapshot_units`.
    """
    length, mass, velocity = float(length_cgs), float(mass_cgs), float(velocity_cgs)
    time_cgs = length / velocity if time_cgs is None else float(time_cgs)
    g_physical = GRAVITATIONAL_CONSTANT_CGS * mass / (length * velocity ** 2)
    physical = (gravitational_constant is None
                or math.isclose(float(gravitational_constant), g_physical, rel_tol=1e-3))
    units = {"length_cgs": length, "mass_cgs": mass, "velocity_cgs": velocity,
             "time_cgs": time_cgs, "box_size": float(box_size), "physical": physical}
    if physical:
        length_kpc = length / KPC_IN_CM
        mass_msun = mass / MSUN_IN_G
        units.update(length=length_kpc, length_label="kpc",
                     surface_density=mass_msun / length_kpc ** 2,
                     surface_density_label=r"M$_\odot$ kpc$^{-2}$",
                     density=mass_msun / length_kpc ** 3, density_label=r"M$_\odot$ kpc$^{-3}$",
                     velocity=velocity / KM_S_IN_CM_S, velocity_label="km/s",
                     time=time_cgs / GYR_IN_S, time_label="Gyr",
                     energy=mass * velocity ** 2, energy_label="erg")
    else:
        names = ("length", "surface_density", "density", "velocity", "time", "energy")
        units.update({name: 1.0 for name in names})
        units.update({f"{name}_label": "internal units" for name in names})
    return units


def _read_snapshot(path, quantity: str = "density") -> dict:
    """The particles a map of ``quantity`` projects: the gas (:func:`read_gas`), or for
    ``dm_density`` the dark matter with an adaptive support radius (:data:`DM_NEIGHBOURS`),
    plus ``units`` (:func:`snapshot_units`)."""
    units = snapshot_units(path)
    if quantity != "dm_density":
        gas = read_gas(path)
        gas["units"] = units
        return gas
    from scipy.spatial import cKDTree

    with h5py.File(path, "r") as handle:
        if "PartType1" not in handle:
            raise ValueError(f"{path}: no dark matter (/PartType1) in this snapshot")
        particles = {name: handle["PartType1"][name][()] for name in ("Coordinates", "Masses")}
        particles["time"] = float(handle["Header"].attrs["Time"])
    box = units["box_size"]
    points = particles["Coordinates"]
    if box > 0:
        points = np.mod(points, box)
        points[points >= box] = 0.0
    tree = cKDTree(points, boxsize=box if box > 0 else None)
    count = min(DM_NEIGHBOURS + 1, len(points))
    distance, _ = tree.query(points, k=count)
    support = distance[:, -1] if count > 1 else np.full(len(points), 1.0)
    particles.update(Coordinates=points, SmoothingLength=np.maximum(support, 1e-12 * max(box, 1)),
                     kernel="cubic_spline", units=units, path=str(path))
    return particles


def temperature(internal_energy, gamma, units, mu: float = MEAN_MOLECULAR_WEIGHT) -> np.ndarray:
    """T = (gamma - 1) mu m_p u / k_B in K, u converted to cgs with ``units["velocity_cgs"]``.

    Parameters
    ----------
    internal_energy : array
        Specific internal energy u (internal units).
    gamma : float
        Adiabatic index.
    units : dict
        :func:`snapshot_units` (only ``velocity_cgs`` is read).
    mu : float
        Mean molecular weight; 0.59 for fully ionised primordial gas.
    """
    u_cgs = np.asarray(internal_energy, dtype=np.float64) * units["velocity_cgs"] ** 2
    return gas_temperature(u_cgs, gamma, mu)


def _time_text(time, units) -> str:
    if units.get("comoving"):
        return f"z = {1.0 / time - 1.0:.3g} (a = {time:.4g})"
    shown = time * units["time"]
    label = units["time_label"]
    return f"t = {shown:.4g} {label}" if units["physical"] else f"t = {shown:.4g}"


def _temperature_label(units) -> str:
    return "T [K]" if units["physical"] else "T [K, /Units taken as cgs]"


# --- field of view ----------------------------------------------------------------------------

def _centre_of_mass(positions, masses):
    return np.average(positions, axis=0, weights=masses)


def _view_width(positions, masses, smoothing_length, centre, axis, fraction=MASS_FRACTION_IN_VIEW):
    """Side of the square about ``centre`` (in the plane of ``axis``) holding ``fraction`` of
    the mass: twice the mass-weighted ``fraction`` quantile of max(|dx|, |dy|)."""
    first, second, _ = AXES[axis]
    offset = np.abs(positions[:, (first, second)] - centre[[first, second]]).max(axis=1)
    order = np.argsort(offset)
    cumulative = np.cumsum(masses[order])
    index = min(int(np.searchsorted(cumulative, fraction * cumulative[-1])), order.size - 1)
    half = offset[order[index]]
    if not half > 0:  # all gas at one point: show its kernels
        half = float(np.max(smoothing_length))
    return 2.0 * float(half)


def _default_view(gas, axis, centre, width):
    """(centre, width) with the defaults of :func:`plot_map` filled in."""
    box = gas["units"]["box_size"]
    positions = gas["Coordinates"]
    if centre is None:
        centre = np.full(3, 0.5 * box) if box > 0 else _centre_of_mass(positions, gas["Masses"])
    centre = np.asarray(centre, dtype=np.float64)
    if width is None:
        width = box if box > 0 else _view_width(positions, gas["Masses"], gas["SmoothingLength"],
                                                centre, axis)
    return centre, float(width)


# --- the fields of a map ----------------------------------------------------------------------

def _check_quantity(quantity):
    if quantity not in QUANTITIES:
        raise ValueError(f"unknown map quantity {quantity!r}; options: {', '.join(QUANTITIES)}")


def _check_axis(axis):
    if axis not in AXES:
        raise ValueError(f"unknown axis {axis!r}; options: {', '.join(AXIS_NAMES)}")


def _in_slab(positions, axis, centre, thickness, box):
    """Particles whose distance from ``centre`` along ``axis`` is below ``thickness / 2``
    (periodic minimum image when ``box`` > 0)."""
    along = AXES[axis][2]
    offset = positions[:, along] - centre[along]
    if box > 0:
        offset -= box * np.round(offset / box)
    return np.abs(offset) < 0.5 * thickness


def cosmological_temperature(internal_energy, gamma, units, hydrogen_fraction=0.76):
    """T of primordial gas with SWIFT's rule: ionised (mu = 4 / (8 - 5 (1 - X))) where that
    gives T above 1e4 K, neutral (mu = 4 / (1 + 3 X)) below, X = 0.76."""
    x = hydrogen_fraction
    ionised = temperature(internal_energy, gamma, units, 4.0 / (8.0 - 5.0 * (1.0 - x)))
    neutral = temperature(internal_energy, gamma, units, 4.0 / (1.0 + 3.0 * x))
    return np.where(ionised > 1e4, ionised, neutral)


def frame_grid(gas: dict, quantity: str, axis: str, centre, width: float, pixels: int,
               mu: float = MEAN_MOLECULAR_WEIGHT, thickness: float | None = None) -> dict:
    """The projected field of one map or movie frame, in display units.

    Parameters
    ----------
    gas : dict
        Gas arrays as :func:`galsph.analysis.profiles.read_gas` returns them (``Coordinates``,
        ``Masses``, ``SmoothingLength``; ``InternalEnergy`` for temperature, ``Velocities`` for
        velocity; ``kernel``, ``gamma``), plus ``units`` (:func:`snapshot_units`).
    quantity : {"density", "temperature", "velocity", "dm_density"}
        Surface density, mass-weighted temperature, or mass-weighted velocity along ``axis``
        of the gas; or the dark matter's surface density (``gas`` then holds the dark matter,
        :func:`_read_snapshot`).
    axis : {"x", "y", "z"}
        Projection direction.
    centre : array (3,)
    width : float
        Side of the map (internal length units).
    pixels : int
    mu : float
        Mean molecular weight for the temperature (comoving boxes: SWIFT's neutral / ionised
        rule, :func:`cosmological_temperature`, instead).
    thickness : float, optional
        Project only the slab of this thickness (internal length units) about ``centre``
        along ``axis``, periodic in a box; default: everything.

    Returns
    -------
    dict
        ``field`` (pixels, pixels) in display units (NaN where no gas reaches, for the
        mass-weighted fields), ``surface_density`` (internal units), ``extent`` (display length
        units), ``axes``, ``label`` (colour-bar text) and ``scale`` ("log" or "symmetric").
    """
    _check_quantity(quantity)
    _check_axis(axis)
    units = gas["units"]
    values = None
    if quantity == "temperature":
        gamma = gas.get("gamma", DEFAULT_GAMMA)
        values = cosmological_temperature(gas["InternalEnergy"], gamma, units) \
            if units.get("comoving") else temperature(gas["InternalEnergy"], gamma, units, mu)
    elif quantity == "velocity":
        values = gas["Velocities"][:, AXES[axis][2]] * units["velocity"]
    keep = slice(None)
    if thickness is not None:
        if not thickness > 0:
            raise ValueError(f"the slab thickness must be positive, got {thickness!r}")
        keep = _in_slab(gas["Coordinates"], axis, np.asarray(centre, float), thickness,
                        units["box_size"])
        if not np.any(keep):
            raise ValueError(f"no particles in the slab of thickness {thickness:g} about "
                             f"{centre}")
    projected = project(gas["Coordinates"][keep], np.broadcast_to(gas["Masses"],
                                                                  (len(gas["Coordinates"]),))[keep],
                        gas["SmoothingLength"][keep], None if values is None else values[keep],
                        axis=axis, centre=centre, width=width, pixels=pixels,
                        kernel=gas.get("kernel", "cubic_spline"),
                        box_size=units["box_size"] or None)
    if quantity in ("density", "dm_density"):
        field = projected["surface_density"] * units["surface_density"]
        name = "gas" if quantity == "density" else "DM"
        label = rf"$\Sigma_{{\rm {name}}}$ [{units['surface_density_label']}]"
        scale = "log"
    elif quantity == "temperature":
        field, label, scale = projected["mean"], _temperature_label(units), "log"
    else:
        field = projected["mean"]
        label = f"$v_{axis}$ (mass-weighted) [{units['velocity_label']}]"
        scale = "symmetric"
    extent = tuple(float(value) * units["length"] for value in projected["extent"])
    return {"field": field, "surface_density": projected["surface_density"], "extent": extent,
            "axes": projected["axes"], "label": label, "scale": scale}


def colour_limits(fields, scale: str) -> tuple[float, float]:
    """(vmin, vmax) of a colour scale over one or more fields (NaN and, for "log", <= 0 ignored).

    "log": the maximum and the larger of the 1st percentile and max / :data:`LOG_RANGE`;
    "symmetric": +-(the 99.5th percentile of |value|). Degenerate ranges are widened.
    """
    values = np.asarray(fields, dtype=np.float64).ravel()
    values = values[np.isfinite(values)]
    if scale == "log":
        values = values[values > 0]
        if values.size == 0:
            return 1.0, 10.0
        vmax = float(values.max())
        vmin = max(float(np.percentile(values, 1.0)), vmax / LOG_RANGE)
        if not vmin < vmax * (1.0 - 1e-9):
            vmin, vmax = vmax / 1.1, vmax * 1.1
        return vmin, vmax
    if scale == "symmetric":
        limit = float(np.percentile(np.abs(values), 99.5)) if values.size else 0.0
        limit = limit if limit > 0 else 1.0
        return -limit, limit
    raise ValueError(f"unknown colour scale {scale!r}; options: log, symmetric")


def _colour_map(scale):
    if scale == "log":
        cmap = colormaps[SEQUENTIAL_MAP]
        return cmap.with_extremes(bad=cmap(0.0))
    return colormaps[DIVERGING_MAP].with_extremes(bad="0.85")


# --- atomic writes ----------------------------------------------------------------------------

def _temporary_beside(output):
    output = Path(output)
    output.parent.mkdir(parents=True, exist_ok=True)
    descriptor, temporary = tempfile.mkstemp(dir=output.parent, prefix=f".{output.name}.",
                                             suffix=output.suffix or ".png")
    os.close(descriptor)
    return Path(temporary)


def _write_atomically(output, write):
    """``write(temporary_path)``, then rename the temporary file over ``output``."""
    temporary = _temporary_beside(output)
    try:
        write(temporary)
        # mkstemp makes the file private (0600); give it the permissions of a new file instead
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(temporary, 0o666 & ~umask)
        os.replace(temporary, output)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise
    return Path(output)


def _save_figure(figure, output, dpi=120):
    file_format = Path(output).suffix.lstrip(".").lower() or "png"
    return _write_atomically(output, lambda path: figure.savefig(path, format=file_format,
                                                                 dpi=dpi))


# --- a map --------------------------------------------------------------------------------------

def plot_map(snapshot, quantity: str = "density", axis: str = "z", *, output, width=None,
             pixels: int = 512, centre=None, mu: float = MEAN_MOLECULAR_WEIGHT,
             thickness: float | None = None) -> dict:
    """A projected map of a snapshot's gas, written as a PNG.

    Parameters
    ----------
    snapshot : str or os.PathLike
        A galsph snapshot.
    quantity : {"density", "temperature", "velocity"}
        ``density``: projected surface density, log colour scale (Msun/kpc^2 for physical
        units, else internal units); ``temperature``: mass-weighted projected temperature
        T = (gamma - 1) mu m_p u / k_B in K (log scale); ``velocity``: mass-weighted velocity
        component along ``axis``, positive towards +axis, in the snapshot's frame (km/s for
        physical units; diverging colour map, symmetric limits).
    axis : {"x", "y", "z"}
        Projection direction (in-plane axes x -> (y, z), y -> (z, x), z -> (x, y)).
    output : str or os.PathLike
        The image file (PNG unless its suffix names another matplotlib format); written
        atomically, its directory created if needed.
    width : float, optional
        Side of the square map in internal length units. Default: the box for a periodic
        snapshot, else the square about ``centre`` holding 99 % of the gas mass.
    pixels : int
        Pixels per side.
    centre : array (3,), optional
        Centre of the map in internal length units. Default: the box centre for a periodic
        snapshot, else the gas centre of mass.
    mu : float
        Mean molecular weight for the temperature; 0.59 is fully ionised primordial gas
        (comoving boxes use SWIFT's neutral / ionised rule instead).
    thickness : float, optional
        Periodic boxes (or any snapshot): project only a slab of this thickness about the
        centre, in the *display* length unit (Mpc/h, comoving, for a comoving box; kpc for
        physical units); default the whole box.

    A comoving box (GADGET-convention snapshot of a ``Physics: cosmology: comoving`` run) is
    shown in comoving Mpc/h with its redshift in the title; ``dm_density`` projects its dark
    matter with adaptive kernels (:data:`DM_NEIGHBOURS`).

    Returns
    -------
    dict
        :func:`frame_grid`'s keys (``field`` as shown, ``surface_density`` in internal units,
        ``extent`` in display length units, ``axes``, ``label``, ``scale``), plus ``limits``,
        ``centre``, ``width`` (internal units), ``time`` and ``output``.
    """
    _check_quantity(quantity)
    _check_axis(axis)
    gas = _read_snapshot(snapshot, quantity)
    centre, width = _default_view(gas, axis, centre, width)
    units = gas["units"]
    slab = None if thickness is None else float(thickness) / units["length"]
    grid = frame_grid(gas, quantity, axis, centre, width, pixels, mu, thickness=slab)
    limits = colour_limits(grid["field"], grid["scale"])
    norm = LogNorm(*limits) if grid["scale"] == "log" else Normalize(*limits)

    figure = Figure(figsize=(6.4, 5.4))
    ax = figure.add_subplot()
    image = ax.imshow(grid["field"], origin="lower", extent=grid["extent"], norm=norm,
                      cmap=_colour_map(grid["scale"]), interpolation="nearest")
    figure.colorbar(image, ax=ax, label=grid["label"])
    ax.set_xlabel(f"{grid['axes'][0]} [{units['length_label']}]")
    ax.set_ylabel(f"{grid['axes'][1]} [{units['length_label']}]")
    what = "dark matter density" if quantity == "dm_density" else f"gas {quantity}"
    depth = "" if thickness is None else f" (slab {thickness:g} {units['length_label']})"
    ax.set_title(f"{Path(snapshot).name}: {what}, {_time_text(gas['time'], units)}\n"
                 f"projected along {axis}{depth}", fontsize=9)
    figure.tight_layout()
    _save_figure(figure, output)
    grid.update(limits=limits, centre=centre, width=width, time=gas["time"],
                output=Path(output))
    return grid

__all__ = ["MEAN_MOLECULAR_WEIGHT", "QUANTITIES", "colour_limits", "cosmological_temperature",
           "display_units",
           "frame_grid", "plot_map", "snapshot_units", "temperature"]
