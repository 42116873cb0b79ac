"""Running a sweep: each point's IC, run, wall time and errors; the Plummer force evaluations;
the whole sweep, pooled, judged and written.

:func:`run_point` makes a point's IC (moved by :data:`PERTURBATION` for a repeat, seeded for
a realisation), runs it with the sweep's overrides and the point's knobs, and measures its
errors: the scene's own comparison, and for a run with gravity the energy error with the
potential summed directly (:func:`energy_error_direct`). :func:`force_points` times tree build
+ accelerations of Plummer spheres against direct summation (and pytreegrav's, when it is
installed). :func:`run_sweep` runs every point after :func:`warm_up`, pools and judges them
(:mod:`galsph.accuracy.fronts`) and writes the CSV and the plot
(:mod:`galsph.accuracy.output`).

Parameters read: each run reads its scene's recommended parameters plus the sweep's overrides
and the point's knobs; the force points read the ``Gravity`` defaults (``leaf_size``,
``opening``, ``theta``, ``alpha``) of :func:`galsph.config.default_parameters`.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from galsph.accuracy.fronts import (add_front_columns, defaults_on_front, front_noise,
                                    pool_realisations, pool_repeats)
from galsph.accuracy.output import plot_sweep, write_csv
from galsph.accuracy.sweeps import RUN_CROSSINGS, Sweep, sweep_for, sweep_points
from galsph.config import default_parameters


# --- one run point ---------------------------------------------------------------------

def _overrides(sweep: Sweep, knobs: dict) -> list[str]:
    return list(sweep.overrides) + [f"{knob}:{value}" for knob, value in knobs.items()]


PEAK_METRICS = {"E_kin_peak_error": "E_kin", "E_thermal_peak_error": "E_thermal"}


def _scene_errors(sweep: Sweep, scene, outdir, reference=None) -> dict:
    """The sweep's error measures of one finished run (against the ``reference`` run's output
    directory where the sweep has one)."""
    result = scene.compare(outdir) if reference is None else scene.compare(outdir, reference)
    errors = {}
    for metric in sweep.metrics:
        if metric == "density_log_error":
            errors[metric] = result["density_log_error"]
        elif metric == "energy_error":
            errors[metric] = result["energy_error_max"]
        elif metric in PEAK_METRICS:  # the Evrard energy maxima against the 1D reference's
            column = PEAK_METRICS[metric]
            errors[metric] = abs(result[f"run_{column}_max"] / result[f"reference_{column}_max"]
                                 - 1.0)
        elif metric == "shock_radius_error":
            errors[metric] = abs(result["shock_radius_error"])
        elif metric == "force_rms":
            continue  # the force points measure it
        else:
            errors[metric] = result[metric]
    return errors


PERTURBATION = 1e-6
"""Relative size of the position perturbation of a repeat run: 1e-6 of the particles' extent
(1e-4 of the mean spacing at N = 1e4), far below any scale the runs resolve, so the repeat
is the same problem; round-off (1e-12) does not grow into a spread within the sweeps' short
runs, while the trajectories do respond to changes of this size, as to any knob."""


def perturb_positions(made, seed: int, size: float = PERTURBATION) -> None:
    """Move every particle of ``made`` by ``size`` times the extent of the set, in a random
    direction (seeded), in place; positions in a periodic box are wrapped back into it."""
    x = made.particles.Coordinates
    rng = np.random.default_rng(seed)
    x += size * float(np.ptp(x)) * rng.standard_normal(x.shape)
    if made.box_size is not None:
        x[:] = np.mod(x, np.broadcast_to(np.asarray(made.box_size, dtype=np.float64), (3,)))


def reference_run(sweep: Sweep, size, workdir: Path, seed=None) -> Path:
    """The output directory of the sweep's high-accuracy run of the IC at ``size`` (run once,
    then reused; ``Sweep.reference``)."""
    from galsph.scenes import scene_by_name, write_scene_ic
    from galsph.simulation import Simulation

    case = workdir / (f"reference_{size}" + ("" if seed is None else f"_seed{seed}"))
    outdir = case / "out"
    if (case / "done").exists():
        return outdir
    case.mkdir(parents=True, exist_ok=True)
    scene = scene_by_name(sweep.scene)
    seeded = {} if seed is None else {"seed": int(seed)}
    made = scene.make_ic(**{sweep.size_option: size}, **seeded, **sweep.ic_options)
    write_scene_ic(scene, made, case / "ic.hdf5")
    Simulation.from_ic(case / "ic.hdf5", output_dir=outdir, verbose=False,
                       overrides=list(sweep.overrides) + list(sweep.reference)).run()
    (case / "done").write_text("")
    return outdir


def run_point(sweep: Sweep, point: dict, workdir: Path) -> dict:
    """Make the IC, run it with the point's parameters, time it, measure its errors.

    A point with a ``"repeat"`` seed is the default run again with its IC perturbed by
    :data:`PERTURBATION` (:func:`perturb_positions`): row kind ``repeat``, kept out of the
    fronts. A point with a ``"seed"`` makes its IC with that seed (column ``seed``); with
    ``"realisation"`` it is one of the other realisations of a point (row kind
    ``realisation``, pooled into the point's row by
    :func:`~galsph.accuracy.fronts.pool_realisations`).
    """
    from galsph.scenes import scene_by_name, write_scene_ic
    from galsph.simulation import Simulation

    scene = scene_by_name(sweep.scene)
    seeded = {"seed": int(point["seed"])} if "seed" in point else {}
    made = scene.make_ic(**{sweep.size_option: point["size"]}, **seeded, **sweep.ic_options)
    repeat = point.get("repeat")
    if repeat is not None:
        perturb_positions(made, seed=int(repeat))
    label = f"{point['size']}_" + "_".join(str(v) for v in point["knobs"].values()) + \
        (f"_seed{point['seed']}" if seeded else "")
    case = Path(tempfile.mkdtemp(prefix=f"{sweep.scene}_{label}_", dir=workdir))
    ic = case / "ic.hdf5"
    write_scene_ic(scene, made, ic)
    overrides = _overrides(sweep, point["knobs"])
    if sweep.scene == "plummer":
        t_cross = scene.half_mass_crossing_time()
        # snapshots every half crossing: the samples of the direct-summation energy error
        overrides += [f"TimeIntegration:time_end:{RUN_CROSSINGS * t_cross!r}",
                      f"Snapshots:delta_time:{t_cross / 2!r}"]
    sim = Simulation.from_ic(ic, output_dir=case / "out", verbose=False, overrides=overrides)
    sim.run()
    seconds = float(sim.timers.elapsed)  # before the comparison (a reference run, say)
    if sweep.scene == "plummer":
        errors = {"energy_error": energy_error_max(case / "out")}
    else:
        reference = reference_run(sweep, point["size"], workdir, point.get("seed")) \
            if sweep.reference else None
        errors = _scene_errors(sweep, scene, case / "out", reference)
    if sim.physics["gravity"] != "off" and "energy_error" in errors:
        # the statistics' tree-potential figure is kept beside it, to show what it adds
        errors["energy_error_tree"] = errors["energy_error"]
        errors["energy_error"] = energy_error_direct(
            case / "out", sim.units.G, sim.parameters["Snapshots"]["basename"])
    row = {"code": "galsph", "kind": "run", "N": int(made.particles.n),
           sweep.size_option: point["size"], **point["knobs"],
           "wallclock_s": seconds, "steps": int(sim.step_count), **errors,
           "default_parameters": int(point["default"]),
           "default": int(point["default"] and point["size"] == sweep.default_size), **seeded}
    if repeat is not None:
        row.update(kind="repeat", default_parameters=0, default=0, repeat=int(repeat))
    if point.get("realisation"):
        row.update(kind="realisation", default_parameters=0, default=0)
    return row


def energy_error_direct(outdir, G: float, basename: str = "snapshot") -> float:
    """max |E(t) - E(0)| / |E(0)| over a run's snapshots (``OUTDIR/<basename>_NNNN.hdf5``; the
    first, at the start, is E(0)), with the potential energy summed
    directly over all pairs (:func:`galsph.gravity.direct.potential_energy`).

    ``statistics.txt`` takes W = 1/2 sum m phi from the run's own tree potentials; at the
    default opening angle their error moves W by 1e-5 to 1e-4 of itself as the mass
    distribution changes, which is as large as or larger than the integration's energy error
    (a Plummer sphere at N = 1e4 over 5 crossing times: 3.8e-5 from the statistics, 3.0e-6 with
    direct W). This measure sees only the integration. The snapshots are read in the run's
    internal units (``G`` from its unit system).
    """
    from galsph.gravity.direct import potential_energy
    from galsph.io.snapshot import read_snapshot
    from galsph.statistics import conserved_quantities

    energies = []
    for path in sorted(Path(outdir).glob(f"{basename}_*.hdf5")):
        particles = read_snapshot(path).particles
        e_motion = conserved_quantities(particles, with_gravity=False)["E_total"]
        energies.append(e_motion + potential_energy(particles.Coordinates, particles.Masses,
                                                    particles.Softening, G))
    if len(energies) < 2:
        raise RuntimeError(f"{outdir}: energy error needs at least two snapshots, found "
                           f"{len(energies)}")
    energies = np.asarray(energies)
    return float(np.max(np.abs(energies - energies[0])) / abs(energies[0]))


def energy_error_max(outdir) -> float:
    """max |E_total(t) - E_total(0)| / |E_total(0)| over a run's ``statistics.txt``."""
    from galsph.analysis.profiles import read_statistics
    from galsph.scenes.sod import energy_error_max as from_statistics

    return from_statistics(read_statistics(outdir))


