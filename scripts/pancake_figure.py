"""The Zel'dovich pancake figure of docs/validation.md: galsph runs against the exact solution.

For each run directory (a ``galsph run`` of ``galsph ic zeldovich``), the snapshot at z = 1.5
(``galsph.scenes.zeldovich.compare``) is plotted against the comoving position x - L/2: the
peculiar velocity v_x, the comoving density over its mean and the temperature, every particle
as a dot, the exact solution (Zel'dovich 1970; SWIFT's plotSolution.py after Springel 2010,
eqs. 127-130) as a line, the central 4 Mpc/h left out of the temperature metric shaded. The
metrics of each run are printed as a Markdown table.

    python scripts/pancake_figure.py pk32 pk64 --labels "32^3" "64^3" -o docs/figures/pancake.png
"""

from __future__ import annotations

import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from galsph.io.comoving_snapshot import read_comoving_snapshot  # noqa: E402
from galsph.scenes import zeldovich  # noqa: E402
from galsph.scenes.boxes import (GAMMA, MPC_UNITS, box_cosmology,  # noqa: E402
                                 temperature_from_internal_energy)

COLUMNS = ("position_rms_error", "density_dex_rms", "velocity_mean_abs_error",
           "temperature_dex_rms")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", help="run directories")
    parser.add_argument("--labels", nargs="+", default=None)
    parser.add_argument("-o", "--output", default="pancake.png")
    args = parser.parse_args(argv)
    labels = args.labels or args.runs
    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    print("| run | a | " + " | ".join(COLUMNS) + " |")
    print("|---" * (len(COLUMNS) + 2) + "|")
    for run, label, colour in zip(args.runs, labels, ("C3", "C0", "C2", "C1")):
        metrics = zeldovich.compare(run)
        print(f"| {label} | {metrics['snapshot_scale_factor']:.3f} | "
              + " | ".join(f"{metrics[c]:.3g}" for c in COLUMNS) + " |")
        snapshot = read_comoving_snapshot(metrics["snapshot"], GAMMA)
        gas, a, box = snapshot.gas, snapshot.a, snapshot.box_size
        x = gas["Coordinates"][:, 0] - 0.5 * box
        mean = float(np.sum(gas["Masses"])) / box ** 3
        temperature = temperature_from_internal_energy(gas["InternalEnergy"], MPC_UNITS)
        style = dict(s=2, color=colour, alpha=0.5, label=label, rasterized=True)
        axes[0].scatter(x, gas["Velocities"][:, 0], **style)
        axes[1].scatter(x, gas["Density"] / mean, **style)
        axes[2].scatter(x, temperature, **style)
    cosmology = box_cosmology(1.0, 0.0, 1.0, zeldovich.A_BEGIN, 1.0, MPC_UNITS)
    wave = zeldovich.plane_wave(cosmology, zeldovich.BOX_SIZE)
    q = np.linspace(0.0, zeldovich.BOX_SIZE, 2001)
    x = wave.position(q, a) - 0.5 * zeldovich.BOX_SIZE
    exact = dict(color="k", lw=1, label="exact")
    axes[0].plot(x, wave.peculiar_velocity(q, a), **exact)
    axes[1].plot(x, wave.density_ratio(q, a), **exact)
    axes[2].plot(x, wave.temperature(q, a, zeldovich.A_BEGIN, zeldovich.TEMPERATURE_BEGIN,
                                     GAMMA), **exact)
    half = 0.5 * zeldovich.CENTRAL_SLAB
    axes[2].axvspan(-half, half, color="0.85", zorder=0, label="left out of the T metric")
    for ax, name in zip(axes, ("peculiar v_x [km/s]", "rho' / mean", "T [K]")):
        ax.set_xlabel("comoving x - L/2 [Mpc/h]")
        ax.set_ylabel(name)
        ax.set_xlim(-0.5 * zeldovich.BOX_SIZE, 0.5 * zeldovich.BOX_SIZE)
    axes[1].set_yscale("log")
    axes[2].set_yscale("log")
    axes[2].legend(fontsize=8, markerscale=4)
    fig.suptitle(f"Zel'dovich pancake at z = {1 / a - 1:.2f} (caustic at z = 1)")
    fig.tight_layout()
    fig.savefig(args.output, dpi=110)
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
