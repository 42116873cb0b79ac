"""Accuracy against run time: parameter sweeps of a scene, their Pareto front, and the plot.

Purpose
-------
``galsph accuracy SCENE [--quick] [-o DIR]`` runs a scene over a grid of resolutions and
accuracy parameters, measures each run's wall time and its error against the scene's
reference, and writes ``DIR/accuracy_SCENE.csv`` (one row per run) and ``DIR/accuracy_SCENE.png``
(error against wall time, log-log, one panel per error measure, the Pareto front drawn and the
default parameters marked). It answers the user's question "what does each choice buy and
cost?", and it checks that the defaults are on the best trade-off: a default-parameter run is
*on the front* when no other run of the sweep is both faster and more accurate.

Sweeps (:data:`SWEEPS`)
-----------------------
Each scene's sweep is a set of resolutions and, at each, the default parameters and the default
with one parameter changed at a time (lower and higher, or the other choice of a switch: the
opening criterion, the viscosity switch), so every point is one knob away from the default.
Errors:

- ``evrard`` (gravity + SPH, to t = 0.8): mean |log10 rho / rho_ref| of the binned density
  against the 1D reference (``density_log_error``) and max |dE/E| over the snapshots
  (``energy_error``).
- ``sod`` (SPH): L1 of the density against the exact Riemann solution (``L1_rho``; also
  ``L1_v_x``, ``L1_P``).
- ``sedov`` (SPH): L1 of the density against Sedov-Taylor (``L1_rho``; also the shock radius
  error and the energy error).
- ``plummer`` (gravity): the RMS relative force error of the tree against direct summation
  on a random subset of targets, against the time of one tree build + force computation
  (median of 3), as :func:`galsph.gravity.accelerations` does it, over the opening angle theta
  (geometric) and the force tolerance alpha (relative criterion: a geometric pass at the
  default theta for |a_old|, then the relative pass, both timed), with pytreegrav's curve over
  its theta on the same particles when it is installed (``force_rms``); and the energy drift
  max |dE/E| of runs over ``RUN_CROSSINGS`` half-mass crossing times against their wall
  time, over theta (or the relative criterion at alpha 0.005) and dt_max
  (``energy_error``), each point run on the five IC seeds of :data:`PLUMMER_SEEDS` and
  judged by the geometric mean of its drifts (one realisation does not decide: the drift
  varies by up to 2.4 times between seeds).

The energy error of a run with gravity takes its potential energy by direct summation over
all pairs at each snapshot (:func:`energy_error_direct`), not from the run's tree potentials:
their error moves W by more than the integration moves E at the default opening angle, so a
coarser tree can look more conservative than a finer one. The statistics' figure is kept as
``energy_error_tree``.

Wall times are those of :class:`galsph.timers.Timers` (the whole run, output included, the IC
generation and the comparison not); a warm-up run first loads or compiles every numba kernel,
so compile time is not in any point (it is reported separately on the command's last line).
The machine's noise is part of each point (a shared 2-core machine varies by 10-30 %): a
point off the front by less than that is within noise, and :func:`pareto_front` takes the
timing and error noise into account when it flags points (``on_front_<metric>`` columns).

The default run is repeated (``Sweep.repeats``: 3 times at each size with knobs; Evrard once,
to keep its sweep within 15 minutes, as its errors barely move: under 1 % for moves of 1e-6 to
1e-3 of the extent) with its IC moved by 1e-6 of its extent (:data:`PERTURBATION`), spread
through that size's runs: their scatter gives the measured noise of each measure and of
the wall time (one standard error, :func:`measured_noise`), within which the fronts call two
runs equal, and their medians are the default's point (:func:`pool_repeats`). Where one
realisation of the IC does not decide (``Sweep.realisations``: the Plummer runs), every point
is run on several IC seeds instead: its time is their median, its errors their geometric
mean (:func:`pool_realisations`), and their scatter is the noise (:func:`realisation_noise`).

Which front judges the defaults: where a scene has several error measures, the joint front of
all of them (:func:`joint_pareto_front`, column ``on_front``). A longer time step gives the
Evrard profile as accurately in less time but conserves energy worse: on the profile's own
front the longest stable step always wins, which is not a better choice but a trade, and the
joint front says so. The per-measure fronts are drawn to show the trades.

Parameters read: none (each run reads its scene's recommended parameters plus the sweep's
overrides; defaults from :mod:`galsph.config`).

Dependencies: :mod:`galsph.scenes`, :mod:`galsph.simulation`, :mod:`galsph.gravity`,
matplotlib (the plot), tqdm (the progress bar, on a terminal); pytreegrav optional
(``pip install -e ".[bench]"``).
"""

