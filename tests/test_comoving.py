"""Comoving integration (DESIGN §2.5): the clock's factors and the integrator's use of them.

Free particles in an Einstein-de Sitter box (no forces: gravity and hydro off) keep their
canonical momentum p = a^2 dx/dt and move by p times int dt / a^2 = (2 / H0) (a_0^-1/2 - a^-1/2),
whatever the steps; the timeline is uniform in ln a and the outputs land on the scale factors
asked for (SWIFT's ``scale_factor_first`` and ``delta_time`` ratio).
"""

import numpy as np
import pytest

from galsph.config import ParameterError
from galsph.cosmology import Cosmology
from galsph.integrate.clock import ComovingClock, NewtonianClock
from galsph.integrate.timeline import Timeline
from galsph.io.snapshot import read_snapshot
from galsph.particles import DARK_MATTER, Particles
from galsph.simulation import Simulation
from galsph.units import UnitSystem

EDS = {"h": 0.7, "Omega_cdm": 1.0, "Omega_b": 0.0, "Omega_lambda": 0.0, "a_begin": 0.01,
       "a_end": 0.5}
MPC_UNITS = {"UnitLength_in_cgs": 3.08567758149e24, "UnitMass_in_cgs": 1.98841e43,
             "UnitVelocity_in_cgs": 1e5}


def free_box(tmp_path, overrides=(), n=64, box=10.0):
    rng = np.random.default_rng(1)
    x = rng.uniform(0, box, (n, 3))
    p = rng.normal(0, 50.0, (n, 3))
    particles = Particles.from_arrays(x, p, 1.0, part_type=np.full(n, DARK_MATTER, np.int8))
    parameters = {"Cosmology": dict(EDS), "InternalUnitSystem": dict(MPC_UNITS),
                  "InitialConditions": {"periodic": 1}, "Physics": {"gravity": "off"},
                  "Snapshots": {"delta_time": 2.0}, "TimeIntegration": {"dt_max": 0.05}}
    for item in overrides:
        section, key, value = item.split(":")
        parameters.setdefault(section, {})[key] = float(value)
    from galsph.config import resolve_parameters
    resolved = resolve_parameters((parameters, "test"))
    sim = Simulation(particles, resolved, output_dir=tmp_path, box_size=np.full(3, box),
                     verbose=False)
    return sim, x.copy(), p.copy()


def test_free_particles_drift_by_the_eds_integral(tmp_path):
    sim, x0, p0 = free_box(tmp_path)
    assert isinstance(sim.clock, ComovingClock)
    assert sim.time_begin == pytest.approx(np.log(0.01)) and sim.time_end == pytest.approx(np.log(0.5))
    sim.run()
    assert sim.scale_factor == pytest.approx(0.5, rel=1e-12)
    H0 = sim.clock.cosmology.H0
    drift = 2.0 / H0 * (0.01 ** -0.5 - 0.5 ** -0.5)
    np.testing.assert_allclose(sim.particles.Velocities, p0, rtol=0, atol=0)  # no forces
    expected = (x0 + p0 * drift) % 10.0
    offset = sim.particles.Coordinates - expected
    offset -= 10.0 * np.round(offset / 10.0)
    # measured 3e-13 of the box: the tabulated drift integral and the wrap's round-off
    assert np.abs(offset).max() < 1e-10 * 10.0


def test_snapshots_land_on_the_scale_factors_asked_for(tmp_path):
    sim, _, _ = free_box(tmp_path)
    sim.run()
    times = sorted(read_snapshot(path).time for path in tmp_path.glob("snapshot_*.hdf5"))
    # a_begin = 0.01, ratio 2: 0.01, 0.02, 0.04, ..., 0.32, and a_end = 0.5 (always written)
    expected = np.append(0.01 * 2.0 ** np.arange(6), 0.5)
    np.testing.assert_allclose(times, expected, rtol=1e-12)
    stats = np.loadtxt(tmp_path / "statistics.txt")
    np.testing.assert_allclose(stats[:, 2], expected[:-1], rtol=1e-12)  # the a column
    # the time column is cosmic time t(a)
    np.testing.assert_allclose(stats[:, 1], sim.clock.cosmology.cosmic_time(expected[:-1]),
                               rtol=1e-12)


def test_comoving_needs_a_periodic_box(tmp_path):
    with pytest.raises(ParameterError, match="periodic"):
        free_box(tmp_path, overrides=["InitialConditions:periodic:0"])


def test_newtonian_clock_factors_are_tick_differences():
    line = Timeline([1.0], 0.0, 2, max_bins=4)
    f = NewtonianClock().kick_factors(line, np.array([0.5, 2.0]), np.array([1.0, 4.0]))
    np.testing.assert_array_equal(f.gravity, [0.5 / 16, 2.0 / 16])
    assert f.gravity is f.hydro is f.time


