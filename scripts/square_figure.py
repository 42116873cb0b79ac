"""The square-test figure and table of docs/validation.md: density-entropy against
pressure-entropy SPH on ``galsph ic square``.

Runs (or reuses, when ``OUTDIR/<label>`` already holds a finished run) the square test for
each scheme (and, with ``--conduction``, density-entropy SPH with Price 2008's and with
SPHENIX's conduction) to
``--time-end``, prints :func:`galsph.scenes.square.compare`'s metrics as a Markdown table with
each run's wall time, and draws a slice |z - 1/2| < d/2 through the cube at t = 0 and at the
end: every particle as a dot coloured by its ``Pressure`` over 2.5 (the exact solution is 1
everywhere), the cube's particles outlined.

    python scripts/square_figure.py -n 24 --time-end 2 -o docs/figures/square.png \\
        --outdir runs/square
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from galsph.analysis import profiles  # noqa: E402
from galsph.scenes import square, write_scene_ic  # noqa: E402
from galsph.simulation import Simulation  # noqa: E402

RUNS = {"density-entropy": ["SPH:scheme:density_entropy"],
        "pressure-entropy": ["SPH:scheme:pressure_entropy"],
        "density-entropy + conduction": ["SPH:scheme:density_entropy",
                                         "SPH:conduction:price2008"],
        "density-entropy + sphenix conduction": ["SPH:scheme:density_entropy",
                                                 "SPH:conduction:sphenix",
                                                 "SPH:viscosity_switch:cullen_dehnen"]}


def run(label, overrides, ic, outdir, time_end):
    """The run's directory and its wall time (None when an earlier run is reused)."""
    out = Path(outdir) / label.replace(" ", "").replace("+", "_")
    done = out / "statistics.txt"
    if done.exists() and profiles.read_statistics(out)["time"][-1] >= time_end - 1e-9:
        return out, None
    begin = time.perf_counter()
    Simulation.from_ic(ic, output_dir=out, verbose=False,
                       overrides=[*overrides, f"TimeIntegration:time_end:{time_end!r}"]).run()
    return out, time.perf_counter() - begin


def scene_ic(scene, outdir, resolution):
    """``OUTDIR/<scene>_<resolution>.hdf5``, written by the scene's ``make_ic`` unless there."""
    Path(outdir).mkdir(parents=True, exist_ok=True)
    ic = Path(outdir) / f"{scene.NAME}_{resolution}.hdf5"
    if not ic.exists():
        write_scene_ic(scene, scene.make_ic(resolution=resolution), ic)
    return ic


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-n", "--resolution", type=int, default=24)
    parser.add_argument("--time-end", type=float, default=2.0)
    parser.add_argument("--conduction", action="store_true",
                        help="also density-entropy SPH with price2008 and sphenix "
                             "conduction")
    parser.add_argument("--outdir", default="square_runs")
    parser.add_argument("-o", "--output", default="square.png")
    args = parser.parse_args(argv)
    ic = scene_ic(square, args.outdir, args.resolution)
    labels = [label for label in RUNS if args.conduction or "conduction" not in label]
    fig, axes = plt.subplots(2, len(labels), figsize=(4.2 * len(labels), 8), squeeze=False)
    keys = ("pressure_blip", f"pressure_blip_{args.time_end:g}", f"corner_{args.time_end:g}",
            f"inside_{args.time_end:g}", "energy_error_max")
    print(f"| run (n = {args.resolution}, {square.KERNEL}) | " + " | ".join(keys)
          + " | wall [s] |")
    print("|---" * (len(keys) + 2) + "|")
    d = 1.0 / args.resolution
    for column, label in enumerate(labels):
        out, wall = run(label, RUNS[label], ic, args.outdir, args.time_end)
        metrics = square.compare(out)
        print(f"| {label} | " + " | ".join(f"{metrics.get(k, float('nan')):.3g}" for k in keys)
              + f" | {'reused' if wall is None else f'{wall:.0f}'} |")
        found = profiles.snapshot_times(out)
        start = profiles.read_gas(found[0][1])
        ids = square.cube_ids(start)
        for row, (snapshot_time, path) in enumerate((found[0], found[-1])):
            gas = profiles.read_gas(path)
            x = gas["Coordinates"]
            slab = np.abs(x[:, 2] - 0.5) < 0.5 * d
            cube = np.isin(gas["ParticleIDs"], ids) & slab
            ax = axes[row, column]
            dots = ax.scatter(x[slab, 0], x[slab, 1], c=gas["Pressure"][slab] / square.PRESSURE,
                              s=4, cmap="coolwarm", vmin=0.7, vmax=1.3, rasterized=True)
            ax.scatter(x[cube, 0], x[cube, 1], s=7, facecolors="none", edgecolors="k",
                       linewidths=0.3, rasterized=True)
            ax.set_aspect("equal")
            ax.set_xlim(0, 1)
            ax.set_ylim(0, 1)
            ax.set_title(f"{label},\nt = {snapshot_time:g}", fontsize=9)
    fig.colorbar(dots, ax=axes, shrink=0.6, label="P / 2.5")
    fig.savefig(args.output, dpi=110)
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
