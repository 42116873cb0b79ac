"""The Evrard scene (DESIGN §4): its initial conditions, its parameter layer, the analysis readers
and the comparison metrics / figure on a synthetic output directory.

The comparison reads the 1D reference through :mod:`galsph.references.evrard1d`; these tests write
small fake reference files in its format into ``tmp_path`` and pass the directory explicitly, so
the expected metrics are known exactly.
"""

import argparse
import runpy
from pathlib import Path

import h5py
import numpy as np
import pytest
from scipy.spatial import cKDTree

from galsph import cli
from galsph.analysis import profiles
from galsph.config import default_parameters, merge_parameters
from galsph.io.ic import read_ic
from galsph.io.snapshot import write_snapshot
from galsph.particles import GAS, Particles
from galsph.scenes import SCENES, SceneIC, evrard, scene_by_name
from galsph.statistics import STATISTICS_COLUMNS, STATISTICS_UNITS, table_header
from galsph.units import UnitSystem

ROOT = Path(__file__).resolve().parents[1]
SHIPPED_IC = ROOT / "ics" / "evrard.hdf5"
SHIPPED_COUNT = 9952  # galsph ic evrard -n 10000: whole lattice shells closest to 1e4


@pytest.fixture(scope="module")
def lattice_ic():
    return evrard.make_ic(n_particles=10_000)


def radii(particles):
    return np.sqrt(np.einsum("ij,ij->i", particles.Coordinates, particles.Coordinates))


# --- registry, interface, options ---

def test_scene_is_registered_with_the_shared_interface():
    assert SCENES["evrard"] is evrard and scene_by_name("evrard") is evrard
    assert isinstance(evrard.DESCRIPTION, str) and "\n" not in evrard.DESCRIPTION
    assert evrard.PHYSICS == {"gravity": "isolated", "hydro": "density_entropy",
                              "cosmology": "off"}
    for name in ("add_arguments", "make_ic", "make_ic_from_args", "recommended_parameters",
                 "recommended_softening", "density", "enclosed_mass", "compare"):
        assert callable(getattr(evrard, name)), name


def test_parsed_options_give_the_same_ic_as_keywords():
    parser = argparse.ArgumentParser()
    parser.add_argument("-o", "--output")
    evrard.add_arguments(parser)
    defaults = parser.parse_args([])
    assert (defaults.n_particles, defaults.placement, defaults.seed, defaults.softening) == \
        (10_000, "lattice", 0, None)
    args = parser.parse_args(["-n", "3000", "--placement", "random", "--seed", "5",
                              "-o", "x.hdf5"])
    from_args = evrard.make_ic_from_args(args)
    from_keywords = evrard.make_ic(n_particles=3000, placement="random", seed=5)
    assert isinstance(from_args, SceneIC) and from_args.box_size is None
    np.testing.assert_array_equal(from_args.particles.Coordinates,
                                  from_keywords.particles.Coordinates)
    with pytest.raises(ValueError, match="lattice, random"):
        evrard.make_ic(n_particles=100, placement="glass")


# --- the initial conditions ---

def test_lattice_count_is_close_to_the_request(lattice_ic):
    """Whole shells of the lattice: the count is within a shell of N (968 for 1e3, 9952 for
    1e4, 100024 for 1e5)."""
    # measured: 968 (-3.2 %), 9952 (-0.48 %), 100024 (+0.024 %)
    for n, tolerance in ((1000, 0.04), (10_000, 0.01), (100_000, 7e-4)):
        count = evrard.make_ic(n_particles=n).particles.n_gas if n != 10_000 \
            else lattice_ic.particles.n_gas
        assert abs(count - n) <= tolerance * n, (n, count)
    assert lattice_ic.particles.n_gas == SHIPPED_COUNT


@pytest.mark.parametrize("placement", ["lattice", "random"])
def test_gas_sphere_at_rest_with_unit_mass_and_radius(placement, lattice_ic):
    ic = lattice_ic if placement == "lattice" else evrard.make_ic(n_particles=10_000,
                                                                  placement="random")
    p = ic.particles
    # exact constructions: the rtol / atol of 1e-12..1e-14 below are round-off floors
    assert p.n_dm == 0 and p.n_gas == p.n and np.all(p.PartType == GAS)
    assert len(np.unique(p.ParticleIDs)) == p.n
    assert p.total_mass() == pytest.approx(1.0, rel=1e-12)
    np.testing.assert_allclose(p.Masses, 1.0 / p.n, rtol=1e-14)
    assert np.all(radii(p) <= 1.0)
    np.testing.assert_allclose(np.average(p.Coordinates, axis=0, weights=p.Masses), 0.0,
                               atol=1e-12)
    assert np.all(p.Velocities == 0.0)
    assert evrard.INTERNAL_ENERGY == 0.05 and np.all(p.InternalEnergy == 0.05)
    assert np.all(p.SmoothingLength > 0)
    assert np.all(p.Softening == ic.parameters["Gravity"]["softening_gas"])