def test_comoving_clock_factors_are_the_cosmology_integrals():
    c = Cosmology(0.7, 0.25, 0.05, 0.7, a_begin=0.02, a_end=1.0,
                  units=UnitSystem.from_parameters({"InternalUnitSystem": MPC_UNITS,
                                                    "PhysicalConstants": {"G": None}}))
    line = Timeline([np.log(1.0)], np.log(0.02), 1, max_bins=10)
    clock = ComovingClock(c)
    f = clock.kick_factors(line, np.array([0.0, 512.0]), np.array([512.0, 1024.0]))
    a_mid = np.exp(0.5 * (np.log(0.02) + 0.0))
    assert f.gravity[0] == pytest.approx(float(c.gravity_kick_factor(0.02, a_mid)), rel=1e-14)
    assert f.hydro[1] == pytest.approx(float(c.hydro_kick_factor(a_mid, 1.0)), rel=1e-14)
    assert f.time[1] == pytest.approx(float(c.cosmic_time(1.0) - c.cosmic_time(a_mid)),
                                      rel=1e-12)


def test_dark_matter_plane_wave_follows_zeldovich(tmp_path):
    """The DM plane wave (SWIFT's pancake set-up, 8^3 here, mesh 16), written as a GADGET IC
    (h = 0.7, units/h, sqrt(a) velocities) and read with the cleanup flags, run with periodic
    TreePM gravity in ln a to a = a_c / 2, against the exact solution particle by particle.
    The full check (32^3) is slow and its targets are not met yet (docs/validation.md)."""
    from galsph.scenes import write_scene_ic, zeldovich

    path = tmp_path / "dm8.hdf5"
    write_scene_ic(zeldovich, zeldovich.make_ic(resolution=8, dark_matter=True,
                                                convention="gadget", a_end=0.25), path)
    sim = Simulation.from_ic(path, output_dir=tmp_path / "out", verbose=False)
    assert sim.parameters["Gravity"]["mesh_side_length"] == 16  # the scene's 2 n
    assert [stage.name for stage in sim.stages] == ["gravity"]  # no SPH in a DM-only box
    assert not hasattr(sim.particles, "Density")  # and no gas fields
    sim.run()
    result = zeldovich.compare(tmp_path / "out")
    print({k: v for k, v in result.items() if not isinstance(v, str)}, sim.energy_error)
    assert result["snapshot_scale_factor"] == pytest.approx(0.25)
    # measured 2.5e-3 of L and 5.8e-2 of the velocity amplitude (the force error of TreePM on
    # the small perturbation of a near-lattice, mesh 16: 2-4 % of the wave's force)
    assert result["position_rms_error"] < 7.5e-3
    assert result["velocity_rms_error"] < 0.17
    # the scene's relative opening criterion keeps the planes' symmetry: measured 1e-15
    # (3.1e-4 with the geometric theta 0.6)
    assert result["transverse_velocity_rms"] < 1e-10
    # Layzer-Irvine: a (K + W) + int K da constant to 1.6e-3 of the change of a W (the issue's
    # check: 2 %; 3.0e-3 with the geometric criterion)
    assert sim.energy_error < 5e-3
    momentum = (sim.particles.Masses[:, None] * sim.particles.Velocities).sum(axis=0)
    scale = (sim.particles.Masses[:, None] * np.abs(sim.particles.Velocities)).sum()
    # the mesh conserves momentum to round-off, the tree walk (not pairwise) to its force
    # error: measured 1.3e-4 of sum m |p| after the run's 1298 steps (1e-16 in the IC)
    assert np.all(np.abs(momentum) < 4e-4 * scale)


@pytest.mark.slow
def test_dark_matter_plane_wave_full_size(tmp_path):
    """The issue's check at full size: 32^3 (the scene's mesh 64), to a = a_c / 2 (~2.5 min on
    2 cores). Targets: positions rms <= 1e-3 L (measured 3.2e-4), v_x rms <= 1e-2 of its
    amplitude (measured 5.3e-3; SWIFT, mesh 32: 1.3e-3 and 1.6e-2 in 320 s), Layzer-Irvine
    <= 2 % (measured 5.5e-4)."""
    from galsph.scenes import write_scene_ic, zeldovich

    path = tmp_path / "dm32.hdf5"
    write_scene_ic(zeldovich, zeldovich.make_ic(resolution=32, dark_matter=True,
                                                convention="gadget", a_end=0.25), path)
    sim = Simulation.from_ic(path, output_dir=tmp_path / "out", verbose=False)
    sim.run()
    result = zeldovich.compare(tmp_path / "out")
    print({k: v for k, v in result.items() if not isinstance(v, str)}, sim.energy_error)
    assert result["position_rms_error"] < 9.5e-4  # measured 3.2e-4
    assert result["velocity_rms_error"] < 1e-2  # measured 5.3e-3
    assert sim.energy_error < 1.6e-3  # measured 5.5e-4


