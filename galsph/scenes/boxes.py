"""Helpers shared by the comoving box scenes (``zeldovich``, ``constant_volume``).

Units
-----
:data:`MPC_UNITS`: Mpc, 1e10 Msun, km/s, G from astropy (time unit Mpc / (km/s) = 0.978
Gyr). SWIFT's ``examples/Cosmology/ZeldovichPancake_3D`` and ``ConstantCosmoVolume`` use the
same three (their ``InternalUnitSystem``: 1.98848e43 g, 3.08567758e24 cm, 1e5 cm/s; SWIFT's
solar mass differs from astropy's by 4e-5). H0 is then 100 h in internal units.

Conventions of the IC files (DESIGN §2.5)
-----------------------------------------
``swift`` (the default): h-free values (a box of 64 Mpc/h is 64 / h Mpc), peculiar velocities
v = a dx/dt, physical ``InternalEnergy``; the header states no cosmology (an h-free file must
not look h-scaled to yt), only ``Time`` = a_begin and ``Redshift``; the run takes the
cosmology from the IC's ``/Parameters`` (``Cosmology`` section). ``gadget``: lengths in
UnitLength/h, masses in UnitMass/h, velocities sqrt(a) dx/dt = v / sqrt(a), physical
``InternalEnergy``, the header's ``Omega0``, ``OmegaLambda``, ``OmegaBaryon``,
``HubbleParam``, and ``InitialConditions: cleanup_h_factors: 1, cleanup_velocity_factors: 1``
in the parameter layer, so that the run, reading it as SWIFT does
(:func:`galsph.io.cosmo_ic.cleaned_ic_fields`), gets the ``swift`` file's values back.

Lattice and Lagrangian coordinates
----------------------------------
Particles start from a cubic lattice of n^3 points q = (i + 1/2, j + 1/2, k + 1/2) L / n with
ParticleIDs 1 + i n^2 + j n + k (SWIFT's order in both examples), so the Lagrangian coordinate
of every particle is read back from its ID (:func:`lagrangian_coordinates`).

Temperature: T = (gamma - 1) mu m_H u / k_B with mu = 1 and m_H = 1.00794 u (SWIFT's
``mH_in_kg`` = 1.6737236e-27 in both examples; neutral hydrogen), so ``T_i = 100 K`` means the
same internal energy as in SWIFT's ICs.
"""

from __future__ import annotations

import astropy.constants as const
import astropy.units as u
import numpy as np

from galsph.io.cosmo_ic import gadget_from_peculiar_velocity, h_scaled_fields
from galsph.particles import GAS, Particles
from galsph.scenes import SceneIC, unit_system_layer
from galsph.units import BOLTZMANN_ERG_K, UnitSystem

MPC_UNITS = UnitSystem(float(u.Mpc.to(u.cm)), 1e10 * float(u.Msun.to(u.g)),
                       float((u.km / u.s).to(u.cm / u.s)))
"""Mpc, 1e10 Msun, km/s (SWIFT's cosmology examples)."""
CONVENTIONS = ("swift", "gadget")
SWIFT_HUBBLE = 1.0
"""h of the ``swift`` convention's default (SWIFT's two examples run with h = 1)."""
GADGET_HUBBLE = 0.7
"""h of the ``gadget`` convention's default (a value where the h-factors show)."""
HYDROGEN_MASS_G = 1.00794 * float(const.u.cgs.value)
"""m_H of SWIFT's examples (1.6737236e-27 kg), in g."""
GAMMA = 5.0 / 3.0


def check_convention(scene: str, convention: str) -> str:
    """``convention`` if it is one of :data:`CONVENTIONS`, else an error naming the scene."""
    if convention not in CONVENTIONS:
        raise ValueError(f"{scene}: --convention must be one of {', '.join(CONVENTIONS)}, got "
                         f"{convention!r}")
    return convention


def hubble_of(convention: str, hubble_param) -> float:
    """The h of an IC: ``hubble_param``, else the convention's default."""
    if hubble_param is not None:
        hubble_param = float(hubble_param)
        if not hubble_param > 0:
            raise ValueError(f"--hubble-param must be positive, got {hubble_param!r}")
        return hubble_param
    return GADGET_HUBBLE if convention == "gadget" else SWIFT_HUBBLE


