"""The Pareto fronts of a sweep within the measured noise, and the pooling of a point's runs.

A run is on the front when no other run of its group (:func:`_front_groups`) is as good within
the noise in time and in every error, and better beyond it in one (:func:`joint_pareto_front`;
:func:`pareto_front` for one measure). The noise is measured, from the default's repeats
(:func:`measured_noise`) and from the scatter over IC seeds (:func:`realisation_noise`), and
never taken below :data:`TIME_NOISE` and :data:`ERROR_NOISE` (:func:`front_noise`). Before the
fronts are taken, the default's runs are pooled into medians (:func:`pool_repeats`) and each
point's realisations into a median time and geometric-mean errors (:func:`pool_realisations`).
The rows are those of :mod:`galsph.accuracy.runner` (or of an ``accuracy_SCENE.csv`` read back).

Parameters read: none.
"""

from __future__ import annotations

import math

import numpy as np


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
    same parameters, the IC perturbed by :data:`~galsph.accuracy.runner.PERTURBATION`); sigma
    is the standard deviation of ln(value) over these S samples, and the noise is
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


def defaults_on_front(rows: list[dict], metric: str | None) -> list[tuple[int, bool]]:
    """(N, on the front?) of each default-parameter galsph row that has ``metric`` (None: the
    joint front of all the metrics, ``on_front``)."""
    column = "on_front" if metric is None else f"on_front_{metric}"
    return [(int(r["N"]), bool(r.get(column, 0))) for r in rows
            if r["code"] == "galsph" and r["default_parameters"] and column in r]


def _finite(value) -> bool:
    return isinstance(value, (int, float)) and math.isfinite(value)
