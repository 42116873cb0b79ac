"""Figures of a cosmological box: P(k) at every snapshot against linear theory, and the halo
mass function against Tinker et al. (2008) and Press & Schechter (1974).

- :func:`plot_power`: dark matter and gas P(k) (:mod:`galsph.analysis.power`) of the snapshots
  of a run (at most :data:`MAX_CURVES`, evenly spaced), coloured by redshift, with the linear
  P(k) D(a)^2 of the run's cosmology (:class:`galsph.references.linear_power.LinearPower`, D from
  :class:`galsph.cosmology.Cosmology`) as dashed lines and each snapshot's shot noise as a
  dotted line (it is not subtracted).
- :func:`plot_mass_function`: the cumulative number of halos above M_200c
  (:func:`galsph.analysis.halos.find_halos`) per (Mpc/h)^3 with Poisson errors, beside the
  Tinker et al. (2008) 200c and Press-Schechter curves integrated from colossus's dn/dlnM.

Both are written atomically as the other figures (:mod:`galsph.analysis.maps`).
"""

from __future__ import annotations

import glob
from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure
from matplotlib.ticker import NullFormatter

from galsph.analysis.maps import _save_figure

MAX_CURVES = 9
"""Snapshots drawn by :func:`plot_power` (evenly spaced through the run)."""


def _background(parameters):
    from galsph.cosmology import Cosmology

    c = parameters["Cosmology"]
    return Cosmology(c["h"], c["Omega_cdm"], c["Omega_b"], c["Omega_lambda"], c["a_begin"],
                     max(c["a_end"], 1.0), Omega_r=c.get("Omega_r") or 0.0,
                     w_0=c.get("w_0") or -1.0, table_size=16)


def snapshots_of(outdir) -> list[str]:
    """The snapshot files of a run directory, in order; an error when there are none."""
    paths = sorted(glob.glob(str(Path(outdir) / "snapshot_*.hdf5")))
    if not paths:
        raise ValueError(f"{outdir}: no snapshot_*.hdf5 files")
    return paths


def plot_power(outdir, output, n_mesh: int | None = None) -> dict:
    """P(k) of the snapshots of ``outdir`` with linear theory (module docstring)."""
    from galsph.analysis.power import snapshot_power
    from galsph.references.linear_power import LinearPower

    paths = snapshots_of(outdir)
    if len(paths) > MAX_CURVES:
        # evenly spaced in ln a (the snapshots' own spacing), first and last included
        paths = [paths[i] for i in np.unique(np.linspace(0, len(paths) - 1, MAX_CURVES)
                                             .round().astype(int))]
    spectra = [snapshot_power(path, n_mesh) for path in paths]
    parameters = spectra[0]["parameters"]
    background = _background(parameters)
    try:
        linear = LinearPower.from_parameters(parameters)
    except ValueError:
        linear = None  # an IC not from galsph ic cosmo: no linear theory to draw
    species = [name for name in ("dark_matter", "gas") if spectra[0][name] is not None]
    figure = Figure(figsize=(6.0 * len(species), 5.0))
    redshifts = np.array([s["redshift"] for s in spectra])
    norm = LogNorm(vmin=1.0 + redshifts.min(), vmax=1.0 + redshifts.max() + 1e-9)
    cmap = colormaps["viridis_r"]
    for column, name in enumerate(species):
        ax = figure.add_subplot(1, len(species), column + 1)
        for spectrum in spectra:
            colour = cmap(norm(1.0 + spectrum["redshift"]))
            measured = spectrum[name]
            ax.loglog(measured["k"], measured["power"], color=colour, lw=1.2)
            if linear is not None:
                k = np.geomspace(measured["k"][0], measured["k"][-1], 200)
                d = float(background.growth_factor(spectrum["a"]))
                ax.loglog(k, linear.power(k) * d ** 2, color=colour, ls="--", lw=0.7)
        ax.axhline(spectra[0][name]["shot_noise"], color="grey", ls=":", lw=1,
                   label="shot noise (not subtracted)")
        ax.axvline(np.pi * round(len_side(spectra[0], name)) / spectra[0]["box_size"],
                   color="grey", lw=0.6, label="particle Nyquist")
        ax.set_xlabel(r"$k$ [$h$/Mpc]")
        ax.set_ylabel(r"$P(k)$ [(Mpc/$h$)$^3$]")
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_title(f"{name.replace('_', ' ')}: measured (solid), linear $P\\,D^2$ (dashed)",
                     fontsize=9)
        ax.legend(fontsize=7, loc="lower left")
    figure.colorbar(_mappable(norm, cmap), ax=figure.axes, label="1 + z")
    _save_figure(figure, output)
    return {"spectra": spectra, "output": Path(output)}


