"""Evrard collapse to t = 0.8: wall time, steps, energy error and profile error (DESIGN §5).

    python scripts/bench_evrard.py [--n 10000 100000] [-o DIR]

For each N: writes the scene's IC, runs it to t = 0.8 with the scene's defaults (snapshots every
0.1, so t = 0.8 is one), and prints wall time, number of steps, max |dE/E0| to t = 0.8, the
times and values of the energy maxima that fall before t = 0.8, and the mean |log10 rho/rho_ref|
over 0.05 < r < 0.8 (50 logarithmic bins) at t = 0.8 — the metrics of
:func:`galsph.scenes.evrard.compare` — and the process's peak resident memory after each run
(its high-water mark so far: IC making included). The last line is the headline, with the core
count. The N = 1e6 run of issue 16 (within 30 minutes and 4 GB):
``python scripts/bench_evrard.py --n 1000000``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from galsph.scenes import evrard, write_scene_ic
from galsph.simulation import Simulation


def peak_rss_gib():
    """High-water mark of this process's resident memory (Linux ``VmHWM``), GiB."""
    try:
        with open("/proc/self/status") as handle:
            for line in handle:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 2.0 ** 20
    except OSError:
        pass
    return float("nan")


def run_one(n, directory):
    made = evrard.make_ic(n_particles=n)
    ic = Path(directory) / f"evrard_{n}.hdf5"
    write_scene_ic(evrard, made, ic)
    out = Path(directory) / f"out_{n}"
    sim = Simulation.from_ic(ic, output_dir=out, verbose=False,
                             overrides=["TimeIntegration:time_end:0.8"])
    begin = time.perf_counter()
    sim.run()
    wall = time.perf_counter() - begin
    if not sim.timeline.finished:
        # stopped early (e.g. SIGTERM from ``timeout``: the run keeps its state and returns)
        print(f"N = {made.particles.n}: stopped at t = {sim.timeline.time:.4g} after "
              f"{wall:.1f} s ({sim.step_count} steps); peak RSS {peak_rss_gib():.2f} GiB",
              flush=True)
        print(sim.timers.table(), flush=True)
        sys.exit(1)
    result = evrard.compare(out)
    return made.particles.n, wall, sim.step_count, result, sim.timers


STARTUP_SCRIPT = """
from galsph.simulation import Simulation
sim = Simulation.from_ic({ic!r}, verbose=False, overrides=["TimeIntegration:time_end:0.01"])
sim.start()
sim.step()
"""


def startup_seconds(ic, cache_dir):
    """Wall time of a new process from launch to its first completed step (imports included)."""
    environment = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir))
    begin = time.perf_counter()
    subprocess.run([sys.executable, "-c", STARTUP_SCRIPT.format(ic=str(ic))], check=True,
                   env=environment)
    return time.perf_counter() - begin


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, nargs="+", default=[10_000, 100_000])
    parser.add_argument("-o", "--output", default=None, help="keep the runs here")
    args = parser.parse_args()
    directory = args.output or tempfile.mkdtemp(prefix="galsph_bench_evrard_")
    os.makedirs(directory, exist_ok=True)
    shipped = Path(__file__).resolve().parents[1] / "ics" / "evrard.hdf5"
    cache = tempfile.mkdtemp(prefix="galsph_numba_cache_")
    cold = startup_seconds(shipped, cache)
    warm = sorted(startup_seconds(shipped, cache) for _ in range(3))[1]
    print(f"start-up to the first step, new process: cold numba cache {cold:.1f} s (compiles "
          f"everything), warm cache {warm:.1f} s (median of 3)")
    rows = []
    for n in args.n:
        n_actual, wall, steps, result, timers = run_one(n, directory)
        rows.append((n_actual, wall, steps, result, peak_rss_gib()))
        print(timers.table(), flush=True)
    cores = os.cpu_count()
    print(f"{'N':>8} {'wall [s]':>9} {'steps':>7} {'max|dE/E0|':>11} {'log rho err':>12} "
          f"{'peak RSS [GiB]':>15}")
    for n, wall, steps, result, peak in rows:
        print(f"{n:>8d} {wall:>9.1f} {steps:>7d} {result['energy_error_max']:>11.2e} "
              f"{result['density_log_error']:>12.3f} {peak:>15.2f}")
    print(f"start-up: cold cache {cold:.1f} s, warm cache {warm:.1f} s")
    n, wall, steps, result, _ = rows[0]
    print(f"HEADLINE ({cores} cores): Evrard N={n} to t=0.8 in {wall:.1f} s, {steps} steps, "
          f"|dE/E0| {result['energy_error_max']:.2e}, density error "
          f"{result['density_log_error']:.3f} dex")


if __name__ == "__main__":
    main()
