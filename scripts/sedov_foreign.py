"""A Sedov blast on a SWIFT-written IC, run with galsph's global defaults.

    python scripts/sedov_foreign.py [-n 40] [--inject 33] [--centre corner|particle]
                                    [--workdir DIR] [--candidates NAME ...] [-P SEC:KEY:VAL ...]

Writes the IC as SWIFT's ``examples/HydroTests/SedovBlast_3D/makeIC.py`` writes its own, but on a
cubic lattice instead of SWIFT's glass: Header ``BoxSize`` the 3-vector [1, 1, 1],
``NumPart_Total`` / ``NumPart_ThisFile`` / ``NumPart_Total_HighWord``, ``MassTable`` zeros,
``Flag_Entropy_ICs`` 0, ``NumFilesPerSnapshot`` 1, ``Dimension`` 3, a ``/Units`` group with
SWIFT's five keys all 1.0, and ``PartType0`` ``Coordinates`` (double), ``Velocities``,
``Masses``, ``SmoothingLength``, ``InternalEnergy`` (float32) and ``ParticleIDs`` (uint64).
SWIFT's makeIC also writes ``Density`` and ``MaterialIDs``, which a SWIFT run ignores (and
recomputes); they are left out, as in ``tests/test_foreign_ics.py``. n^3 particles of mass
1 / n^3, rho = 1; ``SmoothingLength`` in SWIFT's convention h = eta d with eta = 1.2348 (SWIFT's
48-neighbour cubic-spline value; the support 1.825742 h = 2.2545 d is galsph's own 48-neighbour
guess, so the two conventions agree).

Energy, as SWIFT's makeIC does it: the ``--inject`` particles nearest the centre (by distance,
ties in index order) get u = E / (N_inject m) *instead of* the ambient u (not added to it), every
other particle u_ambient = 1e-8. E = 1 is shared equally.

``--centre`` (the lattice's offset from the blast centre c = (1/2, 1/2, 1/2)):

- ``corner`` (default): points (i + 1/2) / n, so c is a lattice-cell corner (n even) and the
  nearest shells hold 8, 24, 24, 8, 48 ... particles: 33 = the 32 of the first two shells plus
  one of the third's 24 (the lowest index), a slightly lopsided deposit (3 % of E in one
  particle off the symmetric set), as SWIFT's argsort would do.
- ``particle``: points i / n, so a particle sits at c and the shells hold 1, 6, 12, 8, 6 ...:
  33 is exactly the particles within 2 d, a symmetric deposit.

Each run is ``galsph run IC -o OUT -P Physics:gravity:off -P InitialConditions:periodic:1``, unit
system of 1 (cgs), ``TimeIntegration:time_end 0.05``, ``Snapshots:delta_time 0.05``, the global
defaults otherwise, plus the candidate's or the command line's ``-P``. Measured at t = 0.05 with
the Sedov scene's own comparison (:func:`galsph.scenes.sedov.compare`: radial bins of width d,
the parabola-refined density peak and the half-jump front against R_s = xi0 (E t^2 / rho)^{1/5}
from :class:`galsph.references.sedov.SedovSolution`), |dE/E| from ``statistics.txt`` (rows at
t = 0 and 0.05 only: the statistics interval defaults to the snapshot interval), the wall time
of the ``galsph run`` subprocess (numba compilation included) and the number of steps in
``timesteps.txt``.

``--candidates``: run the named rows of :data:`CANDIDATES`, in that order (``defaults`` is the
baseline row); ``all`` runs every one. Without it, one run with the defaults plus any ``-P``.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np

from galsph.analysis import profiles
from galsph.references.sedov import SedovSolution
from galsph.scenes import sedov
from galsph.scenes.sod import cubic_lattice

RESOLUTION = 40
INJECT = 33
ENERGY = 1.0
DENSITY = 1.0
U_AMBIENT = 1e-8
GAMMA = 5.0 / 3.0
TIME_END = sedov.TIME_END
SWIFT_ETA = 1.2348
"""SWIFT's resolution eta: h = eta d, the 48-neighbour value of the cubic spline."""
BOUND = 0.05
"""The issue's bound on |peak radius / R_s - 1|."""

SWIFT_UNIT_KEYS = ("Unit length in cgs (U_L)", "Unit mass in cgs (U_M)",
                   "Unit time in cgs (U_t)", "Unit current in cgs (U_I)",
                   "Unit temperature in cgs (U_T)")