# --- the Plummer force points --------------------------------------------------------------

def force_error(acc, reference) -> float:
    """RMS of |a - a_ref| / |a_ref| over the reference's targets."""
    relative = np.linalg.norm(acc - reference, axis=1) / np.linalg.norm(reference, axis=1)
    return float(np.sqrt(np.mean(relative ** 2)))


def _median_time(function, repeats: int):
    times, result = [], None
    for _ in range(max(1, repeats)):
        begin = time.perf_counter()
        result = function()
        times.append(time.perf_counter() - begin)
    return float(np.median(times)), result


def force_targets(n: int, count: int, seed: int = 1) -> np.ndarray:
    """The sorted random subset of particles whose forces are checked by direct summation."""
    rng = np.random.default_rng(seed)
    return np.sort(rng.choice(n, size=min(count, n), replace=False))


def force_points(sweep: Sweep, seed: int = 1) -> list[dict]:
    """Tree build + accelerations of a Plummer sphere over theta and alpha (galsph) and theta
    (pytreegrav), each against direct summation on the same random targets."""
    from galsph.gravity.direct import direct_gravity
    from galsph.gravity.tree import tree_gravity
    from galsph.scenes import plummer
    from galsph.tree import build_tree

    spec = sweep.force_points
    defaults = default_parameters()["Gravity"]
    rows = []
    for n in spec["sizes"]:
        made = plummer.make_ic(n_particles=n, seed=seed)
        p = made.particles
        x, m, eps = p.Coordinates, p.Masses, p.Softening
        targets = force_targets(n, spec["targets"], seed)
        reference = direct_gravity(x, m, eps, 1.0, targets=targets)[0]
        everyone = np.arange(n)

        # the relative criterion needs |a_old|: a geometric pass gives it, timed with the
        # relative pass, as galsph.gravity.accelerations does it (in a run it is last step's,
        # free; the runs' energy drift judges that use)
        def galsph_forces(opening, theta, alpha):
            tree = build_tree(x, m, eps, leaf_size=int(defaults["leaf_size"]))
            return tree_gravity(tree, everyone, 1.0, opening=opening, theta=theta,
                                alpha=alpha)[0]

        galsph_forces("geometric", 0.6, 0.0)  # warm-up: load or compile the kernels
        settings = [("geometric", theta, defaults["alpha"]) for theta in spec["theta"]]
        settings += [("relative", defaults["theta"], alpha) for alpha in spec["alpha"]]
        for opening, theta, alpha in settings:
            seconds, acc = _median_time(lambda: galsph_forces(opening, theta, alpha),
                                        spec["repeats"])
            is_default = (opening == defaults["opening"] and theta == defaults["theta"]
                          and (opening == "geometric" or alpha == defaults["alpha"]))
            rows.append({"code": "galsph", "kind": "force", "N": n, "n_particles": n,
                         "Gravity:opening": opening,
                         "Gravity:theta": theta if opening == "geometric" else "",
                         "Gravity:alpha": alpha if opening == "relative" else "",
                         "wallclock_s": seconds, "force_rms": force_error(acc[targets],
                                                                          reference),
                         "default_parameters": int(is_default),
                         "default": int(is_default and n == sweep.default_size)})
        rows += _pytreegrav_points(x, m, eps, targets, reference, spec, n)
    return rows


