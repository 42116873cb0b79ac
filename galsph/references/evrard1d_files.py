"""The Evrard reference's text files: writing a solution of :mod:`galsph.references.evrard1d`
and reading the shipped tables back (``tests/data/evrard1d_*.txt``).

Each file has a ``#`` header with the solver's settings, the command that regenerates it and a
``# columns:`` line naming the columns; the energy file holds ``time E_kin E_thermal
E_potential E_total``, each profile file ``r rho v_r P A mass`` at one time.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from galsph.references.evrard1d import (DEFAULT_DIRECTORY, ENERGY_COLUMNS, ENERGY_FILE,
                                        PROFILE_COLUMNS, PROFILE_FILE_PATTERN,
                                        REGENERATE_COMMAND)


def _header_lines(solution, columns):
    s = solution.settings
    return [
        "Evrard (1988) collapse: 1D spherical Lagrangian reference (galsph.references.evrard1d)",
        "units G = M = R = 1; rho(r) = 1 / (2 pi r), u0 = {u0:g}, gamma = {gamma:.10g}, at rest"
        .format(**s),
        "staggered Lagrangian grid, enclosed-mass gravity, von Neumann-Richtmyer viscosity,",
        "compatible-energy predictor-corrector (Caramana et al. 1998); see the module docstring",
        "settings: " + ", ".join(f"{key}={value!r}" for key, value in s.items()
                                 if key != "profile_times"),
        f"steps: {solution.n_steps}, wall time: {solution.wall_seconds:.1f} s",
        f"regenerate: {REGENERATE_COMMAND}",
        "columns: " + " ".join(columns),
    ]


def write_reference(solution, directory, max_profile_rows=1000):
    """Write the energy history and the profiles of ``solution`` as text files.

    Parameters
    ----------
    solution : EvrardSolution
    directory : str or Path
        Created if missing. Files: ``evrard1d_energy.txt`` (columns ``time E_kin E_thermal
        E_potential E_total``) and ``evrard1d_profiles_tX.XX.txt`` per profile time (columns
        ``r rho v_r P A mass``), each with a ``#`` header of the settings and how to regenerate.
    max_profile_rows : int
        Profiles with more shells are thinned to every k-th shell (the outermost always kept),
        to keep each file small (~100 kB at 1000 rows).

    Returns
    -------
    list of Path
        The files written.
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    written = []
    path = directory / ENERGY_FILE
    table = np.column_stack([solution.energy[name] for name in ENERGY_COLUMNS])
    np.savetxt(path, table, fmt="%.10e", header="\n".join(_header_lines(solution,
                                                                        ENERGY_COLUMNS)))
    written.append(path)
    for profile_time, profile in sorted(solution.profiles.items()):
        n = profile["r"].shape[0]
        stride = max(1, int(math.ceil(n / max_profile_rows)))
        rows = np.arange(n - 1, -1, -stride)[::-1]
        table = np.column_stack([profile[name][rows] for name in PROFILE_COLUMNS])
        lines = _header_lines(solution, PROFILE_COLUMNS)
        lines.insert(-1, f"time: {profile_time:.6g}; every {stride}-th shell of {n}, "
                         "at shell centres; A = P / rho^gamma, mass = enclosed mass")
        path = directory / PROFILE_FILE_PATTERN.format(time=profile_time)
        np.savetxt(path, table, fmt="%.8e", header="\n".join(lines))
        written.append(path)
    return written


def _read_table(path):
    """Columns of a reference text file, named by its ``# columns:`` header line."""
    columns = None
    with open(path) as handle:
        for line in handle:
            if not line.startswith("#"):
                break
            if line.startswith("# columns:"):
                columns = line.split(":", 1)[1].split()
    if columns is None:
        raise ValueError(f"{path}: no '# columns:' header line")
    data = np.loadtxt(path, comments="#", ndmin=2)
    if data.shape[1] != len(columns):
        raise ValueError(f"{path}: {data.shape[1]} columns but the header names {len(columns)}")
    return {name: data[:, k].copy() for k, name in enumerate(columns)}


def load_reference(directory=None):
    """Read the shipped (or any written) Evrard reference.

    Parameters
    ----------
    directory : str or Path, optional
        Where the files are; default: the repository's ``tests/data``.

    Returns
    -------
    energy : dict of str to ndarray
        ``time``, ``E_kin``, ``E_thermal``, ``E_potential``, ``E_total``.
    profiles : dict of float to dict of str to ndarray
        Time -> ``r``, ``rho``, ``v_r``, ``P``, ``A``, ``mass``, for every profile file found.
    """
    directory = DEFAULT_DIRECTORY if directory is None else Path(directory)
    energy_path = directory / ENERGY_FILE
    if not energy_path.is_file():
        raise FileNotFoundError(f"no Evrard reference at {energy_path}; make it with "
                                f"{REGENERATE_COMMAND}")
    energy = _read_table(energy_path)
    profiles = {}
    for path in sorted(directory.glob("evrard1d_profiles_t*.txt")):
        match = re.fullmatch(r"evrard1d_profiles_t(\d+\.\d+)\.txt", path.name)
        if match:
            profiles[float(match.group(1))] = _read_table(path)
    return energy, profiles
