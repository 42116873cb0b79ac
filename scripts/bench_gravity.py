"""Gravity benchmark: tree build + accelerations of a Plummer sphere, galsph beside pytreegrav.

DESIGN §5. For each N (default 1e5 and 1e6), on the same particles in the same run:

1. direct summation (galsph's numba O(N^2)) on a random subset of targets is the reference;
2. each code's accuracy parameter is scanned and the largest theta whose RMS relative
   acceleration error is <= the target (default 2e-3) is kept (pytreegrav: theta with and
   without its quadrupole option; galsph: theta, geometric opening);
3. at the kept settings, tree build + accelerations of all particles on all cores is timed
   (median of ``--repeats`` runs), errors re-measured, and (N = 1e6) the peak resident memory
   of the galsph step recorded;
4. galsph's lists are also summed in float64 (``float32_sums=False``) at the same theta: the
   float32 sums' gain, and how much they change the accelerations against the tree's own
   error (float32 is kept only where a benchmark shows it safe).

The first galsph call of the process (numba compile, or load from the disk cache) is timed
separately. The last line is the headline figure.

Usage: ``python scripts/bench_gravity.py [--n 1e5 1e6] [--target-rms 2e-3] [--repeats 3]``
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numba
import numpy as np

from galsph.gravity.direct import direct_gravity
from galsph.gravity.tree import tree_gravity
from galsph.scenes.plummer import sample_plummer
from galsph.tree import build_tree

try:
    import pytreegrav
except ImportError:  # the benchmark still runs galsph alone
    pytreegrav = None

GALSPH_THETAS = (1.0, 0.9, 0.85, 0.8, 0.75, 0.7, 0.6)
PYTREEGRAV_SETTINGS = ([(theta, False) for theta in (0.9, 0.8, 0.75, 0.7, 0.65, 0.6, 0.55, 0.5)]
                       + [(theta, True) for theta in (1.0, 0.95, 0.9, 0.85, 0.8)])


def galsph_accelerations(positions, masses, epsilon, theta, float32_sums=True):
    """Tree build + accelerations of all particles (what is timed)."""
    tree = build_tree(positions, masses, epsilon)
    acc, _, _ = tree_gravity(tree, np.arange(positions.shape[0]), 1.0, opening="geometric",
                             theta=theta, float32_sums=float32_sums)
    return acc


def pytreegrav_accelerations(positions, masses, epsilon, theta, quadrupole):
    """pytreegrav's tree build + accelerations; its softening is the spline support h."""
    support = np.full(positions.shape[0], 2.8 * epsilon)
    return pytreegrav.Accel(positions, masses, support, G=1.0, theta=theta, parallel=True,
                            method="tree", quadrupole=quadrupole)


def errors(acc, reference, subset):
    e = np.linalg.norm(acc[subset] - reference, axis=1) / np.linalg.norm(reference, axis=1)
    return float(np.sqrt(np.mean(e ** 2))), float(np.percentile(e, 99))


def timed(function, *args):
    start = time.perf_counter()
    result = function(*args)
    return time.perf_counter() - start, result


def reset_peak_rss():
    """Reset the kernel's resident-memory high-water mark of this process (Linux)."""
    try:
        with open("/proc/self/clear_refs", "w") as handle:
            handle.write("5")
        return True
    except OSError:
        return False


def peak_rss_mib():
    with open("/proc/self/status") as handle:
        for line in handle:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def pick(scan, target):
    """Per family (quadrupole on/off) the largest theta with RMS <= target (cost falls with
    theta, so this is robust to timing noise); of those, the faster in the scan."""
    best = []
    for quadrupole in {row.get("quadrupole", True) for row in scan}:
        family = [row for row in scan if row.get("quadrupole", True) == quadrupole]
        good = [row for row in family if row["rms"] <= target]
        if good:
            best.append(max(good, key=lambda row: row["theta"]))
    if not best:
        return min(scan, key=lambda row: row["rms"])
    return min(best, key=lambda row: row["time"])


