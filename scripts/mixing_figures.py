"""The Kelvin-Helmholtz and Gresho figures of docs/validation.md, from finished runs.

Kelvin-Helmholtz (``kh``): the mode amplitude M(t) of every run (McNally et al. 2012, through
:func:`galsph.scenes.kelvin_helmholtz.compare`) on one axis with linear theory's M_lin(t) of
the same seed (:mod:`galsph.references.kh_linear`), and the density in a slab through
the last snapshot of each run. Gresho (``gresho``): v_phi against r at t = 1 for every run,
each particle a dot, with the exact profile. Each prints its metrics as a Markdown table.

    python scripts/mixing_figures.py kh kh/de64 kh/pe64 --labels "density-entropy" \\
        "pressure-entropy" -o docs/figures/kelvin_helmholtz.png
    python scripts/mixing_figures.py gresho gr/de64 gr/pe64 -o docs/figures/gresho.png
"""

from __future__ import annotations

import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from galsph.analysis import profiles  # noqa: E402
from galsph.scenes import gresho, kelvin_helmholtz  # noqa: E402


def kh_figure(runs, labels, output):
    fig, axes = plt.subplots(1, len(runs) + 1, figsize=(4.2 * (len(runs) + 1), 4.2))
    print("| run | N | growth rate (0.3-0.9) | M(1) | M(1.5) | rms ln(M / M_lin), t <= 1 | "
          "max \\|dE/E\\| |")
    print("|---|---|---|---|---|---|---|")
    longest = None
    for k, (run, label) in enumerate(zip(runs, labels)):
        metrics = kelvin_helmholtz.compare(run)
        path = profiles.snapshot_times(run)[-1][1]
        gas = profiles.read_gas(path)
        print(f"| {label} | {gas['Masses'].size} | {metrics['growth_rate']:.2f} | "
              f"{metrics.get('amplitude_1', float('nan')):.4f} | "
              f"{metrics.get('amplitude_1.5', float('nan')):.4f} | "
              f"{metrics['amplitude_error']:.3f} | {metrics['energy_error_max']:.1e} |")
        axes[0].semilogy(metrics["times"], metrics["amplitude"], "o-", ms=3, label=label)
        if longest is None or metrics["times"][-1] > longest[0][-1]:
            longest = (metrics["times"], metrics["amplitude_linear"])
        x = gas["Coordinates"]
        slab = x[:, 2] < 0.5 * np.min(x[:, 2]) + np.cbrt(gas["Masses"][0])
        ax = axes[k + 1]
        ax.scatter(x[slab, 0], x[slab, 1], c=gas["Density"][slab], s=2, cmap="viridis",
                   vmin=0.9, vmax=2.1, rasterized=True)
        ax.set_aspect("equal")
        ax.set_xlim(0, 1)
        ax.set_ylim(0, 1)
        ax.set_title(f"{label}, t = {gas['time']:g}", fontsize=10)
    times, linear = longest
    keep = times <= kelvin_helmholtz.LINEAR_END + 1e-9
    print(f"| linear theory (kh_linear) | | {kelvin_helmholtz.LINEAR_GROWTH_RATE:.2f} (mode) | "
          f"{linear[np.argmin(np.abs(times - 1.0))]:.4f} | "
          f"{linear[np.argmin(np.abs(times - 1.5))]:.4f} | 0 | |")
    axes[0].semilogy(times[keep], linear[keep], "k--", lw=1, label="linear theory")
    axes[0].set_xlabel("t")
    axes[0].set_ylabel("mode amplitude M")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(output, dpi=110)
    print(f"wrote {output}")


def gresho_figure(runs, labels, output):
    fig, ax = plt.subplots(figsize=(6, 4.2))
    print("| run | N | L1 v_phi | peak v_phi | max \\|dE/E\\| |")
    print("|---|---|---|---|---|")
    for run, label in zip(runs, labels):
        metrics = gresho.compare(run)
        path, _ = profiles.snapshot_closest_to(run, gresho.TIME_END)
        gas = profiles.read_gas(path)
        r, phi_hat = gresho._polar(gas["Coordinates"])
        v_phi = np.sum(gas["Velocities"][:, :2] * phi_hat, axis=1)
        print(f"| {label} | {metrics['n_gas']} | {metrics['L1_v_phi']:.4f} | "
              f"{metrics['peak_v_phi']:.3f} | {metrics['energy_error_max']:.1e} |")
        ax.scatter(r, v_phi, s=1, alpha=0.3, label=label, rasterized=True)
    grid = np.linspace(0.0, 0.5, 501)
    ax.plot(grid, gresho.azimuthal_velocity(grid), "k", lw=1, label="exact")
    ax.set_xlim(0, 0.5)
    ax.set_xlabel("r")
    ax.set_ylabel("v_phi at t = 1")
    ax.legend(fontsize=8, markerscale=5)
    fig.tight_layout()
    fig.savefig(output, dpi=110)
    print(f"wrote {output}")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("test", choices=("kh", "gresho"))
    parser.add_argument("runs", nargs="+", help="run directories")
    parser.add_argument("--labels", nargs="+", default=None)
    parser.add_argument("-o", "--output", default="mixing.png")
    args = parser.parse_args(argv)
    labels = args.labels or args.runs
    (kh_figure if args.test == "kh" else gresho_figure)(args.runs, labels, args.output)


if __name__ == "__main__":
    main()
