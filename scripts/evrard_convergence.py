"""Evrard collapse at several N to t = 1.3: do the energy peaks converge to the 1D reference?

    python scripts/evrard_convergence.py [--n 10000 30000 100000] [-P SECTION:KEY:VALUE ...]
                                         [--time-end 1.3] [-o DIR] [--compare-only]

For each N: writes the scene's IC (:func:`galsph.scenes.evrard.make_ic`, the recommended run's
parameters: neighbours, softening, viscosity switch), runs it to ``--time-end`` (1.3: past both
energy maxima of the reference, E_kin at t = 0.876 and E_thermal at t = 1.065; at N = 1e4
the run's E_thermal maximum comes at 1.085) with the ``-P``
overrides, and compares it with :func:`galsph.scenes.evrard.compare`, the metrics that
``scripts/evrard_compare.py`` prints. The table has, per N: wall time of the run, steps, the
E_kin maximum (value, time, per cent against the reference's), the E_thermal maximum (value,
per cent), max |dE/E0| and the mean |log10(rho / rho_ref)| of the t = 0.8 profile (dex). The
last line is the headline: the peak errors at the largest N and whether both peak errors shrink
in size from each N to the next.

One simulation runs at a time (the runs are sequential). ``--compare-only`` re-tabulates runs
already in ``DIR`` (``out_<N>``) without running anything; its wall times are read from
``statistics.txt``. At N = 1e5 a run takes 10-20 minutes on 2 cores.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from galsph.analysis.profiles import read_statistics
from galsph.scenes import evrard, write_scene_ic
from galsph.simulation import Simulation

TIME_END = 1.3
"""Past both maxima of the reference energies (E_kin 0.876, E_thermal 1.065)."""


def run_one(n, directory, overrides, time_end):
    """Write the IC for ``n`` particles, run it, return (directory, wall s, steps)."""
    made = evrard.make_ic(n_particles=n)
    ic = Path(directory) / f"evrard_{n}.hdf5"
    write_scene_ic(evrard, made, ic)
    out = Path(directory) / f"out_{n}"
    sim = Simulation.from_ic(ic, output_dir=out, verbose=False,
                             overrides=[f"TimeIntegration:time_end:{time_end!r}",
                                        *overrides])
    begin = time.perf_counter()
    sim.run()
    return out, time.perf_counter() - begin, sim.step_count


def tabulated(out):
    """Wall time and steps of a finished run, from its ``statistics.txt`` (last row)."""
    stats = read_statistics(out)
    return float(stats["wallclock_s"][-1]), int(stats["step"][-1])


def row_of(out, wall, steps):
    data = evrard.comparison_data(out)
    result = evrard.metrics(data)
    row = {"n": int(len(data.masses)), "wall": wall, "steps": steps,
           "dE": result["energy_error_max"], "dex": result["density_log_error"],
           "t_end": result["run_time_end"]}
    for column, key in (("E_kin", "kin"), ("E_thermal", "th")):
        value, reference = result[f"run_{column}_max"], result[f"reference_{column}_max"]
        row[key] = value
        row[f"{key}_time"] = result[f"run_{column}_max_time"]
        row[f"{key}_ref"] = reference
        row[f"{key}_ref_time"] = result[f"reference_{column}_max_time"]
        row[f"{key}_pct"] = 100.0 * (value / reference - 1.0)
    return row


def print_table(rows, overrides):
    print(f"Evrard convergence, overrides: {' '.join(overrides) or '(scene defaults)'}")
    ref = rows[0]
    print(f"reference: E_kin max {ref['kin_ref']:.4f} at t = {ref['kin_ref_time']:.3f}, "
          f"E_thermal max {ref['th_ref']:.4f} at t = {ref['th_ref_time']:.3f}")
    print(f"{'N':>7} {'wall [s]':>9} {'steps':>6} | {'E_kin max':>9} {'t':>6} {'%':>6} | "
          f"{'E_th max':>8} {'t':>6} {'%':>6} | {'|dE/E0|':>8} | {'t=0.8 dex':>9}")
    for r in rows:
        print(f"{r['n']:>7d} {r['wall']:>9.0f} {r['steps']:>6d} | {r['kin']:>9.4f} "
              f"{r['kin_time']:>6.3f} {r['kin_pct']:>+6.1f} | {r['th']:>8.4f} "
              f"{r['th_time']:>6.3f} {r['th_pct']:>+6.1f} | {r['dE']:>8.1e} | {r['dex']:>9.4f}")
        if r["t_end"] - r["th_time"] < 0.03:  # the maximum is the last samples' rise
            print(f"        (statistics end at t = {r['t_end']:g}: the E_thermal maximum may "
                  f"not be reached)")
    converging = len(rows) > 1 and all(abs(b[f"{k}_pct"]) < abs(a[f"{k}_pct"])
                     for a, b in zip(rows, rows[1:]) for k in ("kin", "th"))
    last = rows[-1]
    print(f"HEADLINE ({os.cpu_count()} cores): Evrard N={last['n']}: E_kin peak "
          f"{last['kin_pct']:+.1f} %, E_thermal peak {last['th_pct']:+.1f} %, t = 0.8 profile "
          f"{last['dex']:.3f} dex, |dE/E0| {last['dE']:.1e}, {last['wall']:.0f} s; both peak "
          f"errors shrink with N: {'yes' if converging else 'no' if len(rows) > 1 else 'n/a'} "
          f"(N = {', '.join(str(r['n']) for r in rows)})")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, nargs="+", default=[10_000, 30_000, 100_000])
    parser.add_argument("-P", "--set", dest="overrides", action="append", default=[],
                        metavar="SECTION:KEY:VALUE", help="parameter override (repeatable)")
    parser.add_argument("--time-end", type=float, default=TIME_END)
    parser.add_argument("-o", "--output", default=None, help="keep the runs here")
    parser.add_argument("--compare-only", action="store_true",
                        help="tabulate the runs already in --output, run nothing")
    args = parser.parse_args(argv)
    if args.compare_only and args.output is None:
        parser.error("--compare-only needs -o DIR")
    directory = args.output or tempfile.mkdtemp(prefix="galsph_evrard_convergence_")
    os.makedirs(directory, exist_ok=True)
    rows = []
    for n in args.n:
        if args.compare_only:
            out = Path(directory) / f"out_{n}"
            wall, steps = tabulated(out)
        else:
            out, wall, steps = run_one(n, directory, args.overrides, args.time_end)
        rows.append(row_of(out, wall, steps))
        print(f"N = {n}: done ({rows[-1]['wall']:.0f} s) in {out}", flush=True)
    print_table(rows, args.overrides)


if __name__ == "__main__":
    main()