def test_mass_profile_follows_r_squared(lattice_ic):
    """M(<r) = r^2 (rho ~ 1/r) within 3 per cent from r = 0.3 out, and in wide shells within 5.

    A lattice sphere's count inside a radius steps by whole shells (24-48 points at a time), so
    at small r the cumulative mass is a staircase around r^2 (8 per cent at r = 0.2, N = 1e4);
    that is counting, not density noise (see the SPH-density test below).
    """
    p = lattice_ic.particles
    r = radii(p)
    for radius in (0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0):
        # measured 2.1 % at worst
        assert p.Masses[r < radius].sum() == pytest.approx(radius ** 2, rel=0.03), radius
    edges = np.array([0.2, 0.4, 0.6, 0.8, 1.0])
    shell_mass = np.histogram(r, edges, weights=p.Masses)[0]
    np.testing.assert_allclose(shell_mass, np.diff(edges ** 2), rtol=0.05)  # measured 4.9 %


def test_smoothing_length_guess_holds_the_run_neighbour_number_of_the_analytic_density(lattice_ic):
    p = lattice_ic.particles
    r = radii(p)
    kernel_mass = 4.0 * np.pi / 3.0 * p.SmoothingLength ** 3 * evrard.density(r)
    np.testing.assert_allclose(kernel_mass / p.Masses, 32.0, rtol=1e-12)
    assert evrard.recommended_parameters()["SPH"]["neighbours"] == 32


def cubic_spline_density(positions, masses, h):
    """rho_i = sum_j m_j W(r_ij, h_i), GADGET cubic spline of support h (DESIGN §2.3)."""
    distance, index = cKDTree(positions).query(positions, k=128)
    assert np.all(distance[:, -1] > h), "k too small for the kernel support"
    q = distance / h[:, None]
    w = np.where(q <= 0.5, 1.0 - 6.0 * q ** 2 + 6.0 * q ** 3,
                 np.where(q <= 1.0, 2.0 * (1.0 - q) ** 3, 0.0)) * 8.0 / (np.pi * h[:, None] ** 3)
    return np.sum(masses[index] * w, axis=1)


def test_lattice_placement_has_far_less_density_noise_than_random(lattice_ic):
    """SPH density at the guessed h over the analytic rho, 0.2 < r < 0.7, N = 1e4.

    Measured (32 neighbours): lattice scatter 0.0036 dex (bias +0.0020), random 0.12 dex
    (Poisson noise of ~32 neighbours plus clumping), 34 times the lattice's.
    """
    scatter = {}
    for placement in ("lattice", "random"):
        p = lattice_ic.particles if placement == "lattice" else \
            evrard.make_ic(n_particles=10_000, placement="random").particles
        r = radii(p)
        rho = cubic_spline_density(p.Coordinates, p.Masses, p.SmoothingLength)
        middle = (r > 0.2) & (r < 0.7)
        log_ratio = np.log10(rho[middle] / evrard.density(r[middle]))
        scatter[placement] = log_ratio.std()
        if placement == "lattice":
            assert abs(log_ratio.mean()) < 0.006  # measured 0.0020
    assert scatter["lattice"] < 0.011  # measured 0.0036
    assert scatter["random"] > 10.0 * scatter["lattice"]  # measured 34 times


# --- the parameter layer ---