from __future__ import annotations

import csv
import math
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from galsph.config import default_parameters


@dataclass
class Sweep:
    """One scene's sweep.

    Attributes
    ----------
    scene : str
        Scene name (:data:`galsph.scenes.SCENES`).
    size_option : str
        The ``make_ic`` option that sets the resolution (``n_particles`` or ``resolution``).
    sizes : tuple
        Its values; ``default_size`` is the scene's default run.
    knobs : dict
        ``{"Section:key": (lower, higher)}``: varied one at a time around the default.
    knob_sizes : tuple
        The sizes at which the knobs are varied (the largest sizes get only the default).
    metrics : tuple
        Error measures, the first the primary (``error`` in the CSV).
    overrides : tuple
        Parameters every run of the sweep gets (e.g. a shorter end time).
    """

    scene: str
    size_option: str
    sizes: tuple
    default_size: int
    knobs: dict
    knob_sizes: tuple
    metrics: tuple
    overrides: tuple = ()
    force_points: dict = field(default_factory=dict)
    front_per_size: bool = False
    """True where N is the problem (a Plummer sphere of N stars), not a resolution of one
    continuum solution: then each N has its own front."""
    repeats: int = 3
    """Repeats of the default run, its IC moved by :data:`PERTURBATION`, at each of
    ``knob_sizes``: their scatter gives the measured noise of every error and of the wall
    time (:func:`measured_noise`)."""
    realisations: tuple = ()
    """IC seeds (``make_ic(seed=...)``) every point is run for, where one realisation of the IC
    does not decide a comparison: the Plummer energy drift of one set of parameters varies by
    up to 2.4 times between seeds, while a 1e-6 move of one IC moves it by 1 %. The point's row
    is its run on the first seed, its time the median and its errors the geometric mean over
    the seeds (:func:`pool_realisations`); the other runs are ``realisation`` rows, and their
    scatter is the noise of the point (:func:`realisation_noise`)."""


@dataclass(frozen=True)
class Scaled:
    """A knob value given relative to the default at each size (``Scaled(0.75)``: 0.75 times
    it, rounded where the default is an integer), for a default that changes with N."""

    factor: float

    def of(self, default):
        value = self.factor * default
        return int(round(value)) if isinstance(default, (int, np.integer)) else value


EVRARD_END = 0.8
"""The Evrard runs stop at the comparison time of the 1D reference's profiles."""
RUN_CROSSINGS = 5.0
"""Length of the Plummer energy-drift runs, in half-mass crossing times."""
PLUMMER_DT_MAX = 0.6737917314628 / 64
"""The Plummer scene's dt_max (t_cross / 64): it sets every particle's step (no gravity step
sqrt(2 eta eps / |a|) is shorter at eta 0.0125 to 0.05, which gave bit-identical runs), so the
sweep varies dt_max, not eta."""
PLUMMER_SEEDS = (0, 1, 2, 3, 4)
"""The Plummer energy runs' IC realisations: the drift of one point varies by up to 2.4 times
between them, so each point is judged by its geometric mean over these five."""

