"""Conventions of cosmological IC files: h-factors, the sqrt(a) of GADGET velocities, the internal
velocity variable, and the cosmology a GADGET-format header states (DESIGN §2.5, §3.2).

Purpose
-------
Pure functions on numpy arrays (nothing here reads a file or changes its input), for the IC
reader and the snapshot writer of comoving runs:

- :func:`h_free_fields` / :func:`h_scaled_fields`: SWIFT's ``InitialConditions:
  cleanup_h_factors`` and its inverse (GADGET's h-units);
- :func:`peculiar_from_gadget_velocity` / :func:`gadget_from_peculiar_velocity`: SWIFT's
  ``InitialConditions: cleanup_velocity_factors`` and its inverse;
- :func:`momentum_from_peculiar_velocity` / :func:`peculiar_velocity_from_momentum`: peculiar
  velocity to galsph's internal velocity variable p = a² dx/dt and back;
- :func:`cleaned_ic_fields`: what SWIFT does to an IC's fields with the two flags;
- :func:`cosmology_from_header`: the ``Cosmology`` parameters a GADGET-format header states.

The facts (read in the sources named; the code is ours)
--------------------------------------------------------
SWIFT (SWIFTSIM/swiftsim at 614e4fe6cc07, 2021-07-14):

- ``doc/RTD/source/InitialConditions/index.rst`` ("the interesting part", ll. 145-186): in
  cosmological runs SWIFT's IC ``Coordinates`` and ``SmoothingLength`` are comoving, its
  ``Velocities`` are **peculiar velocities** ("different from GADGET which uses peculiar
  velocities divided by sqrt(a)"), ``InternalEnergy`` is the **physical** specific energy, and
  every quantity is "h-free" (Mpc, not Mpc/h). ``cleanup_h_factors: 1`` converts GADGET's
  h-full values to h-free ones, the header's BoxSize included; ``cleanup_velocity_factors: 1``
  undoes the sqrt(a). ``doc/RTD/source/ParameterFiles/parameter_description.rst``
  (InitialConditions, ll. 640-650): both default to 0; "the h-factors are self-consistently
  removed according to their units and this is applied to all the quantities irrespective of
  particle types".
- The power of h per quantity: ``src/units.c``, ``units_general_h_factor`` (ll. 533-542): the
  exponent is **minus the sum of the quantity's mass, length and time exponents**; ``src/
  single_io.c``, ``read_array_single`` (ll. 179-195): every dataset read is multiplied by
  h^exponent, after the IC-to-internal unit conversion. So (GADGET's unit time is (UnitLength/h)
  / UnitVelocity): length, smoothing length, BoxSize h⁻¹; mass h⁻¹; velocity h⁰; specific
  energy and potential h⁰; density h²; acceleration h¹; time h⁻¹; entropy per unit mass
  A = P / ρ^γ (mass 1-γ, length 3γ-1, time -2) h^(2-2γ). SWIFT reads, for gas, Coordinates,
  Velocities, Masses, SmoothingLength, InternalEnergy, ParticleIDs (no units), Accelerations and
  Density (``src/hydro/Gadget2/hydro_io.h``, ``hydro_read_particles``), for dark matter
  Coordinates, Velocities, Masses, ParticleIDs (``src/gravity/*/gravity_io.h``).
- BoxSize: ``src/single_io.c`` ll. 518-523 divide it by h with ``cleanup_h_factors``.
- ``cleanup_velocity_factors``: ``src/single_io.c`` ll. 197-209 multiply the dataset named
  ``Velocities`` (every particle type) by **sqrt(a)** when a != 1: GADGET's u = sqrt(a) dx/dt
  becomes the peculiar velocity v = a dx/dt.
- Which h and a: ``examples/main.c`` ll. 979-982 read the two flags and ll. 1147-1165 pass
  ``cosmo.h`` and ``cosmo.a``, the ``Cosmology`` section's h and a_begin, not the IC header's.
  Without ``--cosmology``, ``cosmology_init_no_cosmo`` (``src/cosmology.c`` ll. 919, 941) sets
  h = 1 and a = 1, so neither flag changes anything.
- SWIFT's internal velocity: ``theory/Cosmology/coordinates.tex`` l. 46 defines the code's
  velocity v' = a² dx'/dt ("not the peculiar velocities ... also differ from the convention used
  in GADGET snapshots (sqrt(a) dx'/dt)", l. 57); ``src/space_first_init.c`` ll. 57 and 83-87
  (gas), 185-192 (gravity particles) multiply the IC (peculiar) velocities by a on start-up, and
  the snapshot writers multiply by 1/a (``convert_part_vel`` in ``src/hydro/Gadget2/
  hydro_io.h``), so SWIFT snapshots hold peculiar velocities a dx/dt.

GADGET-2 (Springel 2005; read in the copy of GADGET-2.0.7 in Alisahhh/N-body, ``Gadget2/``):

- ``init.c``: with ComovingIntegrationOn the IC velocities are multiplied by sqrt(a) · a, so the
  internal ``P.Vel`` is a² dx/dt (the same variable as SWIFT's v' and galsph's p) and the IC's
  ``Velocities`` are u = sqrt(a) dx/dt = v_pec / sqrt(a); the IC's internal energy is physical
  (the entropy is computed from it with the physical density ρ' / a³).
- ``io.c``, ``fill_write_buffer``: snapshots write ``Velocities`` = P.Vel · a^(-3/2) = sqrt(a)
  dx/dt, the physical ``InternalEnergy`` and the comoving ``Density``.
- The h-units: ``allvars.h`` defines HUBBLE = 3.2407789e-18 "in h/sec" and ``begrun.c`` sets
  the code's H0 to HUBBLE × UnitTime_in_s, i.e. 100 km/s/Mpc with no h, so GADGET's lengths are
  in UnitLength/h, masses in UnitMass/h and times in UnitTime/h (velocities and specific
  energies carry no h), which is what ``cleanup_h_factors`` undoes.

galsph (DESIGN §2.5): internal velocity p = a² dx/dt, so p = a · v_pec = a^(3/2) · u.

Parameters read: none (callers pass ``Cosmology: h, a_begin`` and the two
``InitialConditions`` flags).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

#: (length, mass, time) exponents of the dimensions of each field galsph reads or writes (and of
#: the header's BoxSize); Entropy's depend on gamma (:func:`h_factor_exponent`).
FIELD_DIMENSIONS = {
    "Coordinates": (1, 0, 0),
    "SmoothingLength": (1, 0, 0),
    "Softening": (1, 0, 0),
    "BoxSize": (1, 0, 0),
    "Velocities": (1, 0, -1),
    "Masses": (0, 1, 0),
    "InternalEnergy": (2, 0, -2),
    "Potential": (2, 0, -2),
    "Density": (-3, 1, 0),
    "WeightedDensity": (-3, 1, 0),
    "Pressure": (-1, 1, -2),
    "Acceleration": (1, 0, -2),
}
#: Fields without units (left alone).
DIMENSIONLESS_FIELDS = ("ParticleIDs", "DiffusionAlpha")


def h_factor_exponent(name: str, gamma: float = 5.0 / 3.0) -> float:
    """The power of h that takes a field from GADGET's h-units to h-free units (SWIFT's rule).

    Minus the sum of the field's length, mass and time exponents (SWIFT ``src/units.c``,
    ``units_general_h_factor``): lengths -1, masses -1, velocities 0, densities +2.

    Parameters
    ----------
    name : str
        A field name of :data:`FIELD_DIMENSIONS`, ``Entropy`` (A = P / rho^gamma: length
        3 gamma - 1, mass 1 - gamma, time -2) or ``ParticleIDs`` (0).
    gamma : float, optional
        Adiabatic index, for ``Entropy``.

    Raises
    ------
    KeyError
        An unknown field, naming the known ones.
    """
    if name in DIMENSIONLESS_FIELDS:
        return 0.0
    if name == "Entropy":
        length, mass, time = 3.0 * gamma - 1.0, 1.0 - gamma, -2.0
    elif name in FIELD_DIMENSIONS:
        length, mass, time = FIELD_DIMENSIONS[name]
    else:
        known = ", ".join((*FIELD_DIMENSIONS, "Entropy", *DIMENSIONLESS_FIELDS))
        raise KeyError(f"no h-factor rule for field {name!r}; known: {known}")
    return -float(length + mass + time)


def _check_positive(name, value):
    if not (np.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a positive number, got {value!r}")


def _scaled_by_h(fields, h, gamma, sign):
    _check_positive("h", h)
    scaled = {}
    for name, values in fields.items():
        if name in DIMENSIONLESS_FIELDS:
            scaled[name] = np.array(values, copy=True)
        else:
            exponent = sign * h_factor_exponent(name, gamma)
            scaled[name] = np.asarray(values, dtype=np.float64) * h ** exponent
    return scaled


def h_free_fields(fields: Mapping, h: float, gamma: float = 5.0 / 3.0) -> dict:
    """Fields in GADGET's h-units turned h-free (``InitialConditions: cleanup_h_factors``).

    Each field is multiplied by h^e, e from :func:`h_factor_exponent`: coordinates, smoothing
    lengths, softenings and BoxSize are divided by h, masses divided by h, densities multiplied
    by h², velocities and specific energies unchanged (SWIFT ``src/single_io.c``).

    Parameters
    ----------
    fields : mapping of str to array_like
        Field name (galsph/GADGET names, ``BoxSize`` allowed) to values in h-units.
    h : float
        Reduced Hubble constant (``Cosmology: h``).
    gamma : float, optional
        Adiabatic index (for an ``Entropy`` field).

    Returns
    -------
    dict of str to ndarray
        New float64 arrays; the input is not changed.
    """
    return _scaled_by_h(fields, h, gamma, +1)


def h_scaled_fields(fields: Mapping, h: float, gamma: float = 5.0 / 3.0) -> dict:
    """The inverse of :func:`h_free_fields`: h-free fields written in GADGET's h-units
    (lengths in UnitLength/h, masses in UnitMass/h, ...), as GADGET-format snapshots hold them."""
    return _scaled_by_h(fields, h, gamma, -1)


def peculiar_from_gadget_velocity(velocities, a: float):
    """Peculiar velocity v = a dx/dt from GADGET's u = sqrt(a) dx/dt: v = sqrt(a) u
    (``InitialConditions: cleanup_velocity_factors``; SWIFT ``src/single_io.c``)."""
    _check_positive("a", a)
    return np.sqrt(a) * np.asarray(velocities, dtype=np.float64)


def gadget_from_peculiar_velocity(velocities, a: float):
    """GADGET's velocity u = sqrt(a) dx/dt = v / sqrt(a) from the peculiar velocity v (what
    GADGET-format snapshots hold; GADGET-2 ``io.c``)."""
    _check_positive("a", a)
    return np.asarray(velocities, dtype=np.float64) / np.sqrt(a)


def momentum_from_peculiar_velocity(velocities, a: float):
    """galsph's internal velocity variable p = a² dx/dt = a v from the peculiar velocity v
    (SWIFT's v' and GADGET-2's P.Vel; SWIFT ``src/space_first_init.c``)."""
    _check_positive("a", a)
    return a * np.asarray(velocities, dtype=np.float64)


def peculiar_velocity_from_momentum(momenta, a: float):
    """The peculiar velocity v = p / a from galsph's internal p = a² dx/dt."""
    _check_positive("a", a)
    return np.asarray(momenta, dtype=np.float64) / a


def cleaned_ic_fields(fields: Mapping, *, h: float, a: float, cleanup_h_factors: int = 0,
                      cleanup_velocity_factors: int = 0, gamma: float = 5.0 / 3.0) -> dict:
    """An IC's fields (and ``BoxSize``) as SWIFT reads them with the two cleanup flags.

    Apply after the conversion to internal units (SWIFT's order; the factors commute with it).
    With ``cleanup_h_factors`` every field is made h-free (:func:`h_free_fields`); with
    ``cleanup_velocity_factors`` ``Velocities`` (GADGET's u) become peculiar velocities
    (:func:`peculiar_from_gadget_velocity`). The result's velocities are peculiar in either
    case; the integrator's p = a v is :func:`momentum_from_peculiar_velocity`.

    Parameters
    ----------
    fields : mapping of str to array_like
        Field name to values (galsph/GADGET names; ``BoxSize`` allowed).
    h, a : float
        ``Cosmology: h`` and ``Cosmology: a_begin`` (as in SWIFT, the run's values, not the
        header's).
    cleanup_h_factors, cleanup_velocity_factors : int, optional
        The ``InitialConditions`` flags (0 or 1).
    gamma : float, optional
        Adiabatic index (for an ``Entropy`` field).

    Returns
    -------
    dict of str to ndarray
        New arrays; the input is not changed.
    """
    for name, flag in (("cleanup_h_factors", cleanup_h_factors),
                       ("cleanup_velocity_factors", cleanup_velocity_factors)):
        if flag not in (0, 1):
            raise ValueError(f"InitialConditions:{name} must be 0 or 1, got {flag!r}")
    _check_positive("a", a)
    if cleanup_h_factors:
        cleaned = h_free_fields(fields, h, gamma)
    else:
        cleaned = {name: np.array(values, dtype=None if name in DIMENSIONLESS_FIELDS
                                  else np.float64, copy=True)
                   for name, values in fields.items()}
    if cleanup_velocity_factors and "Velocities" in cleaned:
        cleaned["Velocities"] = peculiar_from_gadget_velocity(cleaned["Velocities"], a)
    return cleaned


def _scalar(value):
    """An HDF5 attribute (scalar or one-element array) as a float."""
    return float(np.asarray(value, dtype=np.float64).reshape(-1)[0])


def cosmology_from_header(header: Mapping) -> dict | None:
    """The ``Cosmology`` parameters a GADGET-format IC header states, or None.

    MUSIC, monofonIC and N-GenIC write ``Omega0`` (all matter), ``OmegaLambda``,
    ``HubbleParam``, ``Time`` (the scale factor) and, some of them, ``OmegaBaryon``.

    Parameters
    ----------
    header : mapping
        The ``/Header`` attributes (e.g. ``dict(file["Header"].attrs)``).

    Returns
    -------
    dict or None
        ``{"h", "Omega_cdm", "Omega_b", "Omega_lambda"}`` and ``"a_begin"`` (when ``Time`` is
        positive), with Omega_cdm = Omega0 - OmegaBaryon and Omega_b = OmegaBaryon (0 when the
        header has none); None when the header has no ``Omega0`` or it is 0 (not a
        cosmological file).

    Raises
    ------
    ValueError
        ``Omega0`` is set but ``HubbleParam`` or ``OmegaLambda`` is missing, or a value is out
        of range (HubbleParam <= 0, OmegaBaryon outside [0, Omega0]).
    """
    if "Omega0" not in header or _scalar(header["Omega0"]) == 0:
        return None
    omega_matter = _scalar(header["Omega0"])
    for key in ("HubbleParam", "OmegaLambda"):
        if key not in header:
            raise ValueError(f"Header/Omega0 = {omega_matter} but Header/{key} is missing")
    h = _scalar(header["HubbleParam"])
    if not h > 0:
        raise ValueError(f"Header/HubbleParam = {h} must be positive")
    omega_baryon = _scalar(header["OmegaBaryon"]) if "OmegaBaryon" in header else 0.0
    if not 0 <= omega_baryon <= omega_matter:
        raise ValueError(f"Header/OmegaBaryon = {omega_baryon} must lie in [0, Omega0 = "
                         f"{omega_matter}]")
    cosmology = {"h": h, "Omega_cdm": omega_matter - omega_baryon, "Omega_b": omega_baryon,
                 "Omega_lambda": _scalar(header["OmegaLambda"])}
    if "Time" in header and _scalar(header["Time"]) > 0:
        cosmology["a_begin"] = _scalar(header["Time"])
    return cosmology
