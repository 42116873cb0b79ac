"""Movie frames: time to render and colour 100 frames of a 1e5-particle gas blob.

    python scripts/bench_movie.py [--frames 100] [--n 100000] [--pixels 256] [--cold]

A synthetic Plummer sphere of gas (scale radius 1 kpc, 1e10 Msun, equal masses, h the kernel
support radius of 48 neighbours at the local analytic density, u from the Plummer isothermal
estimate; galsph's default units) is turned about the x axis by 3.6 degrees per frame and each
frame is made with the functions :func:`galsph.analysis.movie.make_movie` uses:
:func:`~galsph.analysis.maps.frame_grid` (the numba projection) and
:func:`~galsph.analysis.movie.frame_image` (a palette image), over the field of view holding
99 % of the mass. The first frame is timed on its own (numba compile, or loading the compiled
code from the disk cache when it is warm); ``--cold`` points numba at an empty cache directory
first, so that the first frame compiles everything. Prints a table of frames, particles,
seconds and seconds per frame for each stage, and the thread count.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time


def plummer_gas(n, rng, gravitational_constant):
    """Positions, masses, smoothing lengths, velocities and u of a Plummer sphere (a = M = 1).

    Velocities are isotropic Gaussians of the local Plummer dispersion
    sigma^2 = G M / (6 sqrt(a^2 + r^2)), and u = 3/2 sigma^2 (a thermal stand-in)."""
    import numpy as np

    radius = 1.0 / np.sqrt(rng.uniform(1e-6, 1.0, n) ** (-2.0 / 3.0) - 1.0)
    directions = rng.normal(size=(n, 3))
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    positions = directions * radius[:, None]
    masses = np.full(n, 1.0 / n)
    density = 3.0 / (4.0 * np.pi) * (1.0 + radius ** 2) ** -2.5
    smoothing_length = (3.0 * 48 * masses / (4.0 * np.pi * density)) ** (1.0 / 3.0)
    sigma2 = gravitational_constant / (6.0 * np.sqrt(1.0 + radius ** 2))
    velocities = rng.normal(size=(n, 3)) * np.sqrt(sigma2)[:, None]
    return positions, masses, smoothing_length, velocities, 1.5 * sigma2


def rotation_x(angle):
    import numpy as np

    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=100)
    parser.add_argument("--n", type=int, default=100_000, help="gas particles")
    parser.add_argument("--pixels", type=int, default=256)
    parser.add_argument("--quantity", default="density")
    parser.add_argument("--cold", action="store_true", help="empty numba cache: time compiling")
    args = parser.parse_args()
    if args.cold:  # must happen before numba is imported
        os.environ["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="galsph_numba_cache_")

    import numba
    import numpy as np

    from galsph.analysis.maps import colour_limits, display_units, frame_grid
    from galsph.analysis.movie import frame_image
    from galsph.units import UnitSystem

    units = UnitSystem()
    rng = np.random.default_rng(42)
    positions, masses, smoothing_length, velocities, energy = plummer_gas(args.n, rng, units.G)
    gas = {"Masses": masses, "SmoothingLength": smoothing_length, "InternalEnergy": energy,
           "kernel": "cubic_spline", "gamma": 5.0 / 3.0,
           "units": display_units(units.length_cgs, units.mass_cgs, units.velocity_cgs)}
    offset = np.abs(positions[:, :2]).max(axis=1)
    width = 2.0 * float(np.quantile(offset, 0.99))
    centre = np.zeros(3)

    def grid_of(frame):
        turn = rotation_x(2.0 * np.pi * frame / 100.0)
        gas["Coordinates"] = positions @ turn.T
        gas["Velocities"] = velocities @ turn.T
        begin = time.perf_counter()
        grid = frame_grid(gas, args.quantity, "z", centre, width, args.pixels)
        return grid, time.perf_counter() - begin

    first_grid, first_seconds = grid_of(0)
    limits = colour_limits(first_grid["field"], first_grid["scale"])
    begin = time.perf_counter()
    frame_image(first_grid["field"], limits, first_grid["scale"], "t = 0")
    first_image_seconds = time.perf_counter() - begin

    grid_seconds = image_seconds = 0.0
    for frame in range(args.frames):
        grid, seconds = grid_of(frame)
        grid_seconds += seconds
        begin = time.perf_counter()
        frame_image(grid["field"], limits, grid["scale"], f"t = {frame}")
        image_seconds += time.perf_counter() - begin
    total = grid_seconds + image_seconds

    cache = "empty cache (compiles)" if args.cold else "cache as found"
    print(f"numba threads: {numba.get_num_threads()}, cores: {os.cpu_count()}, "
          f"{args.pixels}x{args.pixels} pixels, quantity {args.quantity}, width "
          f"{width:.3g} kpc")
    print(f"first frame ({cache}): projection {first_seconds:.2f} s, image "
          f"{first_image_seconds:.3f} s (numba compile / cache load and table set-up included)")
    print(f"{'stage':<22} {'frames':>7} {'particles':>10} {'seconds':>9} {'s/frame':>9}")
    for stage, seconds in (("projection (numba)", grid_seconds), ("palette image", image_seconds),
                           ("frame total", total)):
        print(f"{stage:<22} {args.frames:>7d} {args.n:>10d} {seconds:>9.2f} "
              f"{seconds / args.frames:>9.4f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