SWEEPS = {
    "evrard": {
        False: Sweep("evrard", "n_particles", (2500, 5000, 10000, 20000), 10000,
                     # theta 0.9 is not swept here: 2.3-6.9 times the energy error of 0.6 at
                     # every N in three full sweeps, for 10-20 % less time (README)
                     {"Gravity:theta": (0.4,), "Gravity:opening": ("relative",),
                      "SPH:CFL_condition": (0.075, 0.3),
                      "SPH:neighbours": (Scaled(0.75), Scaled(1.5)),
                      # dt_max, not eta, caps the steps of the slowly falling outer gas
                      # (its gravity step sqrt(2 eta eps / |a|) is longer), and most of the
                      # energy error arises on those long steps (N = 5e3, theta 0.25:
                      # 2.9e-4 at dt_max 0.01, 4.2e-5 at 0.0025); eta moved no step count by
                      # more than 1 in 700, so it is not swept
                      "TimeIntegration:dt_max": (Scaled(0.5), Scaled(2.0)),
                      # the Balsara switch alone (fixed alpha, GADGET-2) is not swept: its
                      # profile was 30-50 % worse at every N in three full sweeps (README),
                      # and the sweep must end within 15 minutes
                      "SPH:viscosity_alpha_max": (1.0, 4.0)},
                     (2500, 5000, 10000, 20000), ("density_log_error", "energy_error"),
                     (f"TimeIntegration:time_end:{EVRARD_END}",), repeats=1),
        True: Sweep("evrard", "n_particles", (500, 1000, 2000), 1000, {}, (),
                    ("density_log_error", "energy_error"),
                    (f"TimeIntegration:time_end:{EVRARD_END}",)),
    },
    "sod": {
        False: Sweep("sod", "resolution", (32, 64, 128), 64,
                     {"SPH:kernel": ("cubic_spline", "wendland_c6"),
                      "SPH:CFL_condition": (0.075, 0.3), "SPH:viscosity_alpha": (0.4, 1.6),
                      "SPH:viscosity_switch": ("cullen_dehnen",)},
                     (32, 64), ("L1_rho", "L1_v_x", "L1_P")),
        True: Sweep("sod", "resolution", (16, 32), 32, {}, (), ("L1_rho", "L1_v_x", "L1_P")),
    },
    "sedov": {
        False: Sweep("sedov", "resolution", (24, 32, 48), 48,
                     {"SPH:kernel": ("wendland_c4", "wendland_c2"),
                      "SPH:CFL_condition": (0.075, 0.3), "SPH:viscosity_alpha": (0.4, 1.6),
                      "SPH:viscosity_switch": ("cullen_dehnen",)},
                     (24, 32), ("L1_rho", "shock_radius_error", "energy_error")),
        True: Sweep("sedov", "resolution", (16, 24, 32), 24, {}, (),
                    ("L1_rho", "shock_radius_error", "energy_error")),
    },
    "plummer": {
        False: Sweep("plummer", "n_particles", (3000, 10000), 10000,
                     # eta is not swept: under the scene's dt_max no particle's gravity step
                     # sqrt(2 eta eps / |a|) is the shorter one, so eta 0.0125, 0.025 and 0.05
                     # gave bit-identical runs (400 steps at N = 3000)
                     {"Gravity:theta": (0.4, 0.9), "Gravity:opening": ("relative",),
                      "TimeIntegration:dt_max": (PLUMMER_DT_MAX / 2, PLUMMER_DT_MAX * 4)},
                     (3000, 10000), ("force_rms", "energy_error"),
                     force_points={"sizes": (10_000, 100_000),
                                   "theta": (0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0),
                                   "alpha": (0.0025, 0.005, 0.01, 0.02),
                                   "pytreegrav_theta": (0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0),
                                   "targets": 2000, "repeats": 3}, front_per_size=True,
                     repeats=0, realisations=PLUMMER_SEEDS),
        True: Sweep("plummer", "n_particles", (1000,), 1000,
                    {"TimeIntegration:dt_max": (PLUMMER_DT_MAX / 2, PLUMMER_DT_MAX * 4)}, (1000,),
                    ("force_rms", "energy_error"),
                    force_points={"sizes": (2000,), "theta": (0.3, 0.6, 1.0), "alpha": (0.005,),
                                  "pytreegrav_theta": (0.3, 0.6, 1.0), "targets": 500,
                                  "repeats": 1}, front_per_size=True,
                    repeats=0, realisations=(0, 1, 2)),
    },
}