def box_cosmology(h: float, Omega_cdm: float, Omega_b: float, a_begin: float,
                  a_end: float, units: UnitSystem = MPC_UNITS):
    """An Omega_lambda = 0 :class:`galsph.cosmology.Cosmology` (both scenes are Einstein-de
    Sitter) in ``units``."""
    # imported here: astropy.cosmology costs ~0.3 s, which every galsph command would pay
    # (the CLI imports every scene to list them)
    from galsph.cosmology import Cosmology

    return Cosmology(h, Omega_cdm, Omega_b, 0.0, a_begin, a_end, units=units)


def mean_comoving_density(cosmology) -> float:
    """rho_bar' = Omega_m rho_crit,0 = Omega_m 3 H0^2 / (8 pi G), internal units (h-free)."""
    return cosmology.Omega_m * 3.0 * cosmology.H0 ** 2 / (8.0 * np.pi * cosmology.units.G)


def lattice(n: int, box_size: float):
    """The n^3 lattice points (i + 1/2) L / n in ID order, shape (n^3, 3), and the IDs 1..n^3
    (ID - 1 = i n^2 + j n + k)."""
    axis = (np.arange(n, dtype=np.float64) + 0.5) * (box_size / n)
    points = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), axis=-1).reshape(-1, 3)
    return points, np.arange(1, n ** 3 + 1, dtype=np.uint64)


def lagrangian_coordinates(ids, box_size: float):
    """The lattice points of ``ids`` (the inverse of :func:`lattice`'s numbering), and n.

    Raises
    ------
    ValueError
        The IDs are not 1..n^3 for an integer n (not a lattice IC of these scenes).
    """
    ids = np.asarray(ids).astype(np.int64)
    n = int(round(len(ids) ** (1.0 / 3.0)))
    if n ** 3 != len(ids) or ids.min(initial=1) < 1 or ids.max(initial=0) > n ** 3 \
            or len(np.unique(ids)) != len(ids):
        raise ValueError(f"{len(ids)} ParticleIDs are not 1..n^3 of a cubic lattice")
    index = ids - 1
    i, j, k = index // (n * n), (index // n) % n, index % n
    spacing = box_size / n
    return (np.column_stack((i, j, k)).astype(np.float64) + 0.5) * spacing, n


def minimum_image(difference, box_size: float):
    """``difference`` folded into [-L/2, L/2) per component."""
    difference = np.asarray(difference, dtype=np.float64)
    return difference - box_size * np.floor(difference / box_size + 0.5)


def internal_energy_from_temperature(temperature, units: UnitSystem, gamma: float = GAMMA):
    """u = k_B T / ((gamma - 1) m_H) in internal units (mu = 1, module docstring)."""
    u_cgs = BOLTZMANN_ERG_K * np.asarray(temperature, dtype=np.float64) \
        / ((gamma - 1.0) * HYDROGEN_MASS_G)
    return u_cgs / units.velocity_cgs ** 2


def temperature_from_internal_energy(internal_energy, units: UnitSystem, gamma: float = GAMMA):
    """The inverse of :func:`internal_energy_from_temperature`: T in K."""
    u_cgs = np.asarray(internal_energy, dtype=np.float64) * units.velocity_cgs ** 2
    return (gamma - 1.0) * HYDROGEN_MASS_G * u_cgs / BOLTZMANN_ERG_K


def first_output(a_target: float, a_begin: float, ratio: float) -> float:
    """``Snapshots: scale_factor_first`` so that the outputs a_first ratio^m hit ``a_target``
    and the first is the earliest at or after ``a_begin``."""
    steps = int(np.floor(np.log(a_target / a_begin) / np.log(ratio) + 1e-9))
    return float(a_target / ratio ** steps)


