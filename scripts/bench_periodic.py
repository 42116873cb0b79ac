"""Periodic-gravity benchmark: TreePM force errors against Ewald, and its cost beside the tree.

DESIGN §4 ("periodic forces") and §5. On one clustered periodic box
(:func:`galsph.scenes.plummer.clumps_in_periodic_box`: four Plummer clumps, one on a corner,
over a 25 % uniform background; softening 1e-3 L):

1. the Ewald sum (:mod:`galsph.references.ewald`) on a random subset of targets is the
   reference;
2. the TreePM force errors (RMS and 99th percentile of |da| / |a|) are tabulated against
   ``a_smooth``, ``r_cut_max`` and the mesh size, one varied at a time from the defaults,
   each with the interlaced mesh (galsph's default) and without it (GADGET-2's and SWIFT's
   mesh), and with the 4-point finite-difference gradient in place of the spectral one;
3. the periodic force computation (tree build + mesh + short-range walk) is timed beside the
   isolated tree (tree build + walk) on the same particles, each the median of ``--repeats``
   runs, with the first call of the process (numba compile or cache load) apart; the
   short-range walk also with its list sums in float64 (``float32_sums=False``), on the same
   particles, for what float32 gains.

Usage: ``python scripts/bench_periodic.py [--n 20000] [--targets 1000] [--repeats 5]
[--workers 1]``. Set NUMBA_NUM_THREADS to choose the cores. The last line is the headline.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numba
import numpy as np

from galsph.config import PARAMETERS
from galsph.gravity import mesh as mesh_module
from galsph.gravity import treepm as treepm_module
from galsph.gravity.tree import _walk_groups, tree_gravity
from galsph.gravity.treepm import mesh_scales, treepm_gravity
from galsph.references.ewald import ewald_gravity
from galsph.scenes.plummer import clumps_in_periodic_box
from galsph.tree import build_tree

BOX = 1.0
EPSILON = 1e-3


def defaults():
    gravity = PARAMETERS["Gravity"]
    return {key: gravity[key][0] for key in ("mesh_side_length", "a_smooth", "r_cut_max",
                                              "mesh_interlacing")}


def errors(acc, reference):
    e = np.linalg.norm(acc - reference, axis=1) / np.linalg.norm(reference, axis=1)
    return float(np.sqrt(np.mean(e ** 2))), float(np.percentile(e, 99))


def timed(function, *args, **kwargs):
    start = time.perf_counter()
    result = function(*args, **kwargs)
    return time.perf_counter() - start, result


def periodic_forces(positions, masses, workers, gradient="spectral", **mesh):
    """Tree build + TreePM accelerations of all particles (what is timed)."""
    if gradient != "spectral":
        # the gradient is a keyword of the mesh function, not a run parameter
        original = treepm_module.mesh_gravity
        treepm_module.mesh_gravity = lambda *a, **k: original(*a, gradient=gradient, **k)
    try:
        tree = build_tree(positions, masses, EPSILON)
        settings = defaults() | mesh
        return treepm_gravity(tree, np.arange(positions.shape[0]), 1.0, BOX, workers=workers,
                              **settings)
    finally:
        if gradient != "spectral":
            treepm_module.mesh_gravity = original


def isolated_forces(positions, masses):
    tree = build_tree(positions, masses, EPSILON)
    return tree_gravity(tree, np.arange(positions.shape[0]), 1.0)


def error_table(positions, masses, targets, reference, workers):
    base = defaults()
    rows = [("defaults", {})]
    rows += [(f"a_smooth {value}", {"a_smooth": value}) for value in (1.0, 1.5, 2.0)]
    rows += [(f"r_cut_max {value}", {"r_cut_max": value}) for value in (3.0, 6.0)]
    rows += [(f"mesh {value}^3", {"mesh_side_length": value}) for value in (32, 128)]
    print(f"\nTreePM force errors against Ewald ({len(targets)} targets); defaults: mesh "
          f"{base['mesh_side_length']}^3, a_smooth {base['a_smooth']}, r_cut_max "
          f"{base['r_cut_max']}, theta {PARAMETERS['Gravity']['theta'][0]}")
    print(f"{'setting':<16} {'interlaced RMS':>15} {'p99':>9}   {'GADGET/SWIFT mesh RMS':>21} "
          f"{'p99':>9}")
    for label, change in rows:
        cells = []
        for interlace in (1, 0):
            acc, _, _ = periodic_forces(positions, masses, workers,
                                        **(change | {"mesh_interlacing": interlace}))
            cells.append(errors(acc[targets], reference))
        print(f"{label:<16} {cells[0][0]:>15.2e} {cells[0][1]:>9.2e}   {cells[1][0]:>21.2e} "
              f"{cells[1][1]:>9.2e}", flush=True)
    cells = []
    for interlace in (1, 0):
        acc, _, _ = periodic_forces(positions, masses, workers, gradient="finite_difference",
                                    mesh_interlacing=interlace)
        cells.append(errors(acc[targets], reference))
    print(f"{'4-point FD grad':<16} {cells[0][0]:>15.2e} {cells[0][1]:>9.2e}   "
          f"{cells[1][0]:>21.2e} {cells[1][1]:>9.2e}")


def timing_table(positions, masses, repeats, workers):
    n = positions.shape[0]
    base = defaults()
    r_s, r_cut = mesh_scales(BOX, base["mesh_side_length"], base["a_smooth"],
                             base["r_cut_max"])
    first_periodic, _ = timed(periodic_forces, positions[:500], masses[:500], workers)
    first_isolated, _ = timed(isolated_forces, positions[:500], masses[:500])
    cache = _walk_groups.stats
    rows = {}
    tree = build_tree(positions, masses, EPSILON)
    everyone = np.arange(n)
    parts = {
        "isolated tree (build + walk)": lambda: isolated_forces(positions, masses),
        "TreePM (build + mesh + walk)": lambda: periodic_forces(positions, masses, workers),
        "  mesh, interlaced": lambda: mesh_module.mesh_gravity(
            positions, masses, BOX, base["mesh_side_length"], r_s, 1.0, workers=workers),
        "  mesh, GADGET/SWIFT": lambda: mesh_module.mesh_gravity(
            positions, masses, BOX, base["mesh_side_length"], r_s, 1.0, workers=workers,
            interlace=False),
        "  short-range walk": lambda: tree_gravity(tree, everyone, 1.0, box_size=BOX, r_s=r_s,
                                                   r_cut=r_cut),
        "  short-range walk, float64": lambda: tree_gravity(
            tree, everyone, 1.0, box_size=BOX, r_s=r_s, r_cut=r_cut, float32_sums=False),
        "  isolated walk alone": lambda: tree_gravity(tree, everyone, 1.0),
    }
    for label, run in parts.items():
        run()
        rows[label] = statistics.median(timed(run)[0] for _ in range(repeats))
    print(f"\nTime for all {n} particles, median of {repeats} ({numba.get_num_threads()} numba "
          f"threads, FFT workers {workers}, {os.cpu_count()} cores):")
    for label, seconds in rows.items():
        print(f"{label:<30} {seconds:8.4f} s   {seconds / n * 1e6:7.2f} us/particle")
    hits, misses = sum(cache.cache_hits.values()), sum(cache.cache_misses.values())
    print(f"first call of the process (numba compile, or load from its disk cache): TreePM "
          f"{first_periodic:.2f} s, isolated {first_isolated:.2f} s (walk kernel: {hits} "
          f"loaded from the cache, {misses} compiled)")
    return rows


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--n", type=float, default=2e4)
    parser.add_argument("--targets", type=int, default=1000)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--workers", type=int, default=1, help="scipy.fft threads")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    n = int(args.n)
    positions, _, masses = clumps_in_periodic_box(n, box_size=BOX, seed=args.seed)
    targets = np.sort(np.random.default_rng(1).choice(n, min(n, args.targets), replace=False))
    seconds, (reference, _) = timed(ewald_gravity, positions, masses, BOX, softening=EPSILON,
                                    targets=targets)
    print(f"N = {n} clustered periodic box, softening {EPSILON} L; Ewald on {len(targets)} "
          f"targets: {seconds:.1f} s")
    rows = timing_table(positions, masses, args.repeats, args.workers)
    error_table(positions, masses, targets, reference, args.workers)
    acc, _, _ = periodic_forces(positions, masses, args.workers)
    rms, p99 = errors(acc[targets], reference)
    periodic = rows["TreePM (build + mesh + walk)"]
    isolated = rows["isolated tree (build + walk)"]
    print(f"\nheadline: N = {n}, TreePM defaults RMS {rms:.2e}, p99 {p99:.2e} against Ewald; "
          f"{periodic:.3f} s per force computation, {periodic / isolated:.1f}x the isolated "
          f"tree's {isolated:.3f} s ({os.cpu_count()} cores, {numba.get_num_threads()} "
          f"threads)")


if __name__ == "__main__":
    main()