def sweep_for(scene: str, quick: bool = False) -> Sweep:
    """The sweep of ``scene`` (``quick``: the small one the test suite runs)."""
    if scene not in SWEEPS:
        raise ValueError(f"galsph accuracy: no sweep for scene {scene!r}; sweeps exist for "
                         f"{', '.join(sorted(SWEEPS))}")
    return SWEEPS[scene][bool(quick)]


# --- the points of a sweep ---------------------------------------------------------------

def default_values(sweep: Sweep, size=None) -> dict:
    """The default of every knob at ``size`` (default: the sweep's default size): the IC's
    parameter layer, as the scene makes it at that size, over galsph's defaults
    (``SPH:neighbours`` None resolves to the kernel's own number)."""
    from galsph.scenes import scene_by_name
    from galsph.sph.kernels import kernel_by_name

    scene = scene_by_name(sweep.scene)
    parameters = default_parameters()
    size = sweep.default_size if size is None else size
    made_layer = scene.make_ic(**{sweep.size_option: size}).parameters
    for section, values in made_layer.items():
        parameters.setdefault(section, {}).update(values)
    values = {}
    for knob in sweep.knobs:
        section, key = knob.split(":")
        value = parameters[section][key]
        if knob == "SPH:neighbours" and value is None:
            value = kernel_by_name(parameters["SPH"]["kernel"]).default_neighbours
        if knob == "SPH:neighbours":
            value = int(value)
        values[knob] = value
    return values


def sweep_points(sweep: Sweep) -> list[dict]:
    """Every run of the sweep: ``{"size": s, "knobs": {knob: value}, "default": bool}`` (and
    ``"repeat": seed`` for the repeats of the default)."""
    points = []
    for size in sweep.sizes:
        defaults = default_values(sweep, size)
        points.append({"size": size, "knobs": dict(defaults), "default": True})
        if size not in sweep.knob_sizes:
            continue
        varied = []
        for knob, alternatives in sweep.knobs.items():
            for value in alternatives:
                if isinstance(value, Scaled):
                    value = value.of(defaults[knob])
                if value == defaults[knob]:
                    continue
                knobs = dict(defaults)
                knobs[knob] = value
                varied.append({"size": size, "knobs": knobs, "default": False})
        # the repeats are spread through the size's runs, so that their median samples the
        # machine's speed over the same stretch of time as the runs it is compared with
        for seed in range(1, sweep.repeats + 1):
            at = round(seed * len(varied) / sweep.repeats) + seed - 1
            varied.insert(at, {"size": size, "knobs": dict(defaults), "default": False,
                               "repeat": seed})
        points += varied
    if not sweep.realisations:
        return points
    # every point on each seed in turn, so that the runs of one point sample the machine's
    # speed over the whole sweep, as do those it is compared with
    first, *others = sweep.realisations
    return [dict(point, seed=first) for point in points] + \
        [dict(point, seed=seed, realisation=True) for seed in others for point in points
         if "repeat" not in point]


def _overrides(sweep: Sweep, knobs: dict) -> list[str]:
    return list(sweep.overrides) + [f"{knob}:{value}" for knob, value in knobs.items()]


def _scene_errors(sweep: Sweep, scene, outdir) -> dict:
    """The sweep's error measures of one finished run."""
    result = scene.compare(outdir)
    errors = {}
    for metric in sweep.metrics:
        if metric == "density_log_error":
            errors[metric] = result["density_log_error"]
        elif metric == "energy_error":
            errors[metric] = result["energy_error_max"]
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


