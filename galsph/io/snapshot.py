"""Writing snapshots and IC files: GADGET-flavour HDF5 that yt and pynbody load (DESIGN §3.2).

Layout
------
``/Header``: ``NumPart_ThisFile``, ``NumPart_Total``, ``NumPart_Total_HighWord`` (length 6,
uint32 as GADGET-2; ``NumPart_ThisFile`` becomes uint64 only past 2**32 particles of a type),
``MassTable`` (6 zeros: masses are per particle), ``Time``, ``Redshift``, ``BoxSize`` (scalar, 0
when not periodic; a non-cubic box is written as a 3-vector, which yt's Gadget frontend cannot
read), ``NumFilesPerSnapshot`` = 1, ``Flag_Entropy_ICs``, ``Flag_DoublePrecision`` = 1,
``Code`` = b"galsph"; ``Omega0``, ``OmegaLambda``, ``HubbleParam`` only for comoving runs
(``cosmology`` given). They are what makes yt and pynbody switch to comoving, h-scaled units
(lengths kpccm/h, masses 1e10 Msun/h, velocities sqrt(a) dx/dt), so they must be absent otherwise.

``/Units``: ``UnitLength_in_cm``, ``UnitMass_in_g``, ``UnitVelocity_in_cm_per_s``,
``UnitTime_in_s``.

``/Parameters``: every parameter as attribute ``Section:key`` and every resolved choice as
``Physics:<name>``, each a fixed-length bytes string of its YAML form (None -> b"null"), so
:func:`galsph.io.ic.read_ic` restores them exactly. For comoving runs the cosmology attributes are
repeated here under their GADGET-4 names, because pynbody reads ``HubbleParam``, ``Omega0``,
``BoxSize`` and ``Time_GYR`` from ``/Parameters`` (not ``/Header``) once that group is non-empty;
so ``BoxSize`` (periodic cubic boxes) and, for non-comoving runs, ``Time_GYR`` (the time in Gyr) are
written there too. Attributes without a colon are not parameters and ``read_ic`` skips them.

``/PartType0`` (only with gas): ``Coordinates``, ``Velocities``, ``Masses``, ``ParticleIDs``
(uint64), ``InternalEnergy``, ``Entropy``, ``Density``, ``SmoothingLength`` (kernel support radius),
``Potential``, ``Acceleration``, ``Softening`` (Plummer-equivalent epsilon). ``/PartType1``
(only with dark matter): ``Coordinates``, ``Velocities``, ``Masses``, ``ParticleIDs``,
``Potential``, ``Acceleration``, ``Softening``. All floats float64.

Never written: ``Code = "SWIFT"``, a ``Constants`` group, ``Config/VORONOI`` (yt would hand the file
to its SWIFT, OWLS or Arepo frontend).

Readers: yt (4.4) ignores ``/Units`` for Gadget HDF5 files and assumes 1 kpc, 1e10 Msun, 1 km/s for
non-cosmological files, i.e. galsph's default units; for any other units pass
``unit_base=galsph.io.snapshot.yt_unit_base(path)`` to ``yt.load``. pynbody reads ``/Units``.

Writes are atomic: the file is written to a temporary file in the same directory, flushed to disk
and renamed over ``path``; on any error the temporary file is removed and a previous file is left
untouched.
"""

from __future__ import annotations

import os
import tempfile

import h5py
import numpy as np
import yaml

from galsph.config import flatten_parameters
from galsph.io.ic import InitialConditions, read_ic
from galsph.particles import ALL_TYPE_FIELDS, DARK_MATTER, GAS, GAS_FIELDS, Particles
from galsph.units import GYR_IN_S, UnitSystem

CODE_NAME = b"galsph"
GAS_DATASETS = ("Coordinates", "Velocities", "Masses", "ParticleIDs", "InternalEnergy", "Entropy",
                "Density", "SmoothingLength", "Pressure", "Potential", "Acceleration",
                "Softening")
#: Gas datasets written only when the run's scheme fills them (the hydro stage names them in
#: ``particles.extra_gas_datasets``): pressure-entropy SPH's weighted density, SPHENIX
#: conduction's alpha_D.
OPTIONAL_GAS_DATASETS = ("WeightedDensity", "DiffusionAlpha")
DM_DATASETS = ("Coordinates", "Velocities", "Masses", "ParticleIDs", "Potential", "Acceleration",
               "Softening")
COSMOLOGY_KEYS = ("Omega0", "OmegaLambda", "HubbleParam")


def yaml_text(value) -> bytes:
    """The one-line YAML form of a parameter value as bytes (None -> b"null")."""
    text = yaml.safe_dump(_plain(value), default_flow_style=True, width=float("inf"))
    text = text.strip()
    if text.endswith("\n..."):  # YAML's end-of-document marker after a bare scalar
        text = text[: -len("\n...")]
    return text.encode()