def test_parameter_layer_merges_and_sets_the_idealised_units(lattice_ic):
    merged = merge_parameters(default_parameters(), lattice_ic.parameters, "scene evrard")
    assert UnitSystem.from_parameters(merged) == UnitSystem(1.0, 1.0, 1.0, 1.0)
    assert merged["PhysicalConstants"]["G"] == 1.0
    assert all(merged["InternalUnitSystem"][key] == 1.0 for key in
               ("UnitLength_in_cgs", "UnitMass_in_cgs", "UnitVelocity_in_cgs"))
    t = merged["TimeIntegration"]
    assert (t["time_begin"], t["time_end"]) == (0.0, 3.0) and 0 < t["dt_max"] <= 0.01
    snapshots = merged["Snapshots"]
    assert snapshots["time_first"] == 0.0 and snapshots["delta_time"] == 0.1
    assert np.isclose(8 * snapshots["delta_time"], 0.8)  # t = 0.8 is a snapshot
    assert merged["Statistics"]["delta_time"] == 0.01
    assert merged["SPH"]["kernel"] == "cubic_spline"
    # chosen from the accuracy sweep (README "Accuracy against run time")
    assert merged["SPH"]["neighbours"] == 32
    assert merged["SPH"]["viscosity_switch"] == "cullen_dehnen"
    assert merged["SPH"]["gamma"] == pytest.approx(5.0 / 3.0)
    eps = merged["Gravity"]["softening_gas"]
    assert eps == pytest.approx(0.01 * (1e4 / lattice_ic.particles.n) ** (1 / 3))
    assert 2.8 * eps < lattice_ic.particles.SmoothingLength.min()


def test_cli_writes_an_ic_that_reads_back(tmp_path):
    path = tmp_path / "evrard.hdf5"
    assert cli.main(["ic", "evrard", "-n", "2000", "-o", str(path)]) == 0
    ic = read_ic(path)
    made = evrard.make_ic(n_particles=2000)
    assert ic.particles.n_gas == made.particles.n_gas and ic.particles.n_dm == 0
    np.testing.assert_array_equal(ic.particles.Coordinates, made.particles.Coordinates)
    np.testing.assert_array_equal(ic.particles.SmoothingLength, made.particles.SmoothingLength)
    assert ic.physics == evrard.PHYSICS
    assert ic.parameters["Gravity"]["softening_gas"] == made.parameters["Gravity"]["softening_gas"]
    assert ic.parameters["PhysicalConstants"]["G"] == 1.0


def test_shipped_ic_is_the_scene_default():
    assert SHIPPED_IC.stat().st_size < 4e6
    ic = read_ic(SHIPPED_IC)
    assert ic.particles.n_gas == SHIPPED_COUNT and ic.particles.n_dm == 0
    made = evrard.make_ic()
    np.testing.assert_array_equal(ic.particles.Coordinates, made.particles.Coordinates)
    assert ic.parameters["TimeIntegration"]["time_end"] == 3.0
    assert ic.parameters == made.parameters  # regenerated whenever the recommendation moves
    assert ic.physics == evrard.PHYSICS


# --- analysis readers ---

def test_radial_profile_means_medians_and_shell_density():
    positions = np.array([[0.5, 0, 0], [0, 1.5, 0], [0, 0, -1.2], [2.5, 0, 0]])
    values = np.array([1.0, 2.0, 4.0, 9.0])
    masses = np.array([1.0, 1.0, 3.0, 1.0])
    result = profiles.radial_profile(positions, values, masses, np.zeros(3), [0.0, 1.0, 2.0])
    np.testing.assert_array_equal(result["count"], [1, 2])  # r = 2.5 is outside
    np.testing.assert_allclose(result["mean"], [1.0, (2.0 + 12.0) / 4.0])
    np.testing.assert_allclose(result["median"], [1.0, 3.0])
    np.testing.assert_allclose(result["shell_density"],
                               [1.0 / (4 / 3 * np.pi), 4.0 / (4 / 3 * np.pi * 7.0)])
    number = profiles.radial_profile(positions, values, masses, np.zeros(3), [0.0, 1.0, 2.0],
                                     weights="number")
    np.testing.assert_allclose(number["mean"], [1.0, 3.0])
    empty = profiles.radial_profile(positions, values, masses, np.zeros(3), [3.0, 4.0])
    assert empty["count"][0] == 0 and np.isnan(empty["mean"][0])
    np.testing.assert_allclose(empty["r_centre"], [np.sqrt(12.0)])
    with pytest.raises(ValueError, match="mass, number"):
        profiles.radial_profile(positions, values, masses, np.zeros(3), [0, 1], weights="volume")


def test_radial_velocity_in_the_centre_of_mass_frame():
    positions = np.array([[1.0, 0, 0], [-1.0, 0, 0], [0, 0, 0]])
    velocities = np.array([[2.0, 1, 0], [0.0, 1, 0], [5.0, 1, 0]])
    np.testing.assert_allclose(profiles.radial_velocity(positions, velocities, np.zeros(3)),
                               [2.0, 0.0, 0.0])
    shifted = profiles.radial_velocity(positions, velocities, np.zeros(3), np.ones(3))
    np.testing.assert_allclose(shifted, [2.0 - 7 / 3, -(0.0 - 7 / 3), 0.0])