def run_point(sweep: Sweep, point: dict, workdir: Path) -> dict:
    """Make the IC, run it with the point's parameters, time it, measure its errors.

    A point with a ``"repeat"`` seed is the default run again with its IC perturbed by
    :data:`PERTURBATION` (:func:`perturb_positions`): row kind ``repeat``, kept out of the
    fronts. A point with a ``"seed"`` makes its IC with that seed (column ``seed``); with
    ``"realisation"`` it is one of the other realisations of a point (row kind
    ``realisation``, pooled into the point's row by :func:`pool_realisations`).
    """
    from galsph.io.snapshot import write_snapshot
    from galsph.scenes import scene_by_name
    from galsph.simulation import Simulation

    scene = scene_by_name(sweep.scene)
    seeded = {"seed": int(point["seed"])} if "seed" in point else {}
    made = scene.make_ic(**{sweep.size_option: point["size"]}, **seeded)
    repeat = point.get("repeat")
    if repeat is not None:
        perturb_positions(made, seed=int(repeat))
    label = f"{point['size']}_" + "_".join(str(v) for v in point["knobs"].values()) + \
        (f"_seed{point['seed']}" if seeded else "")
    case = Path(tempfile.mkdtemp(prefix=f"{sweep.scene}_{label}_", dir=workdir))
    ic = case / "ic.hdf5"
    write_snapshot(ic, made.particles, time=0.0, units=made.units, parameters=made.parameters,
                   physics=scene.PHYSICS, box_size=made.box_size)
    overrides = _overrides(sweep, point["knobs"])
    if sweep.scene == "plummer":
        t_cross = scene.half_mass_crossing_time()
        # snapshots every half crossing: the samples of the direct-summation energy error
        overrides += [f"TimeIntegration:time_end:{RUN_CROSSINGS * t_cross!r}",
                      f"Snapshots:delta_time:{t_cross / 2!r}"]
    sim = Simulation.from_ic(ic, output_dir=case / "out", verbose=False, overrides=overrides)
    sim.run()
    if sweep.scene == "plummer":
        errors = {"energy_error": energy_error_max(case / "out")}
    else:
        errors = _scene_errors(sweep, scene, case / "out")
    if sim.has_gravity and "energy_error" in errors:
        # the statistics' tree-potential figure is kept beside it, to show what it adds
        errors["energy_error_tree"] = errors["energy_error"]
        errors["energy_error"] = energy_error_direct(
            case / "out", sim.units.G, sim.parameters["Snapshots"]["basename"])
    row = {"code": "galsph", "kind": "run", "N": int(made.particles.n),
           sweep.size_option: point["size"], **point["knobs"],
           "wallclock_s": float(sim.timers.elapsed), "steps": int(sim.step_count), **errors,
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


# --- the front, the files, the plot --------------------------------------------------------

def pareto_front(times, errors, time_noise: float = 0.0,
                 error_noise: float = 0.0) -> np.ndarray:
    """Boolean mask of the points on the Pareto front of (time, error), both minimised: the
    one-measure case of :func:`joint_pareto_front` (whose docstring defines dominance within
    the noise). With both noises 0 this is the usual strict front.
    """
    errors = np.asarray(errors, dtype=np.float64)
    return joint_pareto_front(times, errors[:, None], time_noise, error_noise)


TIME_NOISE = 0.10
"""Smallest timing noise the fronts allow: run-to-run spread of wall times on a shared 2-core
machine (measured 10-30 %); the sweep's repeats can only raise it."""
ERROR_NOISE = 0.02
"""Smallest error noise the fronts allow (a measure without repeats, e.g. one force
evaluation, is deterministic); the sweep's repeats can only raise it."""


def _front_groups(rows: list[dict], metric: str, per_size: bool = False) -> list[list[dict]]:
    """The sets of galsph rows that share a front: all runs together where N is a resolution the
    user chooses (evrard, sod, sedov), each N apart where N is the problem (``per_size``: the
    Plummer runs) and for the force evaluations."""
    members = [r for r in rows if r["code"] == "galsph" and _finite(r.get(metric))]
    groups = []
    for kind in ("run", "force"):
        mine = [r for r in members if r["kind"] == kind]
        if kind == "run" and not per_size:
            groups.append(mine)
        else:
            groups += [[r for r in mine if r["N"] == n] for n in sorted({r["N"] for r in mine})]
    return [g for g in groups if g]


def measured_noise(rows: list[dict], metrics) -> dict:
    """The noise of each measure, and of the wall time, from the repeats of the default run.

    At each N that has ``repeat`` rows, the samples are the default run and its repeats (the
    same parameters, the IC perturbed by :data:`PERTURBATION`); sigma is the standard
    deviation of ln(value) over these S samples, and the noise is
    exp(sigma sqrt(1 + pi / (2 S))) - 1: one standard error of the ratio of one run (a knob's
    point) to the median of S runs (the default's point), as :func:`realisation_noise` is for
    two means over seeds. The largest over N; keys: the metrics and ``wallclock_s``; a
    measure without repeats is absent. Gravitational collapse and N-body runs are chaotic,
    so a tiny change grows into a real spread of, e.g., the energy error: two runs closer
    than it are equal as far as the sweep can tell.

    Not the range (max - min) / median, as before: the range grows with the number of
    samples and is set by the one slowest run (a Sedov sweep's repeats of 3.6-3.8 s and one of
    4.9 s gave 35 %), which let a run 16 % slower count as as fast.
    """
    noise = {}
    for default, repeats in _default_and_repeats(rows):
        for measure in ("wallclock_s", *metrics):
            values = np.array([_own(r, measure) for r in [default, *repeats]
                               if _finite(_own(r, measure))])
            if len(values) >= 2 and np.all(values > 0):
                spread = math.expm1(_log_sigma([values])
                                    * math.sqrt(1.0 + math.pi / (2 * len(values))))
                noise[measure] = max(noise.get(measure, 0.0), spread)
    return noise


def _log_sigma(samples) -> float | None:
    """The pooled standard deviation of ln(value) about each sample set's own mean (sets of
    positive values, S_k - 1 degrees of freedom each); None without a degree of freedom."""
    logs = [np.log(np.asarray(values, dtype=np.float64)) for values in samples]
    dof = sum(len(v) - 1 for v in logs)
    if dof < 1:
        return None
    return math.sqrt(sum(float(np.sum((v - v.mean()) ** 2)) for v in logs) / dof)


def realisation_noise(rows: list[dict], metrics) -> dict:
    """The noise of a point judged over IC realisations (:func:`pool_realisations`).

    At each N, sigma is the pooled standard deviation of ln(value) about each point's mean
    over its seeds (every point of that N with realisations, S_k - 1 degrees of freedom
    each), and the noise is exp(sigma sqrt(2 / S)) - 1 with S the fewest seeds of a point:
    one standard error of the ratio of two points' geometric means. Two points closer than it
    are equal as far as these seeds can tell. Keys: ``wallclock_s`` and the metrics; largest
    over N; a measure without realisations is absent.
    """
    noise = {}
    groups = list(_realisation_groups(rows))
    for n in sorted({point["N"] for point, _ in groups}):
        mine = [[point, *others] for point, others in groups if point["N"] == n]
        for measure in ("wallclock_s", *metrics):
            samples = [[_own(r, measure) for r in runs] for runs in mine]
            samples = [v for v in samples if all(_finite(x) and x > 0 for x in v)]
            sigma = _log_sigma(samples)
            if sigma is None:
                continue
            seeds = min(len(v) for v in samples)
            noise[measure] = max(noise.get(measure, 0.0), math.expm1(sigma * math.sqrt(2 / seeds)))
    return noise


def _realisation_key(row: dict):
    return row["N"], tuple(sorted((k, row[k]) for k in row if ":" in k))


def _realisation_groups(rows: list[dict]):
    """(point row, its ``realisation`` rows) for each point run on several IC seeds."""
    others = {}
    for row in rows:
        if row["code"] == "galsph" and row["kind"] == "realisation":
            others.setdefault(_realisation_key(row), []).append(row)
    for row in rows:
        if row["code"] == "galsph" and row["kind"] == "run" and \
                _realisation_key(row) in others:
            yield row, others[_realisation_key(row)]


def pool_realisations(rows: list[dict], metrics) -> None:
    """Each point run on several IC seeds gets its wall time as the median and each error as
    the geometric mean over its runs (in place; its own values kept as ``<measure>_single``).
    The errors of realisations scatter by a factor (the Plummer drift by up to 2.4), so the
    mean of their logarithms is the estimate, with the standard error of
    :func:`realisation_noise`; the wall time's scatter is the machine's, with outliers, hence
    the median."""
    for point, others in _realisation_groups(rows):
        for measure in ("wallclock_s", *metrics):
            values = [_own(r, measure) for r in [point, *others]]
            if not all(_finite(v) and v > 0 for v in values):
                continue
            point[f"{measure}_single"] = _own(point, measure)
            point[measure] = float(np.median(values) if measure == "wallclock_s"
                                   else np.exp(np.mean(np.log(values))))


def _default_and_repeats(rows: list[dict]):
    """(default-parameter run, its repeats) for each N that has repeats."""
    galsph = [r for r in rows if r["code"] == "galsph"]
    for n in sorted({r["N"] for r in galsph if r["kind"] == "repeat"}):
        repeats = [r for r in galsph if r["kind"] == "repeat" and r["N"] == n]
        for default in (r for r in galsph if r["kind"] == "run" and r["N"] == n
                        and r["default_parameters"]):
            yield default, repeats


def _own(row: dict, measure: str):
    """A run's own value of ``measure`` (before :func:`pool_repeats` replaced it by a median)."""
    single = row.get(f"{measure}_single")
    return single if _finite(single) else row.get(measure)


def pool_repeats(rows: list[dict], metrics) -> None:
    """The default run's wall time and measures become the medians over it and its repeats
    (in place; its own values are kept as ``<measure>_single``). The first run at a size is the
    default, and it runs measurably slower than the same run repeated (10-20 % in the Plummer
    sweep: new array sizes, cold caches), so one sample would put the default behind the knobs
    it is compared with; the median of all its runs is the better estimate of the same run."""
    for default, repeats in _default_and_repeats(rows):
        for measure in ("wallclock_s", *metrics):
            own = _own(default, measure)
            values = [v for v in [own] + [r.get(measure) for r in repeats] if _finite(v)]
            if _finite(own) and len(values) >= 2:
                default[f"{measure}_single"] = own
                default[measure] = float(np.median(values))


def front_noise(rows: list[dict], metrics) -> tuple[float, dict]:
    """The timing noise and the error noise of each metric the fronts use: the measured
    spreads of :func:`measured_noise` and :func:`realisation_noise`, never below
    :data:`TIME_NOISE` and :data:`ERROR_NOISE`."""
    noise = measured_noise(rows, metrics)
    for measure, value in realisation_noise(rows, metrics).items():
        noise[measure] = max(noise.get(measure, 0.0), value)
    time_noise = max(TIME_NOISE, noise.get("wallclock_s", 0.0))
    return time_noise, {m: max(ERROR_NOISE, noise.get(m, 0.0)) for m in metrics}


def add_front_columns(rows: list[dict], metrics, per_size: bool = False) -> None:
    """``on_front_<metric>`` (1/0) for every galsph row that has the metric, and ``on_front``
    (1/0) for the joint front over all the metrics a row has (:func:`joint_pareto_front`), in
    place, over the groups of :func:`_front_groups`, within the noise of :func:`front_noise`."""
    time_noise, error_noise = front_noise(rows, metrics)
    for metric in metrics:
        for members in _front_groups(rows, metric, per_size):
            front = pareto_front([r["wallclock_s"] for r in members],
                                 [r[metric] for r in members], time_noise,
                                 error_noise[metric])
            for row, flag in zip(members, front):
                row[f"on_front_{metric}"] = int(flag)
    groups = {tuple(id(r) for r in g): g for m in metrics
              for g in _front_groups(rows, m, per_size)}
    for members in groups.values():
        mine = [m for m in metrics if all(_finite(r.get(m)) for r in members)]
        front = joint_pareto_front([r["wallclock_s"] for r in members],
                                   [[r[m] for m in mine] for r in members], time_noise,
                                   [error_noise[m] for m in mine])
        for row, flag in zip(members, front):
            row["on_front"] = int(flag)


def joint_pareto_front(times, errors, time_noise: float = 0.0,
                       error_noise: float = 0.0) -> np.ndarray:
    """Boolean mask of the points on the Pareto front of (time, every error), all minimised.

    ``errors`` is (points, metrics). Point j dominates point i when it is as good as i within
    the noise in time and in every metric (``t_j <= (1 + time_noise) t_i``,
    ``e_j <= (1 + error_noise) e_i``) and better than i beyond the noise in one of them
    (``t_j < (1 - time_noise) t_i`` or ``e_j < (1 - error_noise) e_i``); ``error_noise`` is one
    value or one per metric. Within the noise counts as no worse: a run 5 % slower on a machine
    whose timings scatter by 10 % and 30 % more accurate beats the other. With both noises 0
    this is the usual strict front. A scene with several error measures (the Evrard profile
    and its energy error) is judged on this front: a run that is faster and as accurate in the
    profile but conserves energy worse (a longer time step) is a trade, not a better choice.
    """
    times = np.asarray(times, dtype=np.float64)
    errors = np.asarray(errors, dtype=np.float64).reshape(len(times), -1)
    error_noise = np.broadcast_to(np.asarray(error_noise, dtype=np.float64), errors.shape[1:])
    valid = np.isfinite(times) & np.all(np.isfinite(errors), axis=1)
    on_front = valid.copy()
    for i in np.flatnonzero(valid):
        as_good = (times <= (1.0 + time_noise) * times[i]) & \
            np.all(errors <= (1.0 + error_noise) * errors[i], axis=1)
        better = (times < (1.0 - time_noise) * times[i]) | \
            np.any(errors < (1.0 - error_noise) * errors[i], axis=1)
        if np.any(as_good & better & valid):
            on_front[i] = False
    return on_front


def _finite(value) -> bool:
    return isinstance(value, (int, float)) and math.isfinite(value)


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
    "L1_rho": "L1(rho) against the exact solution",
    "L1_v_x": "L1(v_x) against the exact solution",
    "L1_P": "L1(P) against the exact solution",
    "shock_radius_error": "|R_shock / R_exact - 1|",
    "force_rms": "RMS |da|/|a| against direct summation",
}


