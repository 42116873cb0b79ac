"""``galsph accuracy``: the quick sweeps of every scene (rows, plot, errors falling with
resolution and accuracy), the Pareto front, and the Plummer force errors against an
independent direct summation."""

import csv
import math
import subprocess
import sys

import numpy as np
import pytest

from galsph import accuracy
from galsph.gravity import accelerations
from galsph.scenes import plummer


def test_pareto_front_by_hand():
    times = [1.0, 2.0, 3.0, 1.5, 4.0]
    errors = [0.5, 0.2, 0.1, 0.6, 0.1]
    #        front  front  front  dominated by 0  dominated by 2 (slower, as wrong)
    assert accuracy.pareto_front(times, errors).tolist() == [True, True, True, False, False]
    # a point beaten only within the noise stays on the front
    assert accuracy.pareto_front([1.0, 0.95], [0.1, 0.1], time_noise=0.1).tolist() == \
        [True, True]
    assert accuracy.pareto_front([1.0, 0.8], [0.1, 0.1], time_noise=0.1).tolist() == \
        [False, True]
    assert accuracy.pareto_front([1.0, 1.0], [0.1, 0.099], 0.1, 0.02).tolist() == [True, True]
    assert accuracy.pareto_front([1.0, 1.0], [0.1, 0.09], 0.1, 0.02).tolist() == [False, True]


def test_joint_front_by_hand():
    # point 1 is faster and as good in the first measure, worse in the second: a trade
    times = [1.0, 0.7, 1.0, 1.2]
    errors = [[0.10, 1e-4], [0.10, 3e-4], [0.08, 1e-4], [0.10, 1e-4]]
    #        front        front (trade)  dominates 0 and 3  dominated (slower, no better)
    assert accuracy.joint_pareto_front(times, errors, 0.1, 0.02).tolist() == \
        [False, True, True, False]
    # with one measure it is the one-measure front
    rng = np.random.default_rng(3)
    t, e = rng.uniform(1, 2, 20), rng.uniform(0.1, 0.2, 20)
    assert accuracy.joint_pareto_front(t, e[:, None], 0.1, 0.02).tolist() == \
        accuracy.pareto_front(t, e, 0.1, 0.02).tolist()


def test_noise_is_one_standard_error_from_the_repeats():
    rows = [{"code": "galsph", "kind": "run", "N": 10, "default_parameters": 1,
             "wallclock_s": 1.0, "e": 1.0},
            {"code": "galsph", "kind": "repeat", "N": 10, "default_parameters": 0,
             "wallclock_s": 1.3, "e": 1.5},
            {"code": "galsph", "kind": "repeat", "N": 10, "default_parameters": 0,
             "wallclock_s": 1.1, "e": 1.2},
            {"code": "galsph", "kind": "run", "N": 10, "default_parameters": 0,
             "wallclock_s": 0.1, "e": 9.0}]  # another knob: not a sample
    noise = accuracy.measured_noise(rows, ["e"])

    def standard_error(values):  # of one run against the median of the three
        return math.expm1(np.std(np.log(values), ddof=1) * math.sqrt(1 + math.pi / 6))

    assert noise["wallclock_s"] == pytest.approx(standard_error([1.0, 1.3, 1.1]))
    assert noise["e"] == pytest.approx(standard_error([1.0, 1.5, 1.2]))
    time_noise, error_noise = accuracy.front_noise(rows, ["e", "f"])
    assert time_noise == pytest.approx(noise["wallclock_s"])
    assert error_noise["f"] == accuracy.ERROR_NOISE
    # one slow repeat among steady runs: 35 % as a range (max - min) / median, 18 % as one
    # standard error
    slow = [dict(rows[0], wallclock_s=3.7)] + [dict(rows[1], wallclock_s=t)
                                               for t in (3.6, 3.8, 4.9)]
    assert accuracy.measured_noise(slow, [])["wallclock_s"] == pytest.approx(0.18, abs=0.01)


