"""Scenes: physical setups, each an IC generator with the physics and run parameters it needs.

A scene is one module (DESIGN §1) exposing the same names (STYLE rule 4):

``NAME``, ``DESCRIPTION``
    Registry name and a one-line description.
``PHYSICS``
    The physics switches the scene needs, e.g.
    ``{"gravity": "isolated", "hydro": "off", "cosmology": "off"}``.
``add_arguments(parser)``
    Adds the scene's options to an ``argparse`` (sub)parser (``galsph ic SCENE ...``).
``make_ic(**options) -> SceneIC``
    Builds the initial conditions; every option has a default.
``make_ic_from_args(args) -> SceneIC``
    The same, from the namespace parsed with the options of ``add_arguments`` (other
    attributes of the namespace, such as the CLI's own ``-o``, are ignored).

:data:`SCENES` maps names to modules; :func:`scene_by_name` resolves a name or fails listing
the known ones (STYLE rule 5).

Helpers every kind of scene uses live here: :data:`DIMENSIONLESS_UNITS` (the idealised tests'
units), :func:`run_parameter_layer` (a recommended parameter layer), :func:`dark_matter_ic`,
:func:`check_count` and :func:`check_positive` (option errors naming the scene).
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass

import numpy as np

from galsph.particles import DARK_MATTER, Particles
from galsph.units import UnitSystem

DIMENSIONLESS_UNITS = UnitSystem(1.0, 1.0, 1.0, 1.0)
"""SWIFT's idealised-test convention: cgs units of 1 and G = 1 (the N-body and hydro tests)."""


@dataclass
class SceneIC:
    """Initial conditions made by a scene, with everything ``galsph run`` needs.

    Attributes
    ----------
    particles : Particles
        The particles, in the units of :attr:`units`, with ``Softening`` (Plummer-equivalent
        epsilon) filled with the scene's recommended value.
    units : UnitSystem
        The unit system the particle values are in (becomes the IC file's ``/Units``).
    parameters : dict
        A parameter layer ``{section: {key: value}}`` (keys of :data:`galsph.config.PARAMETERS`
        only): the scene's recommended run parameters, including ``InternalUnitSystem`` (and
        ``PhysicalConstants: G`` where it is not astropy's) matching :attr:`units`.
    box_size : float or None
        Periodic box size in length units; ``None`` for isolated scenes.
    time : float
        ``Header/Time``: 0, or the scale factor a_begin of a comoving scene.
    redshift : float or None
        ``Header/Redshift`` (comoving scenes: 1 / a_begin - 1); None writes 0.
    header_cosmology : dict or None
        ``Omega0``, ``OmegaLambda``, ``HubbleParam`` for the header: only an IC in GADGET's
        h-units states them (readers such as yt take them to mean h-scaled lengths).
    extra_header : dict or None
        Further ``/Header`` attributes (e.g. ``OmegaBaryon``).
    physics : dict or None
        The physics switches when they depend on the scene's options; None: the module's
        ``PHYSICS``.
    """

    particles: Particles
    units: UnitSystem
    parameters: dict
    box_size: float | None = None
    time: float = 0.0
    redshift: float | None = None
    header_cosmology: dict | None = None
    extra_header: dict | None = None
    physics: dict | None = None