def _pytreegrav_points(x, m, eps, targets, reference, spec, n) -> list[dict]:
    try:
        import pytreegrav
    except ImportError:
        return []
    # pytreegrav's softening is the spline support h = 2.8 epsilon (GADGET's kernel)
    support = 2.8 * eps

    def forces(theta):
        return pytreegrav.Accel(x, m, support, G=1.0, theta=theta, parallel=True,
                                method="tree")

    forces(0.7)  # warm-up: its numba compile
    rows = []
    for theta in spec["pytreegrav_theta"]:
        seconds, acc = _median_time(lambda: forces(theta), spec["repeats"])
        rows.append({"code": "pytreegrav", "kind": "force", "N": n, "n_particles": n,
                     "Gravity:opening": "geometric", "Gravity:theta": theta,
                     "Gravity:alpha": "", "wallclock_s": seconds,
                     "force_rms": force_error(acc[targets], reference),
                     "default_parameters": 0, "default": 0})
    return rows


# --- the whole sweep ---------------------------------------------------------------------

def run_sweep(scene: str, quick: bool = False, output_dir=".", progress=print) -> dict:
    """Run the sweep of ``scene``; write the CSV and the plot; return paths and rows."""
    sweep = sweep_for(scene, quick)
    output_dir = Path(output_dir)
    output_dir.mkdir(parents=True, exist_ok=True)
    points = sweep_points(sweep)
    rows = []
    begun = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix=f"galsph_accuracy_{scene}_") as tmp:
        workdir = Path(tmp)
        warm = time.perf_counter()
        warm_up(sweep, workdir)
        compile_seconds = time.perf_counter() - warm
        if sweep.force_points:
            progress(f"{scene}: force evaluations (galsph and pytreegrav) ...")
            rows += force_points(sweep)
        from tqdm import tqdm

        bar = tqdm(points, desc=f"galsph accuracy {scene}", unit="run",
                   disable=not sys.stderr.isatty())
        if not bar.disable:
            progress = tqdm.write
        for k, point in enumerate(bar, 1):
            row = run_point(sweep, point, workdir)
            rows.append(row)
            errors = ", ".join(f"{m} {row[m]:.3g}" for m in sweep.metrics if m in row)
            progress(f"[{k}/{len(points)}] {scene} N = {row['N']}: "
                     + (f"repeat {point['repeat']} of the default, " if "repeat" in point
                        else "")
                     + ", ".join(f"{key.split(':')[-1]} {value}"
                                 for key, value in point["knobs"].items())
                     + (f", seed {point['seed']}" if "seed" in point else "")
                     + f": {row['wallclock_s']:.2f} s, {errors}")
    pool_repeats(rows, sweep.metrics)
    pool_realisations(rows, sweep.metrics)
    add_front_columns(rows, sweep.metrics, per_size=sweep.front_per_size)
    csv_path = output_dir / f"accuracy_{scene}.csv"
    png_path = output_dir / f"accuracy_{scene}.png"
    write_csv(rows, csv_path, sweep.metrics)
    plot_sweep(rows, sweep, png_path)
    summary = {metric: defaults_on_front(rows, metric) for metric in sweep.metrics}
    summary["all measures together"] = defaults_on_front(rows, None)
    time_noise, error_noise = front_noise(rows, sweep.metrics)
    return {"csv": csv_path, "png": png_path, "rows": rows, "defaults_on_front": summary,
            "noise": {"wallclock_s": time_noise, **error_noise},
            "seconds": time.perf_counter() - begun, "warm_up_seconds": compile_seconds}


def warm_up(sweep: Sweep, workdir: Path) -> None:
    """A few steps of the smallest run, so every point finds its numba kernels loaded."""
    from galsph.scenes import scene_by_name, write_scene_ic
    from galsph.simulation import Simulation

    scene = scene_by_name(sweep.scene)
    made = scene.make_ic(**{sweep.size_option: min(sweep.sizes)}, **sweep.ic_options)
    ic = workdir / "warm_up.hdf5"
    write_scene_ic(scene, made, ic)
    dt_max = made.parameters.get("TimeIntegration", {}).get("dt_max")
    step = dt_max if dt_max else 1e-3
    cosmology = made.parameters.get("Cosmology")
    end = (f"Cosmology:a_end:{float(cosmology['a_begin'] * np.exp(4 * step))!r}" if cosmology
           else f"TimeIntegration:time_end:{4 * step!r}")  # four steps (of ln a when comoving)
    Simulation.from_ic(ic, verbose=False, overrides=[end]).run()
