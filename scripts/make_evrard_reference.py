"""Regenerate the shipped 1D Evrard-collapse reference in ``tests/data`` and report its convergence.

Runs :func:`galsph.references.evrard1d.solve_evrard` at the shipped resolution (default 6400
shells, equal initial thickness), writes ``evrard1d_energy.txt`` and
``evrard1d_profiles_tX.XX.txt`` (t = 0.5, 0.8, 1.0, 2.0, 3.0), then (unless ``--no-check``)
runs half the resolution and prints, as the convergence estimate of the shipped files, the
differences between the two: time and value of the E_kin and E_thermal maxima, and the mean
|log10 rho_N / rho_(N/2)| over 0.05 < r < 0.8 at every profile time. The scheme converges at
first order through the shocks, so the N/2-to-N difference bounds the error of the shipped N.

Runtime (the solver is serial, one core): measured 134 s for 6400 shells and 27 s for the
3200-shell check, with another job on the second core of a two-core machine (~2.7 min in all).

Usage: ``python scripts/make_evrard_reference.py [--n-shells 6400] [--output tests/data]
[--profile-times 0.5 0.8 1.0 2.0 3.0] [--no-check]``
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from galsph.references.evrard1d import (DEFAULT_DIRECTORY, energy_maxima, log_density_difference,
                                        solve_evrard)
from galsph.references.evrard1d_files import write_reference

DEFAULT_PROFILE_TIMES = (0.5, 0.8, 1.0, 2.0, 3.0)


def energy_drift(energy):
    """max |E_total(t) - E_total(0)| / |E_total(0)|."""
    e_total = energy["E_total"]
    return float(np.max(np.abs(e_total - e_total[0])) / abs(e_total[0]))


def report(solution):
    maxima = energy_maxima(solution.energy)
    print(f"  n_shells {solution.settings['n_shells']}: {solution.n_steps} steps, "
          f"{solution.wall_seconds:.1f} s, max |dE/E0| = {energy_drift(solution.energy):.2e}")
    for name in ("E_kin", "E_thermal"):
        print(f"    {name} max {maxima[name]['value']:.5f} at t = {maxima[name]['time']:.5f}")
    return maxima


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n-shells", type=int, default=6400)
    parser.add_argument("--output", type=Path, default=DEFAULT_DIRECTORY)
    parser.add_argument("--profile-times", type=float, nargs="+",
                        default=list(DEFAULT_PROFILE_TIMES))
    parser.add_argument("--no-check", action="store_true",
                        help="skip the half-resolution convergence check")
    args = parser.parse_args(argv)

    print(f"solving at {args.n_shells} shells ...")
    fine = solve_evrard(n_shells=args.n_shells, profile_times=args.profile_times)
    fine_maxima = report(fine)
    for path in write_reference(fine, args.output):
        print(f"  wrote {path} ({path.stat().st_size / 1e3:.0f} kB)")
    if args.no_check:
        return
    coarse_n = args.n_shells // 2
    print(f"convergence check at {coarse_n} shells ...")
    coarse = solve_evrard(n_shells=coarse_n, profile_times=args.profile_times)
    coarse_maxima = report(coarse)
    print(f"differences {coarse_n} -> {args.n_shells} shells:")
    for name in ("E_kin", "E_thermal"):
        d_time = fine_maxima[name]["time"] - coarse_maxima[name]["time"]
        d_value = fine_maxima[name]["value"] - coarse_maxima[name]["value"]
        print(f"  {name} max: d(time) = {d_time:+.2e}, d(value) = {d_value:+.2e}")
    for profile_time in sorted(fine.profiles):
        difference = log_density_difference(coarse.profiles[profile_time],
                                            fine.profiles[profile_time])
        print(f"  t = {profile_time:.2f}: mean |log10 rho_N/2 / rho_N| "
              f"(0.05 < r < 0.8) = {difference:.2e}")


if __name__ == "__main__":
    main()
