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

- ``zeldovich`` (comoving gravity): the dark-matter plane wave at a_c / 2 against the exact
  Zel'dovich solution (``position_rms_error``, ``velocity_rms_error``).
- ``box`` (comoving gravity + SPH; scene ``cosmo``): a 2 x 16^3 gas + DM box in 25 Mpc/h to z =
  0 against a run of the same IC at high accuracy (``Sweep.reference``: alpha 5e-4, mesh 4n,
  r_cut_max 6, dt_max 2.5e-3), run once and reused: the rms ln(P / P_ref) of all matter below
  the particles' Nyquist wave number (``power_error``) and the mean |ln(M200c / M200c,ref)| of
  the ten most massive halos matched by rank (``halo_mass_error``), over alpha, the geometric
  criterion, the mesh and dt_max.

The wall time of a point is its run's, taken when the run ends: the comparison (a reference run,
the direct-summation energies) is not in it.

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

Modules
-------
:mod:`galsph.accuracy.sweeps`
    The sweeps (:data:`SWEEPS`, :func:`sweep_for`) and the list of runs each makes.
:mod:`galsph.accuracy.runner`
    One run point, its wall time and errors; the Plummer force points; :func:`run_sweep`.
:mod:`galsph.accuracy.fronts`
    The Pareto fronts within the noise, the noise measures, the pooling of repeats and of
    realisations.
:mod:`galsph.accuracy.output`
    The CSV and the plot, and :func:`replot` (both redone from an existing CSV).

Every public name is re-exported here: ``from galsph import accuracy; accuracy.pareto_front(...)``.

Parameters read: none (each run reads its scene's recommended parameters plus the sweep's
overrides; defaults from :mod:`galsph.config`).

Dependencies: :mod:`galsph.scenes`, :mod:`galsph.simulation`, :mod:`galsph.gravity`,
matplotlib (the plot), tqdm (the progress bar, on a terminal); pytreegrav optional
(``pip install -e ".[bench]"``).
"""

from galsph.accuracy.fronts import (ERROR_NOISE, TIME_NOISE, add_front_columns,
                                    defaults_on_front, front_noise, joint_pareto_front,
                                    measured_noise, pareto_front, pool_realisations,
                                    pool_repeats, realisation_noise)
from galsph.accuracy.output import METRIC_LABELS, plot_sweep, read_csv, replot, write_csv
from galsph.accuracy.runner import (PERTURBATION, energy_error_direct, energy_error_max,
                                    force_error, force_points, force_targets,
                                    perturb_positions, run_point, run_sweep, warm_up)
from galsph.accuracy.sweeps import (EVRARD_END, PLUMMER_DT_MAX, PLUMMER_SEEDS, RUN_CROSSINGS,
                                    SWEEPS, Scaled, Sweep, default_values, sweep_for,
                                    sweep_points)

__all__ = ["ERROR_NOISE", "EVRARD_END", "METRIC_LABELS", "PERTURBATION", "PLUMMER_DT_MAX",
           "PLUMMER_SEEDS", "RUN_CROSSINGS", "SWEEPS", "Scaled", "Sweep", "TIME_NOISE",
           "add_front_columns", "default_values", "defaults_on_front", "energy_error_direct",
           "energy_error_max", "force_error", "force_points", "force_targets", "front_noise",
           "joint_pareto_front", "measured_noise", "pareto_front", "perturb_positions",
           "plot_sweep", "pool_realisations", "pool_repeats", "read_csv", "realisation_noise",
           "replot", "run_point", "run_sweep", "sweep_for", "sweep_points", "warm_up",
           "write_csv"]