def test_default_point_is_the_median_of_its_runs():
    rows = [{"code": "galsph", "kind": "run", "N": 10, "default_parameters": 1,
             "wallclock_s": 1.4, "e": 1.0},
            {"code": "galsph", "kind": "run", "N": 10, "default_parameters": 0,
             "wallclock_s": 1.2, "e": 1.0}]
    rows += [{"code": "galsph", "kind": "repeat", "N": 10, "default_parameters": 0,
              "wallclock_s": t, "e": 1.0} for t in (1.0, 1.1, 1.0)]
    accuracy.pool_repeats(rows, ["e"])
    assert rows[0]["wallclock_s"] == pytest.approx(1.05) and rows[0]["wallclock_s_single"] == 1.4
    assert rows[1]["wallclock_s"] == 1.2  # another knob keeps its own
    accuracy.pool_repeats(rows, ["e"])  # idempotent (replot)
    assert rows[0]["wallclock_s"] == pytest.approx(1.05)
    own_and_repeats = np.log([1.4, 1.0, 1.1, 1.0])  # the noise uses each run's own time
    assert accuracy.measured_noise(rows, ["e"])["wallclock_s"] == pytest.approx(
        math.expm1(np.std(own_and_repeats, ddof=1) * math.sqrt(1 + math.pi / 8)))


def test_repeat_perturbs_far_below_the_spacing_inside_the_box():
    from galsph.scenes import sod

    made = sod.make_ic(resolution=8)
    before = made.particles.Coordinates.copy()
    accuracy.perturb_positions(made, seed=1)
    moved = np.abs(made.particles.Coordinates - before)
    moved = np.minimum(moved, np.abs(moved - np.asarray(made.box_size)))  # wrapped ones
    spacing = float(np.ptp(before)) / 8
    assert 0 < moved.max() < 1e-4 * spacing
    assert np.all((made.particles.Coordinates >= 0) &
                  (made.particles.Coordinates < np.asarray(made.box_size)))


def test_direct_energy_error_reads_snapshots_and_ignores_their_potentials(tmp_path):
    # two bodies (G = 1, masses 1 and 2): at separation 1 at rest, E = -2; at separation 2
    # with speeds 0.5 and 0.25 (momentum zero), E = 0.1875 - 1 = -0.8125; the stored
    # potentials are nonsense and must not matter
    from galsph.io.snapshot import write_snapshot
    from galsph.particles import Particles

    for index, (separation, v1, v2) in enumerate([(1.0, 0.0, 0.0), (2.0, 0.5, -0.25)]):
        p = Particles.from_arrays([[0, 0, 0], [separation, 0, 0]],
                                  [[v1, 0, 0], [v2, 0, 0]], [1.0, 2.0], softening=0.01)
        p.Potential[:] = 1e3
        write_snapshot(tmp_path / f"snapshot_{index:04d}.hdf5", p, time=float(index),
                       units=plummer.NBODY_UNITS, parameters=None, physics=None)
    assert accuracy.energy_error_direct(tmp_path, G=1.0) == pytest.approx(
        abs(-0.8125 + 2.0) / 2.0, rel=1e-12)
    with pytest.raises(RuntimeError, match="two snapshots"):
        accuracy.energy_error_direct(tmp_path / "missing", G=1.0)


def test_sweep_points_vary_one_knob_at_a_time():
    sweep = accuracy.sweep_for("sod")
    points = accuracy.sweep_points(sweep)
    defaults = accuracy.default_values(sweep)
    assert defaults["SPH:kernel"] == "wendland_c4"  # the tube scenes' kernel
    for point in points:
        changed = [k for k, v in point["knobs"].items() if v != defaults[k]]
        assert len(changed) == (0 if point["default"] or "repeat" in point else 1)
    assert sum(p["default"] for p in points) == len(sweep.sizes)
    # the repeats of the default are spread through each size's runs, the last one last
    at = [k for k, p in enumerate(points) if "repeat" in p and p["size"] == sweep.sizes[0]]
    same = [k for k, p in enumerate(points) if p["size"] == sweep.sizes[0]]
    assert len(at) == sweep.repeats and at[-1] == same[-1] and at[0] < same[-1] - 1


def test_every_point_runs_on_every_seed_in_turn():
    sweep = accuracy.sweep_for("plummer")
    points = accuracy.sweep_points(sweep)
    alone = [p for p in points if p["seed"] == sweep.realisations[0]]
    assert not any("realisation" in p for p in alone) and sweep.repeats == 0
    assert all(p.get("realisation") for p in points if p not in alone)
    assert "TimeIntegration:eta" not in alone[0]["knobs"]  # it does not bind (sweep comment)
    # seed by seed: each point's runs are spread through the sweep
    assert [p["seed"] for p in points] == [s for s in sweep.realisations for _ in alone]
    for seed in sweep.realisations:
        mine = [p for p in points if p["seed"] == seed]
        assert [(p["size"], p["knobs"], p["default"]) for p in mine] == \
            [(p["size"], p["knobs"], p["default"]) for p in alone]


