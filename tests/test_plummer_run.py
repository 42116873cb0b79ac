"""A 1e4-particle Plummer sphere with the scene's defaults: equilibrium physics (energy
conserved, virial ratio 2K/|W| ~ 1, Lagrangian radii stay put) over one half-mass crossing time
in the default run (~3 s on an idle 2-core machine) and over the scene's ten (23 s, 45 s of
CPU) in the slow one. Bounds are within 3x of the values measured for seed 42 (in each test's
docstring).
"""

import h5py
import numpy as np
import pytest

from galsph.io.snapshot import write_snapshot
from galsph.scenes import plummer
from galsph.simulation import Simulation


def lagrangian_radii(path, fractions=(0.1, 0.5, 0.9)):
    with h5py.File(path, "r") as snapshot:
        x = snapshot["PartType1/Coordinates"][...]
        m = snapshot["PartType1/Masses"][...]
    centre = np.average(x, axis=0, weights=m)
    r = np.linalg.norm(x - centre, axis=1)
    order = np.argsort(r)
    cumulative = np.cumsum(m[order]) / m.sum()
    return np.interp(fractions, cumulative, r[order])


def run_plummer(tmp_path, n, **overrides):
    made = plummer.make_ic(n_particles=n, seed=42)
    ic = tmp_path / "plummer.hdf5"
    write_snapshot(ic, made.particles, time=0.0, units=made.units, parameters=made.parameters,
                   physics=plummer.PHYSICS)
    out = tmp_path / "out"
    sim = Simulation.from_ic(ic, output_dir=out, verbose=False,
                             overrides=[f"{k}:{v}" for k, v in overrides.items()])
    sim.run()
    return sim, out


def test_plummer_few_steps(tmp_path):
    """Default run: a short Plummer run keeps its energy (every scene runs a few steps)."""
    sim, out = run_plummer(tmp_path, 1000, **{"TimeIntegration:time_end": 0.2})
    stats = np.loadtxt(out / "statistics.txt")
    e_total = stats[:, 6]
    assert np.max(np.abs(e_total / e_total[0] - 1)) < 9e-6  # measured 3.1e-6 (24 steps)


def equilibrium(out):
    """Largest |dE/E|, the virial ratios 2K/|W|, the change of the 10/50/90 % Lagrangian radii
    from the first snapshot to the last, and the largest |p - p0|, from a run's outputs."""
    stats = np.loadtxt(out / "statistics.txt")
    e_kin, e_pot, e_total = stats[:, 3], stats[:, 5], stats[:, 6]
    energy_error = np.max(np.abs(e_total / e_total[0] - 1))
    virial = 2 * e_kin / np.abs(e_pot)
    snapshots = sorted(out.glob("snapshot_*.hdf5"))
    start, end = lagrangian_radii(snapshots[0]), lagrangian_radii(snapshots[-1])
    # Momentum: the tree force is not antisymmetric, so total momentum random-walks; it is
    # compared with the system's momentum scale M * sigma (sigma ~ 0.5 in Henon units).
    momentum = np.linalg.norm(stats[:, 7:10] - stats[0, 7:10], axis=1).max()
    print(f"energy error {energy_error:.2e}, virial {virial.min():.4f}..{virial.max():.4f}, "
          f"Lagrangian radii {start} -> {end} ({end / start - 1}), momentum drift "
          f"{momentum:.2e}")
    return energy_error, virial, end / start - 1.0, momentum, len(snapshots)


def test_plummer_equilibrium_over_one_crossing_time(tmp_path):
    """The default run's version of the slow test below: N = 1e4 for one half-mass crossing
    time (80 steps). Measured (seed 42): |dE/E| 1.5e-5, 2K/|W| 1.009..1.010, 10/50/90 %
    radii -2.1 %, -0.3 %, +0.4 % (sampling noise of the inner 1000 particles), |p - p0| 5e-6."""
    t_cross = plummer.half_mass_crossing_time()
    sim, out = run_plummer(tmp_path, 10_000, **{"TimeIntegration:time_end": t_cross,
                                                "Snapshots:delta_time": t_cross})
    assert sim.time == pytest.approx(t_cross)
    energy_error, virial, radii_change, momentum, snapshots = equilibrium(out)
    assert snapshots == 2
    assert energy_error < 4.5e-5
    assert np.all(np.abs(virial - 1) < 0.03), virial
    assert np.all(np.abs(radii_change) < 0.06), radii_change
    assert momentum < 1.6e-5


@pytest.mark.slow
def test_plummer_equilibrium_over_ten_crossing_times(tmp_path):
    """The scene's default run (23 s on an idle 2-core machine). Measured (seed 42):
    |dE/E| 5.1e-5, 2K/|W| 0.991..1.010, radii -0.9 %, +0.9 %, +2.9 %, |p - p0| 3.6e-5."""
    sim, out = run_plummer(tmp_path, 10_000)
    t_cross = plummer.half_mass_crossing_time()
    assert sim.time == pytest.approx(10 * t_cross)
    energy_error, virial, radii_change, momentum, snapshots = equilibrium(out)
    assert snapshots == 11
    assert energy_error <= 1.5e-4, energy_error
    assert np.all(np.abs(virial - 1) < 0.03), virial
    assert np.all(np.abs(radii_change) < 0.05), radii_change
    assert momentum < 1.1e-4
