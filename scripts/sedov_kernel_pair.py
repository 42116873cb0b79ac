"""The Sedov blast with the cubic spline (the default) and Wendland C2, side by side, at several n.

    python scripts/sedov_kernel_pair.py [N ...] [--repeats K]

For each lattice size n (default 20 24 28 32), runs the Sedov sweep's default parameters at n
with the cubic spline and with Wendland C2, alternating the two K times (default 2), through
the sweep's own :func:`galsph.accuracy.run_point`. Printed per n: each kernel's L1(rho),
shock-radius error and |dE/E| (deterministic: a lattice IC), its median wall time, and the
median and range of the paired time ratios C2 / cubic spline. The numba kernels are loaded
first (a warm-up run), so no time includes compilation.

Why: in the full sweep (``galsph accuracy sedov``) Wendland C2 had lower errors than the
default in all three measures at n = 24 and not at n = 32. This script shows that n = 24 is the
exception, not a trend with resolution (README, "The defaults, and why").
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from galsph import accuracy

KERNELS = ("cubic_spline", "wendland_c2")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sizes", nargs="*", type=int, default=[20, 24, 28, 32],
                        help="lattice sizes n (even; default 20 24 28 32)")
    parser.add_argument("--repeats", type=int, default=2,
                        help="runs of each kernel per size, alternating (default 2)")
    args = parser.parse_args(argv)
    sweep = accuracy.sweep_for("sedov")
    with tempfile.TemporaryDirectory(prefix="galsph_sedov_pair_") as tmp:
        workdir = Path(tmp)
        accuracy.warm_up(sweep, workdir)
        print(f"{'n':>4} {'kernel':>13} {'L1(rho)':>8} {'shock':>7} {'|dE/E|':>8} "
              f"{'median s':>8}")
        for n in args.sizes:
            defaults = accuracy.default_values(sweep, n)
            times = {kernel: [] for kernel in KERNELS}
            errors = {}
            for _ in range(args.repeats):
                for kernel in KERNELS:
                    point = {"size": n, "knobs": dict(defaults, **{"SPH:kernel": kernel}),
                             "default": False}
                    row = accuracy.run_point(sweep, point, workdir)
                    times[kernel].append(row["wallclock_s"])
                    errors[kernel] = row
            for kernel in KERNELS:
                row = errors[kernel]
                print(f"{n:>4} {kernel:>13} {row['L1_rho']:8.4f} "
                      f"{abs(row['shock_radius_error']):7.4f} {row['energy_error']:8.2e} "
                      f"{np.median(times[kernel]):8.2f}")
            ratios = np.array(times["wendland_c2"]) / np.array(times["cubic_spline"])
            print(f"{n:>4} time C2 / cubic spline: median {np.median(ratios):.3f} "
                  f"(paired, {ratios.min():.3f}-{ratios.max():.3f})")


if __name__ == "__main__":
    main()