def _plain(value):
    """numpy scalars and arrays as Python values, so that safe YAML can write them."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def _attribute(value):
    """Strings as fixed-length bytes (np.bytes_), everything else unchanged."""
    if isinstance(value, str):
        return np.bytes_(value.encode())
    if isinstance(value, bytes):
        return np.bytes_(value)
    return value


def _header_box_size(box_size):
    if box_size is None:
        return np.float64(0.0)
    box = np.asarray(box_size, dtype=np.float64).reshape(-1)
    if box.size == 1 or (box.size == 3 and np.all(box == box[0])):
        return np.float64(box[0])
    if box.size == 3:
        return box  # non-cubic: a 3-vector (SWIFT style); yt's Gadget frontend cannot read it
    raise ValueError(f"box_size must be a scalar or a 3-vector, got {box.size} values")


def _number_array(counts):
    """NumPart_* as GADGET-2 writes them: uint32 low words and high words."""
    counts = np.asarray(counts, dtype=np.uint64)
    low = (counts & np.uint64(0xFFFFFFFF)).astype(np.uint32)
    high = (counts >> np.uint64(32)).astype(np.uint32)
    this_file = counts.astype(np.uint32) if np.all(high == 0) else counts
    return this_file, low, high


def _check_particles(particles: Particles):
    n, n_gas = particles.n, particles.n_gas
    for name, (width, _) in ALL_TYPE_FIELDS.items():
        expected = (n, width) if width else (n,)
        if np.shape(getattr(particles, name)) != expected:
            raise ValueError(f"write_snapshot: particles.{name} has shape "
                             f"{np.shape(getattr(particles, name))}, expected {expected}")
    for name in particles.gas_field_names:
        width = GAS_FIELDS[name][0]
        expected = (n_gas, width) if width else (n_gas,)
        if np.shape(getattr(particles, name)) != expected:
            raise ValueError(f"write_snapshot: particles.{name} has shape "
                             f"{np.shape(getattr(particles, name))}, expected {expected}")


def _particle_datasets(particles: Particles, part_type: int):
    rows = particles.type_slice(part_type)
    names = GAS_DATASETS if part_type == GAS else DM_DATASETS
    if part_type == GAS:
        names = names + tuple(name for name in getattr(particles, "extra_gas_datasets", ())
                              if name in OPTIONAL_GAS_DATASETS)
    for name in names:
        values = getattr(particles, name)
        if name not in GAS_FIELDS:
            values = values[rows]
        dtype = np.uint64 if name == "ParticleIDs" else np.float64
        yield name, np.ascontiguousarray(values, dtype=dtype)


def _write_contents(handle, particles, time, units, parameters, physics, box_size, redshift,
                    cosmology, flag_entropy, extra_header, compression=None):
    counts = [particles.n_gas, particles.n_dm, 0, 0, 0, 0]
    this_file, total, high_word = _number_array(counts)
    header = handle.create_group("Header")
    attrs = {
        "NumPart_ThisFile": this_file,
        "NumPart_Total": total,
        "NumPart_Total_HighWord": high_word,
        "MassTable": np.zeros(6, dtype=np.float64),
        "Time": np.float64(time),
        "Redshift": np.float64(0.0 if redshift is None else redshift),
        "BoxSize": _header_box_size(box_size),
        "NumFilesPerSnapshot": np.int32(1),
        "Flag_Entropy_ICs": np.int32(flag_entropy),
        "Flag_DoublePrecision": np.int32(1),
        "Code": np.bytes_(CODE_NAME),
    }
    if cosmology is not None:
        for key in COSMOLOGY_KEYS:
            attrs[key] = np.float64(cosmology[key])
    for key, value in (extra_header or {}).items():
        if key in attrs:
            raise ValueError(f"write_snapshot: extra_header may not replace Header/{key}")
        attrs[key] = _attribute(value)
    for key, value in attrs.items():
        header.attrs[key] = value

    unit_group = handle.create_group("Units")
    unit_group.attrs["UnitLength_in_cm"] = np.float64(units.length_cgs)
    unit_group.attrs["UnitMass_in_g"] = np.float64(units.mass_cgs)
    unit_group.attrs["UnitVelocity_in_cm_per_s"] = np.float64(units.velocity_cgs)
    unit_group.attrs["UnitTime_in_s"] = np.float64(units.time_cgs)

    parameter_group = handle.create_group("Parameters", track_order=True)
    for name, value in flatten_parameters(parameters or {}).items():
        parameter_group.attrs[name] = np.bytes_(yaml_text(value))
    for name, value in (physics or {}).items():
        parameter_group.attrs[f"Physics:{name}"] = np.bytes_(yaml_text(value))
    # GADGET-4 names, for pynbody: once /Parameters is non-empty it reads these from there only.
    if cosmology is not None:
        for key in COSMOLOGY_KEYS:
            parameter_group.attrs[key] = np.float64(cosmology[key])
    else:  # without it pynbody reports the age of its default universe as the time
        parameter_group.attrs["Time_GYR"] = np.float64(time * units.time_cgs / GYR_IN_S)
    if np.ndim(attrs["BoxSize"]) == 0 and attrs["BoxSize"] > 0:
        parameter_group.attrs["BoxSize"] = attrs["BoxSize"]

    for part_type, count in ((GAS, particles.n_gas), (DARK_MATTER, particles.n_dm)):
        if not count:
            continue
        group = handle.create_group(f"PartType{part_type}")
        for name, values in _particle_datasets(particles, part_type):
            group.create_dataset(name, data=values, compression=compression,
                                 shuffle=compression is not None)


def public_file_mode() -> int:
    """The mode a plain ``open(..., "w")`` would give a new file: 0666 minus the umask."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def write_snapshot(path, particles: Particles, *, time: float, units: UnitSystem,
                   parameters: dict | None, physics: dict | None, box_size=None,
                   redshift: float | None = None, cosmology: dict | None = None,
                   flag_entropy: int = 0, extra_header: dict | None = None,
                   compression: str | None = None) -> None:
    """Write a snapshot or IC file atomically (GADGET-flavour HDF5, DESIGN §3.2).

    Parameters
    ----------
    path : str or os.PathLike
        Destination; replaced atomically (temporary file + rename) when it exists.
    particles : Particles
        The particles, in ``units``.
    time : float
        Simulation time (the scale factor in comoving runs).
    units : UnitSystem
        The units the values are in, written to ``/Units``.
    parameters : dict or None
        Parameter tree ``{section: {key: value}}``; each becomes ``/Parameters`` attribute
        ``Section:key`` holding its YAML text.
    physics : dict or None
        Resolved choices (kernel, scheme, switches); attributes ``Physics:<name>``.
    box_size : float, (3,) array or None
        Periodic box; ``None`` writes ``BoxSize = 0`` (not periodic).
    redshift : float or None
        ``Header/Redshift``; 0 when not given.
    cosmology : dict or None
        ``{"Omega0", "OmegaLambda", "HubbleParam"}`` for comoving runs only.
    flag_entropy : int
        ``Header/Flag_Entropy_ICs``.
    extra_header : dict or None
        Additional ``/Header`` attributes (strings become fixed-length bytes); may not replace
        the standard ones or set ``Code``.
    compression : str or None
        h5py filter of the particle datasets (``"gzip"`` for IC files; None, the default, for
        run outputs, whose write time it would raise).
    """
    path = os.fspath(path)
    _check_particles(particles)
    if cosmology is not None:
        missing = [k for k in COSMOLOGY_KEYS if k not in cosmology]
        if missing:
            raise ValueError(f"write_snapshot: cosmology lacks {', '.join(missing)}")
    directory = os.path.dirname(os.path.abspath(path))
    descriptor, temporary = tempfile.mkstemp(dir=directory, prefix=f".{os.path.basename(path)}.",
                                             suffix=".tmp")
    os.close(descriptor)
    try:
        with h5py.File(temporary, "w") as handle:
            _write_contents(handle, particles, time, units, parameters, physics, box_size,
                            redshift, cosmology, flag_entropy, extra_header, compression)
        with open(temporary, "rb+") as stream:
            os.fsync(stream.fileno())
        os.chmod(temporary, public_file_mode())  # mkstemp makes it private (0600)
        os.replace(temporary, path)
    except BaseException:
        if os.path.exists(temporary):
            os.remove(temporary)
        raise


def read_snapshot(path) -> InitialConditions:
    """Read a galsph snapshot; a galsph snapshot is a valid IC file, so this is :func:`read_ic`."""
    return read_ic(path)


def yt_unit_base(path) -> dict:
    """The ``unit_base`` argument yt's Gadget frontend needs for a file's ``/Units``.

    Only needed when the file is not in galsph's default units (kpc, 1e10 Msun, km/s), which
    yt assumes: ``yt.load(path, unit_base=yt_unit_base(path))``.
    """
    with h5py.File(path, "r") as handle:
        attrs = handle["Units"].attrs
        return {key: float(attrs[key]) for key in
                ("UnitLength_in_cm", "UnitMass_in_g", "UnitVelocity_in_cm_per_s")}
