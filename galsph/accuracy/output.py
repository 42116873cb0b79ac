"""The files of a sweep: ``accuracy_SCENE.csv`` (one row per run) and ``accuracy_SCENE.png``
(error against wall time, one panel per error measure, the fronts drawn), and :func:`replot`,
which recomputes the front columns of a CSV and redraws its plot without running anything.

Both files are written under a temporary name beside the destination, then renamed over it.

Parameters read: none. Dependencies: matplotlib (the plot; imported on use).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from galsph.accuracy.fronts import (_finite, _front_groups, _own, add_front_columns,
                                    pareto_front, pool_realisations, pool_repeats)
from galsph.accuracy.sweeps import Sweep, sweep_for


def write_csv(rows: list[dict], path: Path, metrics) -> None:
    """One row per run; ``error`` is the row's primary metric (the first it has)."""
    for row in rows:
        primary = next((m for m in metrics if _finite(row.get(m))), None)
        row["metric"] = primary or ""
        row["error"] = row[primary] if primary else float("nan")
    columns = []
    for row in rows:
        for key in row:
            if key not in columns:
                columns.append(key)
    leading = ["code", "kind", "N", "metric", "error", "wallclock_s", "default"]
    columns = leading + [c for c in columns if c not in leading]
    temporary = path.with_name(f".{path.name}.tmp")
    with open(temporary, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=columns, restval="")
        writer.writeheader()
        writer.writerows(rows)
    temporary.replace(path)


def read_csv(path) -> list[dict]:
    """The rows of an ``accuracy_SCENE.csv``, numbers as floats (empty cells as None)."""
    rows = []
    with open(path, newline="") as handle:
        for row in csv.DictReader(handle):
            parsed = {}
            for key, text in row.items():
                if text == "":
                    parsed[key] = None
                    continue
                try:
                    parsed[key] = float(text)
                except ValueError:
                    parsed[key] = text
            rows.append(parsed)
    return rows


METRIC_LABELS = {
    "density_log_error": "mean |log10 rho/rho_1D| at t = 0.8 [dex]",
    "energy_error": "max |dE/E|",
    "E_kin_peak_error": "|E_kin max / E_kin max (1D) - 1|",
    "E_thermal_peak_error": "|E_thermal max / E_thermal max (1D) - 1|",
    "L1_rho": "L1(rho) against the exact solution",
    "L1_v_x": "L1(v_x) against the exact solution",
    "L1_P": "L1(P) against the exact solution",
    "shock_radius_error": "|R_shock / R_exact - 1|",
    "force_rms": "RMS |da|/|a| against direct summation",
    "position_rms_error": "rms |x - x_Zeldovich| / L",
    "velocity_rms_error": "rms |v_x - v_Zeldovich| / max |v_x|",
    "power_error": "rms ln(P / P_ref) below k_Nyquist at z = 0",
    "halo_mass_error": "mean |ln(M200c / M200c,ref)|, 10 largest halos",
    "amplitude_error": "rms ln(M / M_linear), KH mode, 0 < t <= 1",
    "growth_rate_error": "|sigma / sigma_linear - 1|, KH mode, t = 0.3-0.9",
    "corner_error": "|1 - corner measure| at the end (square)",
    "pressure_blip": "max |P / P_0 - 1| at t = 0 (square)",
    "L1_v_phi": "L1(v_phi) at t = 1 against the exact vortex",
}