def plot_sweep(rows: list[dict], sweep: Sweep, path: Path) -> None:
    """Error against wall time, one panel per metric: the points (colour: N; squares: the
    force evaluations over the geometric opening angle, diamonds: the relative criterion, in
    the force evaluations and the runs), the Pareto front of each group of
    :func:`_front_groups`, the default parameters (open stars; the default run filled), the
    repeats of the default (grey crosses: the noise), the runs on other IC seeds (grey dots),
    pytreegrav's curve over theta where present."""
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


def defaults_on_front(rows: list[dict], metric: str | None) -> list[tuple[int, bool]]:
    """(N, on the front?) of each default-parameter galsph row that has ``metric`` (None: the
    joint front of all the metrics, ``on_front``)."""
    column = "on_front" if metric is None else f"on_front_{metric}"
    return [(int(r["N"]), bool(r.get(column, 0))) for r in rows
            if r["code"] == "galsph" and r["default_parameters"] and column in r]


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
    from galsph.io.snapshot import write_snapshot
    from galsph.scenes import scene_by_name
    from galsph.simulation import Simulation

    scene = scene_by_name(sweep.scene)
    made = scene.make_ic(**{sweep.size_option: min(sweep.sizes)})
    ic = workdir / "warm_up.hdf5"
    write_snapshot(ic, made.particles, time=0.0, units=made.units, parameters=made.parameters,
                   physics=scene.PHYSICS, box_size=made.box_size)
    dt_max = made.parameters.get("TimeIntegration", {}).get("dt_max")
    step = dt_max if dt_max else 1e-3
    Simulation.from_ic(ic, verbose=False, overrides=[
        f"TimeIntegration:time_end:{4 * step!r}"]).run()