def realisation_rows(point_values, other_values, times=None):
    rows = []
    for values, kind in ((point_values, "run"), *((v, "realisation") for v in other_values)):
        rows.append({"code": "galsph", "kind": kind, "N": 10, "Gravity:theta": values[0],
                     "default_parameters": int(kind == "run"), "e": values[1],
                     "wallclock_s": values[2]})
    return rows


def test_a_point_over_seeds_is_their_geometric_mean_and_median_time():
    rows = realisation_rows((0.6, 1.0, 3.0), [(0.6, 4.0, 1.0), (0.6, 2.0, 2.0)])
    rows += realisation_rows((0.4, 5.0, 9.0), [(0.4, 5.0, 9.0)])
    rows.append({"code": "galsph", "kind": "force", "N": 10, "Gravity:theta": 0.6,
                 "default_parameters": 1, "e": 7.0, "wallclock_s": 0.1})  # not a run
    accuracy.pool_realisations(rows, ["e"])
    assert rows[0]["e"] == pytest.approx(2.0) and rows[0]["e_single"] == 1.0
    assert rows[0]["wallclock_s"] == 2.0 and rows[0]["wallclock_s_single"] == 3.0
    assert rows[1]["e"] == 4.0 and rows[3]["e"] == pytest.approx(5.0) and rows[-1]["e"] == 7.0
    accuracy.pool_realisations(rows, ["e"])  # idempotent (replot)
    assert rows[0]["e"] == pytest.approx(2.0) and rows[0]["wallclock_s"] == 2.0


def test_realisation_noise_is_the_standard_error_of_a_ratio_of_means():
    # ln e about each point's mean: (-ln 2, ln 2) and (0, 0); pooled sigma^2 = 2 ln^2 2 / 2
    rows = realisation_rows((0.6, 1.0, 1.0), [(0.6, 4.0, 1.0)])
    rows += realisation_rows((0.4, 3.0, 1.0), [(0.4, 3.0, 1.0)])
    noise = accuracy.realisation_noise(rows, ["e"])
    assert noise["e"] == pytest.approx(math.expm1(math.log(2.0) * math.sqrt(2 / 2)))
    assert noise["wallclock_s"] == 0.0
    time_noise, error_noise = accuracy.front_noise(rows, ["e"])
    assert time_noise == accuracy.TIME_NOISE and error_noise["e"] == pytest.approx(noise["e"])
    accuracy.pool_realisations(rows, ["e"])  # pooling does not change the noise
    assert accuracy.realisation_noise(rows, ["e"])["e"] == pytest.approx(noise["e"])


def test_unknown_scene_is_named(capsys):
    from galsph.cli import main

    assert main(["accuracy", "noh", "--quick"]) == 2
    assert ("box, evrard, gresho, kelvin_helmholtz, plummer, sedov, sod, square, zeldovich"
            in capsys.readouterr().err)


@pytest.fixture(scope="module")
def quick_sweeps(tmp_path_factory):
    """Run each scene's quick sweep once through the command line (``galsph accuracy``)."""
    out = tmp_path_factory.mktemp("accuracy")
    results = {}
    for scene in ("plummer", "sod", "sedov", "evrard", "zeldovich", "box"):
        done = subprocess.run([sys.executable, "-m", "galsph", "accuracy", scene, "--quick",
                               "-o", str(out)], capture_output=True, text=True)
        assert done.returncode == 0, done.stderr
        print(done.stdout)
        with open(out / f"accuracy_{scene}.csv", newline="") as handle:
            results[scene] = list(csv.DictReader(handle))
    return out, results


@pytest.mark.parametrize("scene", ["plummer", "sod", "sedov", "evrard", "zeldovich", "box"])
def test_quick_sweep_rows_and_plot(quick_sweeps, scene):
    out, results = quick_sweeps
    rows = results[scene]
    assert rows
    for row in rows:
        assert float(row["wallclock_s"]) > 0
        assert np.isfinite(float(row["error"])) and float(row["error"]) > 0
        assert row["metric"] in accuracy.METRIC_LABELS
        assert int(row["N"]) > 0
    assert sum(int(row["default"]) for row in rows) >= 1
    assert all(row["on_front"] in ("0", "1") for row in rows
               if row["code"] == "galsph" and row["kind"] not in ("repeat", "realisation"))
    png = out / f"accuracy_{scene}.png"
    import matplotlib.image

    image = matplotlib.image.imread(png)
    assert image.shape[0] > 200 and image.shape[1] > 300
    assert np.std(image[..., :3]) > 0.05  # not a blank canvas


def falls(values, noise=0.1):
    """Each value at most (1 + noise) times the one before, and the last below the first."""
    values = [float(v) for v in values]
    return all(b <= a * (1 + noise) for a, b in zip(values, values[1:])) and \
        values[-1] < values[0]


