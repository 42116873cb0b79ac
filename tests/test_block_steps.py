"""Hydro block steps against one global step at the smallest step the block run took.

The N-body version is in test_integrator.py. Here the Sod scene's tube (n = 12, 5400
particles, Wendland C4) runs to t = 0.12 with dt_max = 0.04 (0.03 once rounded to the timeline), so
the dense, the thin and the shocked gas choose their own power-of-two Courant steps (three
bins); then the same IC runs with
dt_max set to the smallest step of the first run (read from its ``timesteps.txt``), so every
particle takes that step. Both are second-order KDK leapfrogs of the same equations: they must
agree to far better than the gas has moved.
"""

import subprocess
import sys

import numpy as np

from galsph.analysis.profiles import read_timesteps
from galsph.io.ic import read_ic
from galsph.simulation import Simulation

TIME_END = 0.12


def run_tube(path, output_dir, dt_max):
    sim = Simulation.from_ic(path, output_dir=output_dir, verbose=False, overrides=[
        f"TimeIntegration:time_end:{TIME_END!r}", f"TimeIntegration:dt_max:{dt_max!r}",
        f"Snapshots:delta_time:{TIME_END!r}", f"Statistics:delta_time:{TIME_END!r}"])
    sim.run()
    order = np.argsort(sim.particles.ParticleIDs)
    return sim, order, read_timesteps(output_dir)


def test_sod_block_steps_agree_with_one_global_step(tmp_path):
    path = tmp_path / "sod.hdf5"
    subprocess.run([sys.executable, "-m", "galsph", "ic", "sod", "-n", "12", "-o", str(path)],
                   check=True, capture_output=True)
    block, block_order, block_steps = run_tube(path, tmp_path / "block", 0.04)
    smallest = float(block_steps["dt"][block_steps["dt"] > 0].min())
    spread = int(block_steps["bin_max"].max() - block_steps["bin_min"].min())
    single, single_order, single_steps = run_tube(path, tmp_path / "single", smallest)
    # the block run really used several bins (two at a time: 800 shocked and dense particles
    # on the smallest, the rest on twice that); the other put every particle on one
    assert spread >= 2  # measured 2: bins of 0.03, 0.015 and 0.0075 over the run
    assert np.count_nonzero(block_steps["bin_max"] > block_steps["bin_min"]) >= 10  # 12 of 13
    assert np.all(single_steps["bin_min"] == single_steps["bin_max"])
    assert single_steps["bin_min"].min() == block_steps["bin_min"].min()
    assert single.step_count > block.step_count  # measured 16 and 13

    ic = read_ic(path).particles
    start = ic.Coordinates[np.argsort(ic.ParticleIDs)]
    x_block = block.particles.Coordinates[block_order]
    x_single = single.particles.Coordinates[single_order]
    moved = np.linalg.norm(x_single - start, axis=1)
    difference = np.linalg.norm(x_block - x_single, axis=1)
    density = np.abs(block.particles.Density[block_order]
                     / single.particles.Density[single_order] - 1.0)
    print(f"steps {block.step_count} (bins spread {spread}) vs {single.step_count} at dt "
          f"{smallest:.4g}; position difference median {np.median(difference):.2e}, max "
          f"{difference.max():.2e} (largest displacement {moved.max():.3f}); density "
          f"difference median {np.median(density):.2e}, max {density.max():.2e}; |dE/E| "
          f"{block.energy_error:.2e} and {single.energy_error:.2e}")
    assert moved.max() > 0.05  # measured 0.059: the shock and rarefaction have moved the gas
    assert np.median(difference) < 4e-5  # measured 1.4e-5
    assert difference.max() < 2e-4  # measured 6.7e-5, 1.1e-3 of the largest displacement
    assert np.median(density) < 3e-4  # measured 9.5e-5
    assert density.max() < 1e-3  # measured 3.0e-4
