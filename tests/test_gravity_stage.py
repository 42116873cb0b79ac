"""The gravity stage's defects of the review, each a test that failed before its fix: the
relative opening criterion reads the gravitational acceleration of the last step (GADGET's
OldAcc), not gravity + SPH; zero softening gives finite Newtonian forces."""

import numpy as np
import pytest

import galsph.gravity as gravity
from galsph.gravity.direct import direct_gravity
from galsph.simulation import Simulation


def test_relative_opening_ignores_the_hydro_acceleration(evrard_ic):
    """Shocked gas (a large SPH acceleration) must not loosen its own gravity: with the
    relative criterion the gravitational forces depend on the last *gravitational*
    acceleration only. Before the fix |a_old| was the total, and the forces changed."""
    path, made = evrard_ic
    sim = Simulation.from_ic(path, verbose=False,
                             overrides=["Gravity:opening:relative", "Gravity:alpha:0.02"])
    sim.start()
    p = sim.particles
    everyone = np.arange(p.n)
    saved = {name: getattr(p, name).copy() for name in p.field_names}

    def gravity_after(total_scale):
        for name, values in saved.items():
            getattr(p, name)[:] = values
        p.Acceleration[:] *= total_scale  # as if the SPH force had grown by this much
        sim.compute_forces(everyone)
        return p.GravityAcceleration.copy()

    calm = gravity_after(1.0)
    shocked = gravity_after(1e4)
    assert np.array_equal(calm, shocked)
    # and the criterion does act: a tolerance 100x looser gives different forces
    sim.stage("gravity").alpha = 2.0
    loose = gravity_after(1.0)
    assert not np.array_equal(calm, loose)


@pytest.mark.parametrize("opening", ["geometric", "relative"])
def test_zero_softening_gives_finite_newtonian_forces(opening):
    rng = np.random.default_rng(1)
    x = rng.normal(size=(2000, 3))
    m = np.full(2000, 1 / 2000)
    acc = gravity.accelerations(x, m, 0.0, opening=opening)
    pot = gravity.potentials(x, m, 0.0, opening=opening)
    assert np.all(np.isfinite(acc)) and np.all(np.isfinite(pot))
    reference_acc, reference_pot = direct_gravity(x, m, np.zeros(2000), 1.0)
    error = np.linalg.norm(acc - reference_acc, axis=1) / np.linalg.norm(reference_acc, axis=1)
    # measured medians 2.7e-4 (geometric, theta 0.6) and 1.4e-4 (relative)
    assert np.median(error) < 8e-4
    assert np.median(np.abs(pot / reference_pot - 1)) < 7e-5  # measured 2.3e-5, 1.5e-5


def test_zero_softening_two_particles_is_exactly_newtonian():
    x = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
    acc = gravity.accelerations(x, [1.0, 3.0], 0.0)
    pot = gravity.potentials(x, [1.0, 3.0], 0.0)
    np.testing.assert_allclose(acc[:, 0], [3.0 / 4.0, -1.0 / 4.0], rtol=1e-14)
    np.testing.assert_allclose(pot, [-1.5, -0.5], rtol=1e-14)