@pytest.mark.parametrize("scene", ["sod", "sedov", "evrard"])
def test_error_falls_with_resolution(quick_sweeps, scene):
    rows = [r for r in quick_sweeps[1][scene] if r["code"] == "galsph"]
    rows.sort(key=lambda r: int(r["N"]))
    print([(r["N"], r["error"]) for r in rows])
    assert len(rows) >= 2 and falls([r["error"] for r in rows])


def test_plummer_errors_fall_with_accuracy(quick_sweeps):
    rows = quick_sweeps[1]["plummer"]
    geometric = sorted((r for r in rows if r["code"] == "galsph" and r["kind"] == "force"
                        and r["Gravity:opening"] == "geometric"),
                       key=lambda r: -float(r["Gravity:theta"]))
    assert len(geometric) >= 3 and falls([r["force_rms"] for r in geometric], noise=0.0)
    runs = sorted((r for r in rows if r["kind"] == "run"),
                  key=lambda r: -float(r["TimeIntegration:dt_max"]))
    assert len(runs) >= 3 and falls([r["energy_error"] for r in runs])
    theirs = [r for r in rows if r["code"] == "pytreegrav"]
    if theirs:  # pytreegrav installed: its curve is on the same particles
        assert {r["N"] for r in theirs} == {r["N"] for r in geometric}


def gadget_spline_accelerations(x, m, eps, targets):
    """Direct summation in numpy, written from GADGET-2's spline-softened force (Springel 2005,
    eq. 4; h = 2.8 eps): independent of galsph's numba kernels."""
    h = 2.8 * eps
    out = np.zeros((len(targets), 3))
    for k, i in enumerate(targets):
        d = x - x[i]
        r = np.sqrt(np.sum(d * d, axis=1))
        r[i] = 1.0
        hij = np.maximum(h[i], h)
        u = r / hij
        factor = 1.0 / r ** 3
        inner = u < 0.5
        middle = (u >= 0.5) & (u < 1.0)
        hinv3 = 1.0 / hij ** 3
        factor[inner] = hinv3[inner] * (32.0 / 3.0 + u[inner] ** 2 * (32.0 * u[inner] - 38.4))
        um = u[middle]
        factor[middle] = hinv3[middle] * (64.0 / 3.0 - 48.0 * um + 38.4 * um ** 2
                                          - 32.0 / 3.0 * um ** 3 - 1.0 / 15.0 / um ** 3)
        factor[i] = 0.0
        out[k] = np.sum((m * factor)[:, None] * d, axis=0)
    return out


def test_plummer_force_errors_agree_with_an_independent_direct_sum(quick_sweeps):
    rows = [r for r in quick_sweeps[1]["plummer"]
            if r["code"] == "galsph" and r["kind"] == "force"]
    spec = accuracy.sweep_for("plummer", quick=True).force_points
    n = int(rows[0]["N"])
    p = plummer.make_ic(n_particles=n, seed=1).particles
    targets = accuracy.force_targets(n, spec["targets"], seed=1)
    reference = gadget_spline_accelerations(p.Coordinates, p.Masses, p.Softening, targets)
    for row in rows:
        opening = row["Gravity:opening"]
        keywords = ({"opening": "geometric", "theta": float(row["Gravity:theta"])}
                    if opening == "geometric" else
                    {"opening": "relative", "alpha": float(row["Gravity:alpha"])})
        acc = accelerations(p.Coordinates, p.Masses, p.Softening, **keywords)[targets]
        independent = accuracy.force_error(acc, reference)
        print(opening, row.get("Gravity:theta") or row.get("Gravity:alpha"),
              float(row["force_rms"]), independent)
        assert float(row["force_rms"]) == pytest.approx(independent, rel=0.10)


def test_a_varied_kernel_brings_its_own_neighbour_number():
    """The mixing sweeps vary the kernel beside the neighbour number: the other kernel runs at
    its own default (Wendland C4 at 200, not the cubic spline's 48, and the reverse)."""
    from galsph.accuracy.sweeps import sweep_for, sweep_points

    for scene, kernel, neighbours in (("gresho", "wendland_c4", 200),
                                      ("kelvin_helmholtz", "cubic_spline", 48),
                                      ("square", "cubic_spline", 48)):
        varied = [p["knobs"] for p in sweep_points(sweep_for(scene))
                  if not p["default"] and p["knobs"]["SPH:kernel"] == kernel]
        assert varied and all(k["SPH:neighbours"] == neighbours for k in varied), scene