def len_side(spectrum, name) -> float:
    """Particles per side of one species, from its shot noise V / N."""
    return (spectrum["box_size"] ** 3 / spectrum[name]["shot_noise"]) ** (1.0 / 3.0)


def _mappable(norm, cmap):
    from matplotlib.cm import ScalarMappable

    mappable = ScalarMappable(norm=norm, cmap=cmap)
    mappable.set_array([])
    return mappable


def expected_counts(linear, mass_min, redshift, volume, model="tinker08", mdef="200c"):
    """Number of halos above each ``mass_min`` (Msun/h) in ``volume`` (Mpc/h)^3 from dn/dlnM."""
    counts = []
    for low in np.atleast_1d(mass_min):
        masses = np.geomspace(low, max(1e17, 100 * low), 400)
        dn = linear.mass_function(masses, redshift, model, mdef)
        counts.append(np.trapezoid(dn, np.log(masses)) * volume)
    return np.array(counts)


def plot_mass_function(snapshot, output, min_particles: int = 20) -> dict:
    """Cumulative halo counts of ``snapshot`` against Tinker et al. (2008) and Press-Schechter
    (module docstring); halos from ``min_particles`` dark-matter particles' worth of mass."""
    from galsph.analysis.halos import find_halos
    from galsph.references.linear_power import LinearPower

    catalogue = find_halos(snapshot)
    linear = LinearPower.from_parameters(catalogue["parameters"])
    c = catalogue["parameters"]["Cosmology"]
    unit = catalogue["particle_mass_dm"] * (c["Omega_cdm"] + c["Omega_b"]) / c["Omega_cdm"] \
        if catalogue["n_gas"].sum() > 0 else catalogue["particle_mass_dm"]
    volume = catalogue["box_size"] ** 3
    masses = np.sort(catalogue["m200c"][catalogue["m200c"] > 0])[::-1]
    thresholds = np.geomspace(min_particles * unit, max(masses.max() if len(masses) else 1,
                                                        min_particles * unit * 10), 30)
    found = np.array([np.count_nonzero(masses >= m) for m in thresholds])
    tinker = expected_counts(linear, thresholds, catalogue["redshift"], volume)
    press = expected_counts(linear, thresholds, catalogue["redshift"], volume, "press74")
    figure = Figure(figsize=(6.4, 5.0))
    ax = figure.add_subplot()
    shown = found > 0
    ax.errorbar(thresholds[shown], found[shown] / volume, yerr=np.sqrt(found[shown]) / volume,
                fmt="o", ms=3, color="k", label=f"galsph M$_{{200c}}$ (FoF b = "
                                                 f"{catalogue['b']:g} + SO)")
    ax.loglog(thresholds, tinker / volume, color="C0", label="Tinker et al. 2008 (200c)")
    ax.loglog(thresholds, press / volume, color="C1", ls="--", label="Press & Schechter 1974")
    for particles in (20, 50, 100):
        ax.axvline(particles * unit, color="grey", lw=0.5, ls=":")
    ax.set_xlabel(r"$M_{200c}$ [M$_\odot$/$h$]")
    ax.set_ylabel(r"$n(>M)$ [($h$/Mpc)$^3$]")
    ax.set_title(f"{Path(snapshot).name}: z = {catalogue['redshift']:.3g}, "
                 f"{len(catalogue['mass'])} FoF groups (dotted: 20, 50, 100 particles)",
                 fontsize=9)
    ax.legend(fontsize=8)
    figure.tight_layout()
    _save_figure(figure, output)
    counts = []
    for particles in (20, 50, 100):
        low = particles * unit
        counts.append((particles, int(np.count_nonzero(masses >= low)),
                       float(expected_counts(linear, low, catalogue["redshift"], volume)[0]),
                       float(expected_counts(linear, low, catalogue["redshift"], volume,
                                             "press74")[0])))
    return {"thresholds": thresholds, "found": found, "tinker": tinker, "press_schechter": press,
            "counts": counts, "catalogue": catalogue, "output": Path(output),
            "particle_mass": unit}


__all__ = ["expected_counts", "plot_mass_function", "plot_power", "snapshots_of"]