# --- the comparison on a synthetic OUTDIR ---

def reference_density(r):
    return 0.2 * np.asarray(r) ** -2.0


def write_fake_reference(directory):
    """Reference files in the format of galsph.references.evrard1d."""
    directory.mkdir(parents=True, exist_ok=True)
    t = np.linspace(0.0, 3.0, 301)
    e_kin = 0.4 * np.exp(-((t - 0.91) / 0.25) ** 2)
    e_thermal = 0.05 + 0.5 * np.exp(-((t - 1.17) / 0.4) ** 2)
    e_potential = -2.0 / 3.0 - e_kin - (e_thermal - 0.05)
    e_total = e_kin + e_thermal + e_potential
    np.savetxt(directory / "evrard1d_energy.txt",
               np.column_stack((t, e_kin, e_thermal, e_potential, e_total)),
               header="Evrard collapse, 1D reference (fake, for tests)\n"
                      "columns: time E_kin E_thermal E_potential E_total")
    r = np.geomspace(0.005, 1.2, 300)
    rho = reference_density(r)
    pressure = 0.1 * rho
    np.savetxt(directory / "evrard1d_profiles_t0.80.txt",
               np.column_stack((r, rho, -r, pressure, pressure / rho ** (5 / 3),
                                np.minimum(r, 1.0) ** 2)),
               header="Evrard collapse, 1D reference profiles at t = 0.80 (fake)\n"
                      "columns: r rho v_r P A mass")


def fake_snapshot(path, time, density_factor):
    """Gas in +-x pairs (centre of mass at 0), log-uniform radii, Density = factor rho_ref(r)."""
    n_half = 4000
    r = np.geomspace(0.03, 1.0, n_half)
    rng = np.random.default_rng(3)
    cos_theta = rng.uniform(-1, 1, n_half)
    phi = rng.uniform(0, 2 * np.pi, n_half)
    sin_theta = np.sqrt(1 - cos_theta ** 2)
    half = r[:, None] * np.column_stack((sin_theta * np.cos(phi), sin_theta * np.sin(phi),
                                         cos_theta))
    positions = np.concatenate((half, -half))
    radius = np.concatenate((r, r))
    n = len(positions)
    rho = density_factor * reference_density(radius)
    particles = Particles.from_arrays(positions, -positions, 1.0 / n,
                                      part_type=np.full(n, GAS, np.int8),
                                      InternalEnergy=0.05, Density=rho,
                                      SmoothingLength=0.05)
    params = merge_parameters(default_parameters(), evrard.recommended_parameters(), "test")
    write_snapshot(path, particles, time=time, units=evrard.DIMENSIONLESS_UNITS,
                   parameters=params, physics=evrard.PHYSICS)


def write_fake_statistics(outdir, energy_error=0.02):
    t = np.round(np.arange(0.0, 1.5 + 1e-9, 0.01), 10)
    e_kin = 0.5 * np.exp(-((t - 0.853) / 0.3) ** 2)
    e_thermal = 0.05 + 0.3 * np.exp(-((t - 1.1) / 0.3) ** 2)
    e0 = -2.0 / 3.0 + 0.05
    e_total = e0 * (1.0 + energy_error * np.sin(t))
    e_potential = e_total - e_kin - e_thermal
    columns = {name: np.zeros_like(t) for name in STATISTICS_COLUMNS}
    columns.update(step=np.arange(len(t)), time=t, a=np.ones_like(t), E_kin=e_kin,
                   E_thermal=e_thermal, E_potential=e_potential, E_total=e_total,
                   mass_gas=np.ones_like(t), wallclock_s=t * 10)
    with open(outdir / "statistics.txt", "w") as handle:
        handle.write(table_header(STATISTICS_COLUMNS, STATISTICS_UNITS, "galsph statistics"))
        np.savetxt(handle, np.column_stack([columns[name] for name in STATISTICS_COLUMNS]))
    return energy_error * np.sin(t).max()