def plot_sweep(rows: list[dict], sweep: Sweep, path: Path) -> None:
    """Error against wall time, one panel per metric: the points (colour: N; squares: the
    force evaluations over the geometric opening angle, diamonds: the relative criterion, in
    the force evaluations and the runs), the Pareto front of each group of
    :func:`~galsph.accuracy.fronts._front_groups`, the default parameters (open stars; the
    default run filled), the repeats of the default (grey crosses: the noise), the runs on
    other IC seeds (grey dots), pytreegrav's curve over theta where present."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter

    metrics = [m for m in sweep.metrics if any(_finite(r.get(m)) for r in rows)]
    fig, axes = plt.subplots(1, len(metrics), figsize=(5.6 * len(metrics), 4.8), squeeze=False)
    sizes = sorted({r["N"] for r in rows})
    colours = plt.cm.viridis(np.linspace(0.05, 0.8, max(len(sizes), 1)))
    colour_of = dict(zip(sizes, colours))
    for axis, metric in zip(axes[0], metrics):
        for members in _front_groups(rows, metric, sweep.front_per_size):
            def relative(r):
                return r.get("Gravity:opening") == "relative"

            members = sorted(members, key=relative)
            t = np.array([r["wallclock_s"] for r in members])
            e = np.array([r[metric] for r in members])
            for i, r in enumerate(members):
                marker = "D" if relative(r) else ("s" if r["kind"] == "force" else "o")
                axis.scatter(t[i], e[i], s=24, marker=marker, color=colour_of[r["N"]],
                             label=f"galsph N = {int(r['N']):,}", zorder=3)
            if any(relative(r) for r in members):
                axis.scatter([], [], s=24, marker="D", color="0.5",
                             label="galsph relative criterion" +
                             (" (alpha)" if metric == "force_rms" else ""))
            front = pareto_front(t, e)
            order = np.argsort(t[front])
            axis.step(t[front][order], e[front][order], where="post", color="0.25", lw=1.1,
                      label="Pareto front", zorder=2)
            default = np.array([r["default_parameters"] for r in members], bool)
            main = np.array([r["default"] for r in members], bool)
            axis.scatter(t[default], e[default], s=110, marker="*", facecolor="none",
                         edgecolor="crimson", lw=1.2, label="default parameters", zorder=4)
            axis.scatter(t[main], e[main], s=240, marker="*", color="crimson",
                         label="default run", zorder=5)
        repeats = [r for r in rows if r["kind"] == "repeat" and _finite(r.get(metric))]
        if repeats:
            axis.scatter([r["wallclock_s"] for r in repeats], [r[metric] for r in repeats],
                         s=30, marker="x", color="0.45", lw=0.9, zorder=4,
                         label="default repeated, IC moved by 1e-6 (the noise)")
        seeds = [r for r in rows if r["kind"] == "realisation" and _finite(_own(r, metric))]
        if seeds:
            axis.scatter([r["wallclock_s"] for r in seeds], [r[metric] for r in seeds],
                         s=9, marker=".", color="0.6", zorder=1,
                         label="other IC seeds of each point (the point: their mean)")
        others = [r for r in rows if r["code"] == "pytreegrav" and _finite(r.get(metric))]
        for n in sorted({r["N"] for r in others}):
            mine = sorted((r for r in others if r["N"] == n),
                          key=lambda r: -float(r["Gravity:theta"]))
            axis.plot([r["wallclock_s"] for r in mine], [r[metric] for r in mine], "--^",
                      color=colour_of.get(n, "0.5"), mfc="white", ms=5, lw=1,
                      label=f"pytreegrav N = {int(n):,} (theta)")
        axis.set_xscale("log")
        axis.set_yscale("log")
        axis.xaxis.set_minor_formatter(NullFormatter())
        axis.set_xlabel("tree build + forces [s] (2 cores)" if metric == "force_rms"
                        else "wall-clock time of the run [s] (2 cores)")
        axis.set_ylabel(METRIC_LABELS.get(metric, metric))
        axis.grid(True, which="both", alpha=0.25)
        handles, labels = axis.get_legend_handles_labels()
        unique = {}
        for label, handle in zip(labels, handles):
            unique.setdefault(label, handle)  # the first marker of a label, a circle
        axis.legend(unique.values(), unique.keys(), fontsize=7, loc="best", framealpha=0.85)
    fig.suptitle(f"galsph accuracy against run time: {sweep.scene}")
    fig.tight_layout()
    temporary = path.with_name(f".{path.stem}.tmp.png")
    fig.savefig(temporary, dpi=110)
    plt.close(fig)
    temporary.replace(path)


def replot(csv_path, scene: str, quick: bool = False) -> None:
    """Recompute the front columns of an existing ``accuracy_SCENE.csv`` and redraw its plot."""
    sweep = sweep_for(scene, quick)
    rows = read_csv(csv_path)
    pool_repeats(rows, sweep.metrics)
    pool_realisations(rows, sweep.metrics)
    add_front_columns(rows, sweep.metrics, per_size=sweep.front_per_size)
    write_csv(rows, Path(csv_path), sweep.metrics)
    plot_sweep(rows, sweep, Path(csv_path).with_suffix(".png"))
