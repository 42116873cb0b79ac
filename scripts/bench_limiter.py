"""Time-step limiter benchmark: the neighbour search of the limiter's rule on an IC's gas.

DESIGN §5; ``docs/performance.md`` ("The time-step limiter"). On the gas of an IC (default the
shipped ``ics/evrard.hdf5``), with h from one density pass and random time bins, times
:func:`galsph.sph.limiter.min_neighbour_bin` (the smallest bin among ``r_ij < max(h_i, h_j)``)
in the three shapes the integrator calls it in:

- ``all``: every gas particle a target, every gas particle a candidate;
- ``capped``: a third of the gas as targets (the active particles capped after a step);
- ``wake-up``: half of the gas as targets, 5 % of it as candidates (the cascade's search, with
  only the changed particles as neighbours).

Each row is the median (and fastest) of ``--repeat`` calls after a first call (numba compile or
cache load, apart). The last column is a hash of the result, so that two codes can be compared
bit for bit: run this script once per code; for a previous commit checked out in ``PREV``
(``git worktree add``), from outside both trees: ``PYTHONPATH=$PREV python
/path/to/scripts/bench_limiter.py``.

Usage: ``python scripts/bench_limiter.py [--ic ics/evrard.hdf5] [--repeat 7]``
"""

from __future__ import annotations

import argparse
import hashlib
import os
import statistics
import time
from pathlib import Path

import numba
import numpy as np

from galsph.io.ic import read_ic
from galsph.sph import KERNELS, compute_density
from galsph.sph.limiter import min_neighbour_bin
from galsph.tree import build_tree

DEFAULT_IC = Path(__file__).resolve().parent.parent / "ics" / "evrard.hdf5"


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--ic", default=str(DEFAULT_IC))
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args()
    particles = read_ic(args.ic).particles  # gas first
    n = particles.n_gas
    x = particles.Coordinates[:n]
    m = particles.Masses[:n]
    kernel = KERNELS["cubic_spline"]
    tree = build_tree(x, m, 0.01)
    radius = np.linalg.norm(x - np.average(x, axis=0, weights=m), axis=1)
    guess = np.maximum(0.1 * radius, 1e-3)
    h = compute_density(tree, x, np.zeros_like(x), m, guess, np.arange(n), n, kernel.id,
                        kernel.default_neighbours).smoothing_length
    rng = np.random.default_rng(3)
    bins = rng.integers(10, 20, n)
    cases = [("all", None, None),
             ("capped", np.sort(rng.choice(n, n // 3, replace=False)), None),
             ("wake-up", np.sort(rng.choice(n, n // 2, replace=False)), rng.random(n) < 0.05)]
    cores = numba.get_num_threads()
    print(f"limiter search on {args.ic}: {n} gas, {cores} numba threads (os.cpu_count = "
          f"{os.cpu_count()}), median (fastest) of {args.repeat} calls")
    print(f"{'case':<10}{'targets':>9}{'first call s':>14}{'median ms':>11}{'fastest ms':>12}"
          f"  result hash")
    for name, targets, candidates in cases:
        t0 = time.perf_counter()
        result = min_neighbour_bin(tree, h, bins, n, targets=targets, candidates=candidates)
        first = time.perf_counter() - t0
        times = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            min_neighbour_bin(tree, h, bins, n, targets=targets, candidates=candidates)
            times.append(time.perf_counter() - t0)
        digest = hashlib.sha1(np.ascontiguousarray(result).tobytes()).hexdigest()[:12]
        count = n if targets is None else targets.size
        print(f"{name:<10}{count:>9}{first:>14.2f}{1e3 * statistics.median(times):>11.2f}"
              f"{1e3 * min(times):>12.2f}  {digest}")
        if name == "all":
            headline = statistics.median(times)
    print(f"headline: all gas as targets, {n} gas, {cores} cores: {1e3 * headline:.2f} ms "
          f"({1e9 * headline * cores / n:.0f} ns per target per core)")


if __name__ == "__main__":
    main()