@pytest.fixture
def fake_run(tmp_path):
    """An OUTDIR (statistics + snapshots at t = 0, 0.7, 0.8) and a reference directory."""
    reference_dir = tmp_path / "reference"
    write_fake_reference(reference_dir)

    def make(name, density_factor):
        outdir = tmp_path / name
        outdir.mkdir()
        error = write_fake_statistics(outdir)
        fake_snapshot(outdir / "snapshot_0000.hdf5", 0.0, 5.0)
        fake_snapshot(outdir / "snapshot_0007.hdf5", 0.7, 3.0)
        fake_snapshot(outdir / "snapshot_0008.hdf5", 0.8, density_factor)
        return outdir, error

    return make, reference_dir


def test_statistics_and_snapshot_readers(fake_run):
    make, _ = fake_run
    outdir, _ = make("run", 1.0)
    stats = profiles.read_statistics(outdir)
    assert tuple(stats) == STATISTICS_COLUMNS
    assert len(stats["time"]) == 151 and stats["time"][80] == pytest.approx(0.8)
    assert profiles.read_statistics(outdir / "statistics.txt").keys() == stats.keys()
    assert [t for t, _ in profiles.snapshot_times(outdir)] == [0.0, 0.7, 0.8]
    path, t = profiles.snapshot_closest_to(outdir, 0.78)
    assert path.name == "snapshot_0008.hdf5" and t == 0.8
    gas = profiles.read_gas(path)
    assert gas["time"] == 0.8 and gas["gamma"] == pytest.approx(5.0 / 3.0)
    assert gas["Coordinates"].shape == (8000, 3) and "Density" in gas
    with pytest.raises(FileNotFoundError):
        profiles.snapshot_closest_to(outdir / "nothing", 0.8)


def test_metrics_of_an_exact_run_and_of_one_off_by_a_known_factor(fake_run):
    make, reference_dir = fake_run
    exact, energy_error = make("exact", 1.0)
    result = evrard.compare(exact, reference_dir)
    assert result["snapshot_time"] == 0.8 and result["reference_time"] == 0.8
    # the statistics are read back exactly (measured 5.6e-15: round-off)
    assert result["energy_error_max"] == pytest.approx(energy_error, rel=1e-12)
    assert result["density_log_error"] < 7e-4  # measured 2.3e-4 (the binning of the profile)
    assert result["density_bins_used"] == result["density_bins"] == 50
    # the fake curves are sampled every 0.01; the maxima come back to (measured) 1.1e-6 in time
    # and 1.5e-7 in value where the peak lies between samples, exactly where it lies on one
    assert result["run_E_kin_max_time"] == pytest.approx(0.853, abs=3e-6)
    assert result["run_E_kin_max"] == pytest.approx(0.5, rel=5e-7)
    assert result["run_E_thermal_max_time"] == pytest.approx(1.1, abs=1e-12)
    assert result["reference_E_kin_max_time"] == pytest.approx(0.91, abs=1e-12)
    assert result["reference_E_kin_max"] == pytest.approx(0.4, rel=1e-12)
    assert result["reference_E_thermal_max_time"] == pytest.approx(1.17, abs=1e-12)
    assert result["reference_E_thermal_max"] == pytest.approx(0.55, rel=1e-12)

    off, _ = make("off", 10.0 ** 0.1)
    assert evrard.compare(off, reference_dir)["density_log_error"] == \
        pytest.approx(0.1, abs=7e-4)  # measured +2.2e-4


def test_comparison_refuses_a_run_without_a_snapshot_at_0_8(fake_run, tmp_path):
    make, reference_dir = fake_run
    outdir, _ = make("early", 1.0)
    (outdir / "snapshot_0008.hdf5").unlink()
    with pytest.raises(ValueError, match="no snapshot at t = 0.8"):
        evrard.compare(outdir, reference_dir)


def test_compare_script_writes_a_png_and_prints_the_metrics(fake_run, tmp_path, capsys):
    make, reference_dir = fake_run
    outdir, _ = make("script", 10.0 ** 0.1)
    figure = tmp_path / "figure.png"
    script = runpy.run_path(str(ROOT / "scripts" / "evrard_compare.py"), run_name="evrard_test")
    assert script["main"]([str(outdir), "--reference", str(reference_dir), "-o",
                           str(figure)]) == 0
    assert figure.stat().st_size > 10_000
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    printed = capsys.readouterr().out
    assert "max |dE/E0|" in printed and "E_kin maximum" in printed
    assert "mean |log10(rho/rho_ref)|" in printed and "0.100" in printed
    with h5py.File(outdir / "snapshot_0008.hdf5", "r") as handle:  # the script only reads
        assert handle["Header"].attrs["Time"] == 0.8