def bench(n, target, repeats, n_reference, first_call):
    positions, _, masses = sample_plummer(n, seed=42)
    epsilon = 0.01 * (1e5 / n) ** (1.0 / 3.0)
    subset = np.sort(np.random.default_rng(7).choice(n, n_reference, replace=False))
    reference, _ = direct_gravity(positions, masses, epsilon, 1.0, targets=subset)
    rows = []
    if first_call is None:
        first_call, _ = timed(galsph_accelerations, positions[:2000], masses[:2000], epsilon, 0.7)

    scan = []
    for theta in GALSPH_THETAS:
        t, acc = timed(galsph_accelerations, positions, masses, epsilon, theta)
        rms, _ = errors(acc, reference, subset)
        scan.append({"theta": theta, "time": t, "rms": rms})
        print(f"  scan galsph     N={n:.0e} theta={theta:.2f}          rms={rms:.2e} "
              f"t={t:.3f}s", flush=True)
    chosen = pick(scan, target)
    has_rss = reset_peak_rss()
    times = []
    for _ in range(repeats):
        t, acc = timed(galsph_accelerations, positions, masses, epsilon, chosen["theta"])
        times.append(t)
    peak = peak_rss_mib() if has_rss else float("nan")
    rms, p99 = errors(acc, reference, subset)
    rows.append({"code": "galsph", "setting": f"theta={chosen['theta']:.2f} quad",
                 "time": statistics.median(times), "rms": rms, "p99": p99, "peak": peak})
    # the same lists summed in float64: the float32 sums' gain, and what they change
    times = []
    for _ in range(repeats):
        t, acc64 = timed(galsph_accelerations, positions, masses, epsilon, chosen["theta"],
                         False)
        times.append(t)
    rms, p99 = errors(acc64, reference, subset)
    change = np.linalg.norm(acc - acc64, axis=1) / np.linalg.norm(acc64, axis=1)
    rows.append({"code": "galsph f64", "setting": f"theta={chosen['theta']:.2f} quad",
                 "time": statistics.median(times), "rms": rms, "p99": p99,
                 "peak": float("nan"), "change_rms": float(np.sqrt(np.mean(change ** 2))),
                 "change_max": float(change.max())})

    if pytreegrav is not None:
        pytreegrav_accelerations(positions[:2000], masses[:2000], epsilon, 0.7, False)
        pytreegrav_accelerations(positions[:2000], masses[:2000], epsilon, 0.7, True)
        scan = []
        for theta, quadrupole in PYTREEGRAV_SETTINGS:
            t, acc = timed(pytreegrav_accelerations, positions, masses, epsilon, theta,
                           quadrupole)
            rms, _ = errors(acc, reference, subset)
            scan.append({"theta": theta, "quadrupole": quadrupole, "time": t, "rms": rms})
            print(f"  scan pytreegrav N={n:.0e} theta={theta:.2f} quad={quadrupole!s:5} "
                  f"rms={rms:.2e} t={t:.3f}s", flush=True)
        chosen = pick(scan, target)
        times = []
        for _ in range(repeats):
            t, acc = timed(pytreegrav_accelerations, positions, masses, epsilon,
                           chosen["theta"], chosen["quadrupole"])
            times.append(t)
        rms, p99 = errors(acc, reference, subset)
        rows.append({"code": "pytreegrav",
                     "setting": f"theta={chosen['theta']:.2f}"
                                + (" quad" if chosen["quadrupole"] else " mono"),
                     "time": statistics.median(times), "rms": rms, "p99": p99,
                     "peak": float("nan")})
    return rows, first_call


def _version(package):
    from importlib.metadata import PackageNotFoundError, version
    try:
        return version(package)
    except PackageNotFoundError:
        return "(unknown version)"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", nargs="+", type=float, default=[1e5, 1e6])
    parser.add_argument("--target-rms", type=float, default=2e-3)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--reference", type=int, default=1500,
                        help="targets of the direct-summation reference")
    args = parser.parse_args(argv)
    cores = numba.get_num_threads()
    print(f"galsph gravity benchmark: Plummer sphere, {cores} threads "
          f"({os.cpu_count()} CPUs), target RMS {args.target_rms:.1e}, "
          f"pytreegrav {_version('pytreegrav') if pytreegrav else 'not installed'}")
    first_call = None
    table = []
    for n in args.n:
        rows, first_call = bench(int(n), args.target_rms, args.repeats, args.reference,
                                 first_call)
        table.append((int(n), rows))
    print(f"\ngalsph first call (numba compile or cache load): {first_call:.2f} s")
    header = (f"{'N':>9} {'code':<11} {'setting':<16} {'time [s]':>9} {'ns/part':>8} "
              f"{'RMS err':>9} {'99% err':>9} {'peak RSS':>9}")
    print(header)
    print("-" * len(header))
    headline = []
    for n, rows in table:
        for row in rows:
            peak = f"{row['peak']:.0f}MiB" if np.isfinite(row["peak"]) else "-"
            print(f"{n:>9.0e} {row['code']:<11} {row['setting']:<16} {row['time']:>9.3f} "
                  f"{1e9 * row['time'] / n:>8.0f} {row['rms']:>9.2e} {row['p99']:>9.2e} "
                  f"{peak:>9}")
        by_code = {row["code"]: row for row in rows}
        f64 = by_code["galsph f64"]
        print(f"{n:>9.0e} float32 sums: {f64['time'] / by_code['galsph']['time']:.2f}x the "
              f"float64 sums' throughput; they change |a| by RMS {f64['change_rms']:.1e}, at "
              f"most {f64['change_max']:.1e} (the tree's own RMS error: {f64['rms']:.1e})")
        if "pytreegrav" in by_code:
            ratio = by_code["pytreegrav"]["time"] / by_code["galsph"]["time"]
            print(f"{n:>9.0e} throughput galsph / pytreegrav = {ratio:.2f}x")
            headline.append(f"N={n:.0e}: {ratio:.2f}x")
        else:
            headline.append(f"N={n:.0e}: {1e9 * rows[0]['time'] / n:.0f} ns/particle")
    print(f"HEADLINE ({cores} cores): galsph tree gravity throughput vs pytreegrav at RMS <= "
          f"{args.target_rms:.0e}: " + ", ".join(headline))


if __name__ == "__main__":
    main()
