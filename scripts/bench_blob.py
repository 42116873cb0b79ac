"""The blob benchmark (Agertz et al. 2007, ``galsph ic blob``): the surviving cloud fraction
against t / tau_KH for each SPH scheme and conduction, with each run's wall time.

Runs (or reuses, when ``OUTDIR/<label>`` already holds a finished run) the blob for each
configuration below to ``--time-end`` (in tau_KH), prints
:func:`galsph.scenes.blob.compare`'s mass fractions as a Markdown table with the machine's
core count and each run's wall time (one run each: the fractions are the result, the time is
for scale), and draws the fractions against t / tau_KH and a slice of the density through the
cloud's centre at the end of each run.

    python scripts/bench_blob.py -n 24 --outdir runs/blob -o docs/figures/blob.png
"""

from __future__ import annotations

import argparse
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from galsph.analysis import profiles  # noqa: E402
from galsph.scenes import blob  # noqa: E402
# the square figure's run-or-reuse and IC helpers (scripts/ is on sys.path when a script runs)
from square_figure import run, scene_ic  # noqa: E402

RUNS = {"density-entropy": ["SPH:scheme:density_entropy"],
        "pressure-entropy": ["SPH:scheme:pressure_entropy"],
        "density-entropy + price2008": ["SPH:scheme:density_entropy",
                                        "SPH:conduction:price2008"],
        "density-entropy + sphenix": ["SPH:scheme:density_entropy", "SPH:conduction:sphenix",
                                      "SPH:viscosity_switch:cullen_dehnen"]}
TABLE_TIMES = (0.0, 0.5, 1.0, 1.5, 2.0, 2.5)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-n", "--resolution", type=int, default=blob.DEFAULT_RESOLUTION)
    parser.add_argument("--time-end", type=float, default=blob.RUN_LENGTH,
                        help="in units of tau_KH (default 2.5)")
    parser.add_argument("--runs", nargs="+", default=list(RUNS), choices=list(RUNS))
    parser.add_argument("--outdir", default="blob_runs")
    parser.add_argument("-o", "--output", default="blob.png")
    args = parser.parse_args(argv)
    ic = scene_ic(blob, args.outdir, args.resolution)
    time_end = float(args.time_end * blob.kh_time())
    fig, axes = plt.subplots(1 + len(args.runs), 1, figsize=(8, 2.2 + 1.6 * len(args.runs)),
                             gridspec_kw={"height_ratios": [2.2] + [1.6] * len(args.runs)})
    header = " | ".join(f"t = {t:g}" for t in TABLE_TIMES)
    print(f"cores: {os.cpu_count()}")
    rows = []
    for row, label in enumerate(args.runs, start=1):
        out, wall = run(label, RUNS[label], ic, args.outdir, time_end)
        metrics = blob.compare(out)
        times = np.array(metrics["times"])
        fractions = np.array(metrics["mass_fractions"])
        picked = [fractions[np.argmin(np.abs(times - t))] if times.max() >= t - 0.01
                  else float("nan") for t in TABLE_TIMES]
        rows.append(f"| {label} | " + " | ".join(f"{f:.3f}" for f in picked)
                    + f" | {metrics['energy_error_max']:.2g} | "
                    + ("reused" if wall is None else f"{wall:.0f}") + " |")
        axes[0].plot(times, fractions, marker="o", ms=3, label=label)
        gas = profiles.read_gas(profiles.snapshot_times(out)[-1][1])
        x = gas["Coordinates"]
        slab = np.abs(x[:, 2] - blob.CLOUD_CENTRE[2]) < 0.25
        ax = axes[row]
        ax.scatter(x[slab, 0], x[slab, 1], c=np.log10(gas["Density"][slab]), s=1,
                   cmap="viridis", vmin=-0.3, vmax=1.1, rasterized=True)
        ax.set_xlim(0, blob.BOX[0])
        ax.set_ylim(0, blob.BOX[1])
        ax.set_aspect("equal")
        ax.set_title(f"{label}: log10 rho, |z - 4| < 0.25, t = {times[-1]:.2f} tau_KH",
                     fontsize=9)
    cloud = metrics["cloud_particles"]
    print(f"| run (n = {args.resolution}: {metrics['n_gas']} particles, {cloud} in the cloud) "
          f"| {header} | max \\|dE/E\\| | wall [s] |")
    print("|---" * (len(TABLE_TIMES) + 3) + "|")
    print("\n".join(rows))
    axes[0].set_xlabel("t / tau_KH")
    axes[0].set_ylabel("cloud mass fraction")
    axes[0].set_ylim(0, 1.05)
    axes[0].legend(fontsize=8)
    axes[0].set_title(f"blob test, {metrics['n_gas']} particles ({cloud} in the cloud): "
                      "rho > 0.64 rho_cl and T < 0.9 T_wind", fontsize=9)
    fig.tight_layout()
    fig.savefig(args.output, dpi=110)
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