@pytest.mark.parametrize("convention,flag", [("swift", 0), ("gadget", 1)])
def test_a_comoving_snapshot_reads_back_as_the_state_it_was_written_from(tmp_path, convention,
                                                                        flag):
    """A run's snapshot (GADGET-4 conventions: units/h, sqrt(a) dx/dt) states its own cleanup
    flags in /Parameters, so a run started from it gets the internal state back (h-free
    comoving x, p = a^2 dx/dt), and `galsph info` says which convention it assumes."""
    from galsph.io.info import describe_file
    from galsph.io.ic import prepare_comoving_ic, resolve_run_parameters
    from galsph.scenes import write_scene_ic, zeldovich

    path = tmp_path / "dm8.hdf5"
    write_scene_ic(zeldovich, zeldovich.make_ic(resolution=8, dark_matter=True, a_end=0.05,
                                                convention=convention), path)
    assert f"cleanup_h_factors {flag}" in describe_file(path)  # swift: h = 1; gadget: 0.7
    sim = Simulation.from_ic(path, output_dir=tmp_path / "out", verbose=False)
    sim.run()
    last = sorted((tmp_path / "out").glob("snapshot_*.hdf5"))[-1]
    assert "cleanup_h_factors 1" in describe_file(last)
    ic, parameters = resolve_run_parameters(last)
    ic.convert_to(sim.units)
    parameters["Cosmology"]["a_begin"] = sim.scale_factor  # a run from it starts there
    prepare_comoving_ic(ic, parameters)
    order = np.argsort(ic.particles.ParticleIDs)
    mine = np.argsort(sim.particles.ParticleIDs)
    np.testing.assert_allclose(ic.particles.Coordinates[order], sim.particles.Coordinates[mine],
                               rtol=1e-13)
    np.testing.assert_allclose(ic.particles.Velocities[order], sim.particles.Velocities[mine],
                               rtol=1e-12)


def test_comoving_restart_is_bit_identical_and_keeps_the_energy_check(tmp_path):
    """A comoving run stopped after its first step (stop file) and resumed ends bit for bit
    where an uninterrupted run ends, with the same Layzer-Irvine error (its sums are in the
    restart file)."""
    from galsph.scenes import write_scene_ic, zeldovich

    path = tmp_path / "dm8.hdf5"
    write_scene_ic(zeldovich, zeldovich.make_ic(resolution=8, dark_matter=True, a_end=0.05,
                                                convention="gadget"), path)
    whole = Simulation.from_ic(path, output_dir=tmp_path / "whole", verbose=False).run()
    split_dir = tmp_path / "split"
    split_dir.mkdir()
    (split_dir / "stop").touch()
    first = Simulation.from_ic(path, output_dir=split_dir, verbose=False).run()
    assert first.stopped
    resumed = Simulation.from_restart(split_dir, ic=path, verbose=False).run()
    assert resumed.scale_factor == pytest.approx(0.05, rel=1e-12)
    np.testing.assert_array_equal(resumed.particles.Coordinates, whole.particles.Coordinates)
    np.testing.assert_array_equal(resumed.particles.Velocities, whole.particles.Velocities)
    assert resumed.energy_error == whole.energy_error > 0


def test_an_output_list_in_redshift_or_scale_factor_sets_the_snapshots(tmp_path):
    """SWIFT's Snapshots:output_list: snapshots land on the listed epochs (and at a_end)."""
    listed = tmp_path / "outputs.txt"
    listed.write_text("# Redshift\n99\n9\n3\n")
    sim, _, _ = free_box(tmp_path / "z", overrides=["Snapshots:output_list_on:1"])
    sim.parameters["Snapshots"]["output_list"] = str(listed)
    sim.run()
    times = sorted(read_snapshot(p).time for p in (tmp_path / "z").glob("snapshot_*.hdf5"))
    np.testing.assert_allclose(times, [0.01, 0.1, 0.25, 0.5], rtol=1e-12)
    listed.write_text("# Time\n1.0\n")
    sim, _, _ = free_box(tmp_path / "t", overrides=["Snapshots:output_list_on:1"])
    sim.parameters["Snapshots"]["output_list"] = str(listed)
    with pytest.raises(ValueError, match="Scale Factor"):
        sim.run()


def test_an_output_list_in_time_sets_the_snapshots_of_a_newtonian_run(tmp_path):
    listed = tmp_path / "outputs.txt"
    listed.write_text("# Time\n0.05\n0.2\n")
    rng = np.random.default_rng(2)
    sim = Simulation.from_arrays(rng.normal(size=(50, 3)), np.zeros((50, 3)), 0.02, 0.05,
                                 parameters={"TimeIntegration": {"time_end": 0.3},
                                             "Snapshots": {"output_list_on": 1,
                                                           "output_list": str(listed)}},
                                 output_dir=tmp_path / "out", verbose=False)
    sim.run()
    times = sorted(read_snapshot(p).time for p in (tmp_path / "out").glob("snapshot_*.hdf5"))
    np.testing.assert_allclose(times, [0.05, 0.2], rtol=1e-12)