# what a SWIFT user types to run a SWIFT hydro test: the physics, the box and units of 1
HYDRO_ONLY = ["Physics:gravity:off", "InitialConditions:periodic:1",
              "InternalUnitSystem:UnitLength_in_cgs:1",
              "InternalUnitSystem:UnitMass_in_cgs:1",
              "InternalUnitSystem:UnitVelocity_in_cgs:1",
              f"TimeIntegration:time_end:{TIME_END!r}",
              f"Snapshots:delta_time:{TIME_END!r}"]

#: one global default changed per row (the issue's candidates)
CANDIDATES = {
    "defaults": [],
    "alpha1.6": ["SPH:viscosity_alpha:1.6"],
    "cullen_dehnen": ["SPH:viscosity_switch:cullen_dehnen"],
    "neighbours64": ["SPH:neighbours:64"],
    "neighbours32": ["SPH:neighbours:32"],
    "cfl0.0375": ["SPH:CFL_condition:0.0375"],
    "cfl0.15": ["SPH:CFL_condition:0.15"],
    "limiter0": ["TimeIntegration:limiter:0"],
}


def lattice(resolution: int, centre: str) -> np.ndarray:
    """The n^3 lattice points: c a cell corner (``corner``) or a particle (``particle``)."""
    d = 1.0 / resolution
    points = cubic_lattice((resolution,) * 3, d)
    if centre == "particle":
        points = points - 0.5 * d
    elif centre != "corner":
        raise ValueError(f"centre must be 'corner' or 'particle', got {centre!r}")
    return points


def internal_energy(positions, mass: float, inject: int) -> tuple[np.ndarray, np.ndarray]:
    """SWIFT makeIC's u: E / (inject m) in the ``inject`` particles nearest c, else u_ambient.

    Returns (u, the injected particles' radii / d sorted)."""
    radius = sedov.radius_of(positions)
    order = np.argsort(radius, kind="stable")
    u = np.full(len(positions), U_AMBIENT)
    u[order[:inject]] = ENERGY / (inject * mass)
    return u, radius[order[:inject + 1]]


def write_swift_ic(path, resolution: int = RESOLUTION, inject: int = INJECT,
                   centre: str = "corner") -> dict:
    """Write the SWIFT-layout IC (module docstring); returns a summary of the deposit."""
    n = resolution ** 3
    d = 1.0 / resolution
    positions = lattice(resolution, centre)
    mass = DENSITY * d ** 3
    u, radii = internal_energy(positions, mass, inject)
    with h5py.File(path, "w") as f:
        header = f.create_group("Header")
        header.attrs["BoxSize"] = [1.0, 1.0, 1.0]
        header.attrs["NumPart_Total"] = [n, 0, 0, 0, 0, 0]
        header.attrs["NumPart_Total_HighWord"] = [0, 0, 0, 0, 0, 0]
        header.attrs["NumPart_ThisFile"] = [n, 0, 0, 0, 0, 0]
        header.attrs["Time"] = 0.0
        header.attrs["NumFilesPerSnapshot"] = 1
        header.attrs["MassTable"] = [0.0] * 6
        header.attrs["Flag_Entropy_ICs"] = 0
        header.attrs["Dimension"] = 3
        units = f.create_group("Units")
        for key in SWIFT_UNIT_KEYS:
            units.attrs[key] = 1.0
        gas = f.create_group("PartType0")
        gas.create_dataset("Coordinates", data=positions, dtype="d")
        gas.create_dataset("Velocities", data=np.zeros((n, 3)), dtype="f")
        gas.create_dataset("Masses", data=np.full(n, mass), dtype="f")
        gas.create_dataset("SmoothingLength", data=np.full(n, SWIFT_ETA * d), dtype="f")
        gas.create_dataset("InternalEnergy", data=u, dtype="f")
        gas.create_dataset("ParticleIDs", data=np.arange(1, n + 1), dtype=np.uint64)
    # the last injected and the first ambient radius: equal means the set cuts a shell
    return {"n": n, "inject": inject, "centre": centre, "r_last_inject_d": radii[-2] / d,
            "r_first_ambient_d": radii[-1] / d,
            "E_total": float(np.sum(mass * u.astype(np.float32)))}


def run(ic, out, extra=()) -> float:
    """``galsph run`` with the hydro-only settings and ``extra`` -P's; returns its wall time."""
    settings = [arg for key in [*HYDRO_ONLY, *extra] for arg in ("-P", key)]
    command = [sys.executable, "-m", "galsph", "run", str(ic), "-o", str(out), *settings]
    start = time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True)
    wall = time.perf_counter() - start
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(command)} failed ({done.returncode}):\n{done.stderr}")
    if "warning" in done.stderr.lower():
        print(f"  [stderr of the run]: {done.stderr.strip()}")
    return wall