def isotropic_directions(rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` unit vectors uniform on the sphere, shape (n, 3)."""
    cos_theta = rng.uniform(-1.0, 1.0, n)
    phi = rng.uniform(0.0, 2.0 * np.pi, n)
    sin_theta = np.sqrt(1.0 - cos_theta ** 2)
    return np.column_stack((sin_theta * np.cos(phi), sin_theta * np.sin(phi), cos_theta))


def options_from_args(make_ic, args) -> dict:
    """The keyword options of ``make_ic`` found as attributes of a parsed ``args`` namespace."""
    names = [name for name, p in inspect.signature(make_ic).parameters.items()
             if p.kind is inspect.Parameter.KEYWORD_ONLY
             or p.kind is inspect.Parameter.POSITIONAL_OR_KEYWORD]
    values = vars(args)
    return {name: values[name] for name in names if name in values}


def unit_system_layer(units: UnitSystem, explicit_G: bool) -> dict:
    """The ``InternalUnitSystem`` (and, if ``explicit_G``, ``PhysicalConstants``) sections."""
    layer = {"InternalUnitSystem": {"UnitLength_in_cgs": float(units.length_cgs),
                                    "UnitMass_in_cgs": float(units.mass_cgs),
                                    "UnitVelocity_in_cgs": float(units.velocity_cgs)}}
    if explicit_G:
        layer["PhysicalConstants"] = {"G": float(units.G)}
    return layer


def run_parameter_layer(units: UnitSystem, explicit_G: bool, time_end: float, dt_max: float,
                        snapshot_interval: float, statistics_interval: float,
                        eta: float | None = None, **sections) -> dict:
    """A scene's recommended parameter layer: its unit system (:func:`unit_system_layer`), the
    run from t = 0 to ``time_end`` with steps up to ``dt_max`` (and ``eta`` where the scene sets
    it), snapshots and statistics rows from t = 0 at their intervals, then ``sections``
    (``Gravity``, ``SPH``, ...) as given."""
    layer = unit_system_layer(units, explicit_G)
    timing = {"time_begin": 0.0, "time_end": float(time_end), "dt_max": float(dt_max)}
    if eta is not None:
        timing["eta"] = float(eta)
    layer.update({"TimeIntegration": timing,
                  "Snapshots": {"time_first": 0.0, "delta_time": float(snapshot_interval)},
                  "Statistics": {"delta_time": float(statistics_interval)}, **sections})
    return layer


def dark_matter_ic(positions, velocities, masses, softening: float, parameters: dict,
                   units: UnitSystem = DIMENSIONLESS_UNITS) -> SceneIC:
    """A :class:`SceneIC` of dark-matter particles (IDs 1..N in input order), all with the
    Plummer-equivalent ``softening``."""
    n = len(positions)
    particles = Particles.from_arrays(positions, velocities, masses,
                                      part_type=np.full(n, DARK_MATTER, np.int8),
                                      softening=softening)
    return SceneIC(particles=particles, units=units, parameters=parameters)


def check_positive(scene: str, option: str, value) -> float:
    """``value`` as a float, or an error naming the scene's option."""
    value = float(value)
    if not value > 0:
        raise ValueError(f"{scene}: {option} must be positive, got {value!r}")
    return value


def check_count(scene: str, value, minimum: int = 2) -> int:
    """A particle count of at least ``minimum``, or an error naming ``--n-particles``."""
    value = int(value)
    if value < minimum:
        raise ValueError(f"{scene}: --n-particles must be at least {minimum}, got {value}")
    return value


# The scene modules import SceneIC and the helpers above from this package, so they are
# imported only once those names exist.
from galsph.scenes import (blob, evrard, gresho, halo, hernquist,  # noqa: E402
                           kelvin_helmholtz, noh, plummer, sedov, sod, square, strong_shock)
from galsph.scenes import (close_encounter, cold_collapse, density_spread,  # noqa: E402
                           heavy_particle)
from galsph.scenes import constant_volume, cosmo, zeldovich  # noqa: E402

SCENES = {plummer.NAME: plummer, hernquist.NAME: hernquist, halo.NAME: halo,
          evrard.NAME: evrard,
          sod.NAME: sod, strong_shock.NAME: strong_shock, sedov.NAME: sedov, noh.NAME: noh,
          square.NAME: square, gresho.NAME: gresho, kelvin_helmholtz.NAME: kelvin_helmholtz,
          blob.NAME: blob,
          cold_collapse.NAME: cold_collapse, close_encounter.NAME: close_encounter,
          heavy_particle.NAME: heavy_particle, density_spread.NAME: density_spread,
          zeldovich.NAME: zeldovich, constant_volume.NAME: constant_volume,
          cosmo.NAME: cosmo}


def scene_by_name(name: str):
    """The scene module registered as ``name``; an unknown name raises listing the known ones."""
    try:
        return SCENES[name]
    except KeyError:
        raise ValueError(f"unknown scene {name!r}; known scenes: {', '.join(sorted(SCENES))}") \
            from None


def write_scene_ic(scene, made, path) -> None:
    """Write a scene's IC (``made = scene.make_ic(...)``) with its recommended run parameters
    and physics in ``/Parameters``, as ``galsph ic`` does, so ``galsph run path`` needs nothing
    else. The datasets are gzip-compressed (an IC's output fields are still zeros, and its
    masses, softenings and IDs nearly constant), which every HDF5 reader undoes."""
    from galsph.io.snapshot import write_snapshot

    write_snapshot(path, made.particles, time=made.time, units=made.units,
                   parameters=made.parameters,
                   physics=scene.PHYSICS if made.physics is None else made.physics,
                   box_size=made.box_size, redshift=made.redshift,
                   cosmology=made.header_cosmology, extra_header=made.extra_header,
                   compression="gzip")


__all__ = ["SCENES", "SceneIC", "isotropic_directions", "options_from_args", "scene_by_name",
           "unit_system_layer", "write_scene_ic"]