def box_parameter_layer(cosmology, convention: str, mesh_side_length: int,
                        softening_dm: float | None, softening_baryon: float | None,
                        physics: dict, dt_max: float, snapshot_first: float,
                        snapshot_ratio: float, statistics_ratio: float, **sections) -> dict:
    """The parameter layer of a comoving periodic box (SWIFT's names).

    ``softening_dm`` / ``softening_baryon``: the comoving Plummer-equivalent softenings
    (h-free), also used as the largest physical ones (so eps' is comoving for a <= 1); None
    leaves the pair out (no particles of that kind).
    """
    # GADGET-2's relative opening criterion (its usual choice for cosmological runs): a near-
    # uniform box's accelerations are small against its nodes' forces, and the geometric one's
    # error is a fixed fraction of the latter. The 32^3 DM plane wave at a_c / 2, mesh 32:
    # positions 8.2e-4 L, v_x 1.13e-2 of its amplitude, against 1.26e-3 and 1.40e-2 with theta
    # 0.6
    gravity = {"mesh_side_length": int(mesh_side_length), "a_smooth": 1.25, "r_cut_max": 4.5,
               "opening": "relative"}
    for kind, value in (("DM", softening_dm), ("baryon", softening_baryon)):
        if value is not None:
            gravity[f"comoving_{kind}_softening"] = float(value)
            gravity[f"max_physical_{kind}_softening"] = float(value)
    initial = {"periodic": 1}
    if convention == "gadget":
        initial.update({"cleanup_h_factors": 1, "cleanup_velocity_factors": 1})
    layer = unit_system_layer(cosmology.units, False)
    layer.update({
        "Cosmology": {"h": cosmology.h, "a_begin": cosmology.a_begin, "a_end": cosmology.a_end,
                      "Omega_cdm": cosmology.Omega_cdm, "Omega_b": cosmology.Omega_b,
                      "Omega_lambda": cosmology.Omega_lambda},
        "Physics": dict(physics),
        "InitialConditions": initial,
        "TimeIntegration": {"dt_min": 1e-7, "dt_max": float(dt_max)},
        "Snapshots": {"scale_factor_first": float(snapshot_first),
                      "delta_time": float(snapshot_ratio)},
        "Statistics": {"delta_time": float(statistics_ratio)},
        "Gravity": gravity, **sections})
    return layer


def box_ic(cosmology, convention: str, box_size: float, positions, velocities,
           masses, part_type, softening, parameters: dict, physics: dict,
           internal_energy=None, smoothing_length=None, ids=None,
           extra_header: dict | None = None) -> SceneIC:
    """A comoving box's :class:`SceneIC` from h-free values at a_begin, in ``convention``.

    Parameters
    ----------
    cosmology : Cosmology
        Its ``a_begin`` is the IC's ``Header/Time``, its ``h`` the h of the ``gadget`` file.
    convention : {"swift", "gadget"}
        See the module docstring.
    box_size : float
        h-free comoving box.
    positions, velocities : (N, 3) arrays
        Comoving positions (in the box) and peculiar velocities, h-free.
    masses : float or (N,) array
    part_type : int or (N,) array
        GAS or DARK_MATTER, for all particles or each.
    softening : float or (N,) array
        Comoving Plummer-equivalent softening (h-free), the ``Softening`` field.
    internal_energy, smoothing_length : arrays of the gas particles (input order)
        Physical u and comoving support radius.
    ids : (N,) array or None
        ParticleIDs (default 1..N in input order).
    extra_header : dict or None
        Further ``/Header`` attributes.
    """
    a, h = cosmology.a_begin, cosmology.h
    n = len(positions)
    part_type = np.broadcast_to(np.asarray(part_type, np.int8), (n,))
    holds_gas = bool(np.any(part_type == GAS))
    fields = {"Coordinates": positions, "Masses": np.broadcast_to(masses, (n,)),
              "Softening": np.broadcast_to(np.asarray(softening, np.float64), (n,)),
              "BoxSize": np.array(box_size)}
    velocities = np.asarray(velocities, dtype=np.float64)
    if holds_gas:
        fields.update(InternalEnergy=internal_energy, SmoothingLength=smoothing_length)
    header_cosmology = None
    extra_header = dict(extra_header or {})
    if convention == "gadget":
        fields = h_scaled_fields(fields, h)
        velocities = gadget_from_peculiar_velocity(velocities, a)
        header_cosmology = {"Omega0": cosmology.Omega_m, "OmegaLambda": cosmology.Omega_lambda,
                            "HubbleParam": h}
        extra_header["OmegaBaryon"] = np.float64(cosmology.Omega_b)
    gas = {name: fields[name] for name in ("InternalEnergy", "SmoothingLength") if holds_gas}
    particles = Particles.from_arrays(fields["Coordinates"], velocities, fields["Masses"],
                                      part_type=part_type, ids=ids,
                                      softening=fields["Softening"], **gas)
    return SceneIC(particles=particles, units=cosmology.units, parameters=parameters,
                   box_size=float(fields["BoxSize"]), time=a, redshift=1.0 / a - 1.0,
                   header_cosmology=header_cosmology, extra_header=extra_header or None,
                   physics=dict(physics))


__all__ = ["MPC_UNITS", "CONVENTIONS", "GAMMA", "box_cosmology",
           "box_ic", "box_parameter_layer", "check_convention", "first_output", "hubble_of",
           "internal_energy_from_temperature", "lagrangian_coordinates", "lattice",
           "mean_comoving_density", "minimum_image", "temperature_from_internal_energy"]