def measure(out, wall: float) -> dict:
    """The scene's comparison of ``out`` plus wall time and steps."""
    result = sedov.compare(out, energy=ENERGY)
    steps = profiles.read_timesteps(out)
    result["wall_s"] = wall
    result["steps"] = int(len(steps["step"]))
    return result


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-n", "--resolution", type=int, default=RESOLUTION,
                        help=f"particles per side (default {RESOLUTION})")
    parser.add_argument("--inject", type=int, default=INJECT,
                        help=f"particles sharing E (default {INJECT})")
    parser.add_argument("--centre", choices=("corner", "particle"), default="corner",
                        help="c a lattice-cell corner (points (i + 1/2)/n, default) or a "
                             "particle (points i/n)")
    parser.add_argument("--workdir", type=Path, default=Path("sedov_foreign_runs"),
                        help="where the IC and the run directories go")
    parser.add_argument("--candidates", nargs="+", metavar="NAME",
                        help=f"rows of CANDIDATES to run ({', '.join(CANDIDATES)}, or all)")
    parser.add_argument("-P", "--set", dest="extra", action="append", default=[],
                        metavar="SECTION:KEY:VALUE", help="extra galsph -P (one-run mode)")
    args = parser.parse_args(argv)
    if args.candidates:
        names = list(CANDIDATES) if "all" in args.candidates else args.candidates
        unknown = [name for name in names if name not in CANDIDATES]
        if unknown:
            parser.error(f"unknown candidates {unknown}; known: {', '.join(CANDIDATES)}")
        rows = {name: CANDIDATES[name] + args.extra for name in names}
    else:
        rows = {"defaults" if not args.extra else " ".join(args.extra): args.extra}

    args.workdir.mkdir(parents=True, exist_ok=True)
    ic = args.workdir / f"sedov_swift_{args.resolution}_{args.centre}_{args.inject}.hdf5"
    deposit = write_swift_ic(ic, args.resolution, args.inject, args.centre)
    solution = SedovSolution(GAMMA, ENERGY, DENSITY, dimensions=3)
    r_exact = float(solution.shock_radius(TIME_END))
    print(f"IC {ic}: {deposit['n']} particles, centre {deposit['centre']}, E in "
          f"{deposit['inject']} (last at {deposit['r_last_inject_d']:.3f} d, next ambient at "
          f"{deposit['r_first_ambient_d']:.3f} d), E_total {deposit['E_total']:.6f}; "
          f"xi0 = {solution.xi0:.5f}, R_s(t = {TIME_END}) = {r_exact:.5f}")

    header = (f"{'run':>16} {'peak %':>7} {'front %':>8} {'rho_pk':>6} {'L1_rho':>7} "
              f"{'|dE/E|':>8} {'wall s':>7} {'steps':>6}")
    results = {}
    for name, extra in rows.items():
        out = args.workdir / f"out_{args.resolution}_{args.centre}_{name.replace(' ', '_')}"
        wall = run(ic, out, extra)
        results[name] = row = measure(out, wall)
        if abs(row["snapshot_time"] - TIME_END) > 1e-9:
            print(f"  warning: {name} snapshot at t = {row['snapshot_time']}")
        print(f"  {name}: -P {' -P '.join(HYDRO_ONLY + list(extra))}", flush=True)

    print(header)
    for name, row in results.items():
        print(f"{name:>16} {100 * row['shock_radius_error']:+7.2f} "
              f"{100 * row['front_radius_error']:+8.2f} {row['peak_density']:6.3f} "
              f"{row['L1_rho']:7.4f} {row['energy_error_max']:8.2e} {row['wall_s']:7.1f} "
              f"{row['steps']:6d}")
    for name, row in results.items():
        verdict = "within" if abs(row["shock_radius_error"]) <= BOUND else "OUTSIDE"
        print(f"HEADLINE {name}: n = {args.resolution}, centre {args.centre}, E in "
              f"{args.inject}: density peak {100 * row['shock_radius_error']:+.2f} % of R_s "
              f"= {r_exact:.4f} ({verdict} {100 * BOUND:.0f} %), half-jump front "
              f"{100 * row['front_radius_error']:+.2f} %, |dE/E| "
              f"{row['energy_error_max']:.2e}, {row['steps']} steps, {row['wall_s']:.0f} s")


if __name__ == "__main__":
    main()
