"""The SPH defects of the review, each a test that failed before its fix: the grad-h factor is
guarded (a particle alone in its kernel, or held at SPH:h_min / h_max, gets f = 1, not inf),
h_min and h_max are run parameters, the Courant step is GADGET-2's and SWIFT's 2 C H / v_sig,
and the start-up does one density pass, so the initial energy and the first snapshot use the
same u."""

import numpy as np
import pytest

import galsph.sph.stage
from galsph.config import PARAMETERS
from galsph.io.ic import read_ic
from galsph.scenes import evrard
from galsph.simulation import Simulation
from galsph.sph.density import compute_density
from galsph.tree import build_tree


@pytest.fixture(scope="module")
def gas():
    return evrard.make_ic(n_particles=2000).particles


def test_a_particle_alone_in_its_kernel_gets_f_one_not_inf(gas):
    x = np.vstack([gas.Coordinates, [[50.0, 0.0, 0.0]]])  # far from every other particle
    m = np.append(gas.Masses, gas.Masses[0])
    n = len(m)
    tree = build_tree(x, m, np.full(n, 0.01))
    result = compute_density(tree, x, np.zeros_like(x), m, np.full(n, 0.1), np.arange(n), n,
                             0, 32, h_max=1.0)
    assert result.n_neighbours[-1] == 1 and result.converged[-1]
    assert result.smoothing_length[-1] == 1.0 and result.grad_h[-1] == 1.0
    assert np.all(np.isfinite(result.grad_h))


def test_h_max_holds_particles_at_the_bound_with_no_grad_h_term(gas):
    n = gas.n_gas
    tree = build_tree(gas.Coordinates, gas.Masses, np.full(n, 0.01))
    args = (tree, gas.Coordinates, gas.Velocities, gas.Masses, np.full(n, 0.1), np.arange(n),
            n, 0, 32)
    free = compute_density(*args)
    held = compute_density(*args, h_max=0.15)
    at_bound = free.smoothing_length > 0.15
    assert at_bound.sum() > 100 and held.converged.all()
    assert np.all(held.smoothing_length[at_bound] == 0.15)
    assert np.all(held.grad_h[at_bound] == 1.0)
    # below the bound nothing changes
    assert np.array_equal(held.density[~at_bound], free.density[~at_bound])


def test_h_min_and_h_max_are_run_parameters(evrard_ic):
    path, made = evrard_ic
    sim = Simulation.from_ic(path, verbose=False,
                             overrides=["SPH:h_max:0.2", "SPH:h_min:0.01"])
    sim.start()
    h = sim.particles.SmoothingLength
    assert h.max() == 0.2 and h.min() >= 0.01
    assert np.all(sim.particles.GradH[h == 0.2] == 1.0)
    with pytest.raises(ValueError, match="SPH:h_min"):
        Simulation.from_ic(path, verbose=False, overrides=["SPH:h_max:0.1", "SPH:h_min:0.2"])


def test_courant_step_is_two_c_support_over_signal_velocity():
    stage = galsph.sph.stage.HydroStage({**{s: {k: v[0] for k, v in keys.items()}
                                            for s, keys in PARAMETERS.items()}})
    assert stage.cfl == 0.075  # the default: 2 C = 0.15, the steps the accuracy sweeps chose

    class Gas:
        n_gas = 3
        SmoothingLength = np.array([0.1, 0.2, 0.3])
        SignalVelocity = np.array([1.0, 2.0, 0.0])

    dt = stage.timestep(Gas, np.arange(3))
    np.testing.assert_array_equal(dt, [2 * 0.075 * 0.1, 2 * 0.075 * 0.2 / 2.0, np.inf])


def test_start_up_does_one_density_pass_and_the_first_snapshot_has_the_initial_u(
        tmp_path, evrard_ic, monkeypatch):
    path, made = evrard_ic
    passes = []
    original = galsph.sph.stage.HydroStage.compute_density

    def counted(self, particles, tree, active_gas, timers):
        passes.append(len(active_gas))
        return original(self, particles, tree, active_gas, timers)

    monkeypatch.setattr(galsph.sph.stage.HydroStage, "compute_density", counted)
    out = tmp_path / "out"
    sim = Simulation.from_ic(path, output_dir=out, verbose=False,
                             overrides=["TimeIntegration:time_end:0.01"])
    sim.start()
    assert passes == [made.particles.n_gas]  # one pass over all the gas (968 particles)
    first = read_ic(out / "snapshot_0000.hdf5").particles
    # the IC's u comes back through A = (gamma - 1) u / rho^(gamma - 1) to round-off
    np.testing.assert_allclose(first.InternalEnergy, made.particles.InternalEnergy, rtol=1e-13)
    stats = np.loadtxt(out / "statistics.txt", ndmin=2)
    e_thermal = float(np.sum(first.Masses * first.InternalEnergy))
    assert stats[0, 4] == pytest.approx(e_thermal, rel=1e-12)
    assert sim.energy_error == 0.0
