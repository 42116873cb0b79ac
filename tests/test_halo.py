"""The halo scene (dark matter + gas): profile, distribution function, hydrostatic gas,
virial balance, spin; a few steps through the command line."""

import subprocess
import sys

import numpy as np
import pytest

from galsph.gravity import potentials
from galsph.scenes import halo, hernquist, scene_by_name
from galsph.simulation import Simulation
from galsph.units import GYR_IN_S, UnitSystem, gas_temperature

UNITS = UnitSystem()
M200 = 1e12 * 1.98841e33 / UNITS.mass_cgs


def profile(kind="nfw"):
    r200 = halo.r200_of(M200, UNITS.G, UNITS)
    return halo.HaloProfile(kind, M200, r200, 10.0, UNITS.G)


def test_r200_and_the_nfw_profile():
    p = profile()
    # r_200 of 1e12 Msun for H0 = 67.7: 211 kpc; V_200 143 km/s (measured +1.2e-4 of the
    # printed 210.9, itself rounded to 2.4e-4)
    assert p.r200 == pytest.approx(210.9, rel=3.5e-4)
    # normalised there by construction (measured 0): a round-off floor
    assert p.enclosed_mass(p.r200) == pytest.approx(M200, rel=1e-12)
    c = 10.0
    x = np.array([0.1, 0.5, 1.0]) * c
    nfw_mass = (np.log1p(x) - x / (1 + x)) / (np.log1p(c) - c / (1 + c)) * M200
    assert p.enclosed_mass(x * p.r_s) == pytest.approx(nfw_mass, rel=3e-6)  # measured 9.8e-7
    # the truncation is smooth: density and slope continuous at r_200
    r = p.r200 * np.array([0.999, 1.001])
    slope = -(1 + 3 * c) / (1 + c)  # NFW's logarithmic slope at r_200, kept beyond it
    # measured 1.6e-5 (the slope's change across +-0.1 % of r_200)
    assert p.density(r[1]) / p.density(r[0]) == pytest.approx((r[1] / r[0]) ** slope,
                                                               rel=5e-5)
    # measured +2.9e-4 of the printed 1.209 (itself rounded to 5e-4)
    assert p.m_total / M200 == pytest.approx(1.209, abs=9e-4)


def test_eddington_inversion_matches_hernquist_analytic_df():
    p = profile("hernquist")
    epsilon, f = halo.eddington_distribution(p)
    mass = p.m200 * (p.r200 + p.a) ** 2 / p.r200 ** 2       # untruncated Hernquist M
    shift = UNITS.G * mass / (p.r_out + p.a)                 # our Psi is 0 at r_out
    # the truncation at 2 r_200 changes f of the least bound orbits (eps < 0.2 Psi(0): 4 % at
    # 0.1); the last table point (eps = 0.9999 Psi(0), the innermost grid cell) is 3 % off
    deep = (epsilon > 0.2 * epsilon.max()) & (epsilon < 0.999 * epsilon.max())
    analytic = hernquist.distribution_function(-(epsilon[deep] + shift), mass, p.a, UNITS.G)
    np.testing.assert_allclose(f[deep], analytic, rtol=3e-3)  # measured 2.4e-3


def test_hydrostatic_equilibrium_of_the_gas():
    p = profile()
    r = np.geomspace(0.05, 1.5, 400) * p.r200
    u = halo.hydrostatic_internal_energy(p, r, halo.GAMMA)
    pressure = (halo.GAMMA - 1.0) * p.density(r) * u
    gradient = np.gradient(pressure, r)[1:-1]  # centred differences only
    inner = slice(1, -1)
    # measured 1.2e-3 (the centred differences of a 400-point log grid)
    np.testing.assert_allclose(
        gradient, -(p.density(r) * UNITS.G * p.enclosed_mass(r) / r ** 2)[inner], rtol=3.5e-3)


@pytest.fixture(scope="module")
def hse_ic():
    return halo.make_ic(n_dm=6000, n_gas=6000, seed=3)


def test_masses_profile_and_virial_balance(hse_ic):
    p = hse_ic.particles
    gas, dm = slice(0, p.n_gas), slice(p.n_gas, p.n)
    f = halo.DEFAULT_GAS_FRACTION
    assert p.Masses[gas].sum() / p.Masses.sum() == pytest.approx(f, rel=1e-12)
    assert p.Masses[dm][0] / p.Masses[gas][0] == pytest.approx(
        (1 - f) / f * p.n_gas / p.n_dm, rel=1e-12)
    model = profile()
    r = np.linalg.norm(p.Coordinates, axis=1)
    for radius in (0.1, 0.5, 1.0):
        expected = model.enclosed_mass(radius * model.r200)
        # the gas is a stretched lattice (no Poisson noise): measured +0.7, -0.4, -1.0 %
        gas_inside = p.Masses[gas][r[gas] < radius * model.r200].sum()
        assert gas_inside == pytest.approx(f * expected, rel=0.02)
        # the dark matter is random: its count within 4 sigma of the expected one (a Poisson
        # bound, not 3x a measurement: measured +2.4, -0.2, -0.1 sigma for seed 3)
        count = np.count_nonzero(r[dm] < radius * model.r200)
        mean = (1 - f) * expected / p.Masses[dm][0]
        assert abs(count - mean) < 4 * np.sqrt(mean)
    # virial theorem with gas: 2 K + 2 U_thermal + W = 0 (gamma = 5/3), to the truncation's
    # few per cent
    v = p.Velocities
    kinetic = 0.5 * np.sum(p.Masses * np.einsum("ij,ij->i", v, v))
    thermal = np.sum(p.Masses[gas] * p.InternalEnergy)
    phi = potentials(p.Coordinates, p.Masses, p.Softening, G=UNITS.G)
    binding = 0.5 * np.sum(p.Masses * phi)
    ratio = (2 * kinetic + 2 * thermal) / abs(binding)
    print("virial ratio", ratio, "K", kinetic, "U", thermal, "W", binding)
    assert ratio == pytest.approx(1.0, abs=0.04)  # measured -0.014


def test_cold_gas_with_spin():
    spin = 0.035
    ic = halo.make_ic(n_dm=2000, n_gas=2000, gas="cold", spin=spin, seed=1)
    hse = halo.make_ic(n_dm=2000, n_gas=2000, seed=1)
    p = ic.particles
    gas = slice(0, p.n_gas)
    # the same expression (measured 0): a round-off floor
    np.testing.assert_allclose(p.InternalEnergy, halo.COLD_FRACTION * hse.particles.InternalEnergy,
                               rtol=1e-12)
    x, v = p.Coordinates[gas], p.Velocities[gas]
    j = np.cross(x, v).mean(axis=0)                 # specific angular momentum of the gas
    model = profile()
    v200 = np.sqrt(UNITS.G * M200 / model.r200)
    assert j[2] / (np.sqrt(2) * model.r200 * v200) == pytest.approx(spin, rel=8e-3)  # +2.7e-3
    # about z only; the move to the whole system's centre of mass and rest frame (the random
    # dark matter's offset) tilts it by ~1e-3 (measured 1.0e-3 and 2.1e-3)
    assert abs(j[0]) < 6e-3 * abs(j[2]) and abs(j[1]) < 6e-3 * abs(j[2])


def test_bad_options_are_named():
    with pytest.raises(ValueError, match="--profile"):
        halo.make_ic(profile="king", n_dm=10, n_gas=10)
    with pytest.raises(ValueError, match="--spin"):
        halo.make_ic(spin=0.05, n_dm=10, n_gas=10)  # spin needs --gas cold
    with pytest.raises(ValueError, match="--gas-fraction"):
        halo.make_ic(gas_fraction=1.5, n_dm=10, n_gas=10)


def test_cli_ic_and_a_few_steps(tmp_path):
    path = tmp_path / "halo.hdf5"
    subprocess.run([sys.executable, "-m", "galsph", "ic", "halo", "--n-dm", "1000",
                    "--n-gas", "1000", "--gas", "cold", "--spin", "0.035", "-o", str(path)],
                   check=True, capture_output=True)
    assert scene_by_name("halo").PHYSICS["hydro"] == "density_entropy"
    sim = Simulation.from_ic(path, output_dir=tmp_path / "out", verbose=False,
                             overrides=["TimeIntegration:time_end:0.01"])
    assert [s.name for s in sim.stages] == ["gravity", "hydro"]
    sim.run()
    assert sim.energy_error < 4.5e-5  # measured 1.5e-5 over the 4 steps
    assert np.all(np.isfinite(sim.particles.Coordinates))


# --- full runs (slow) ---

def halo_run(tmp_path, overrides, **options):
    from galsph.io.snapshot import write_snapshot

    made = halo.make_ic(**options)
    path = tmp_path / "halo.hdf5"
    write_snapshot(path, made.particles, time=0.0, units=made.units, parameters=made.parameters,
                   physics=halo.PHYSICS)
    sim = Simulation.from_ic(path, output_dir=tmp_path / "out", verbose=False,
                             overrides=overrides)
    sim.run()
    return sim


def shell_density(snapshot, edges):
    """Gas mass per shell volume about the gas centre of mass (no SPH in the measure)."""
    from galsph.analysis.profiles import read_gas

    gas = read_gas(snapshot)
    centre = np.average(gas["Coordinates"], axis=0, weights=gas["Masses"])
    r = np.linalg.norm(gas["Coordinates"] - centre, axis=1)
    mass, _ = np.histogram(r, bins=edges, weights=gas["Masses"])
    return mass / (4.0 * np.pi / 3.0 * np.diff(edges ** 3))


@pytest.mark.slow
def test_hydrostatic_halo_keeps_its_gas_profile_for_a_gyr(tmp_path):
    """N_gas ~ 2e4 in an NFW halo for 1 Gyr: the gas shell density stays within 10 % between
    0.1 and 1 r_200, and energy is conserved (measured: -4.1 % ... +7.8 % in 8 shells,
    |dE/E| 5.6e-5; 14 min on 2 cores)."""
    sim = halo_run(tmp_path, [], n_dm=20000, n_gas=20000)
    model = profile()
    edges = np.geomspace(0.1, 1.0, 9) * model.r200
    snapshots = sorted((tmp_path / "out").glob("snapshot_0*.hdf5"))
    start, end = shell_density(snapshots[0], edges), shell_density(snapshots[-1], edges)
    change = end / start - 1.0
    print("shell density change 0.1-1 r200:", np.round(change, 3), "energy", sim.energy_error)
    assert np.all(np.abs(change) < 0.10)  # measured -4.1 % ... +7.8 %
    assert sim.energy_error < 1.7e-4  # measured 5.6e-5


@pytest.mark.slow
def test_cold_halo_gas_collapses_and_heats_towards_the_virial_temperature(tmp_path):
    """Cold gas (1 % of the hydrostatic u) with spin 0.035 falls in, shocks and heats: within
    2 Gyr the mass-weighted temperature inside r_200 is within a factor 2 of T_vir (it starts a
    factor ~100 below), and energy is conserved."""
    from galsph.analysis.profiles import read_gas

    gyr = GYR_IN_S / UNITS.time_cgs
    # measured with the same IC (galsph ic halo --gas cold --spin 0.035 --n-dm 3000 --n-gas
    # 3000): T_mw / T_vir 0.009 at the start, 0.76 at 0.5 Gyr, 1.01 at 1 Gyr, 1.06 at 2 Gyr;
    # |dE/E| 4.9e-4; 12 min on 2 cores
    sim = halo_run(tmp_path, [f"TimeIntegration:time_end:{2 * gyr!r}"], n_dm=3000, n_gas=3000,
                   gas="cold", spin=0.035)
    model = profile()
    t_vir = halo.virial_temperature(np.sqrt(UNITS.G * M200 / model.r200) * UNITS.velocity_cgs)
    temperatures = []
    for snapshot in sorted((tmp_path / "out").glob("snapshot_0*.hdf5")):
        gas = read_gas(snapshot)
        centre = np.average(gas["Coordinates"], axis=0, weights=gas["Masses"])
        inside = np.linalg.norm(gas["Coordinates"] - centre, axis=1) < model.r200
        u_cgs = gas["InternalEnergy"][inside] * UNITS.velocity_cgs ** 2
        t = gas_temperature(u_cgs, halo.GAMMA)
        temperatures.append(np.average(t, weights=gas["Masses"][inside]))
    print("T_mw / T_vir:", np.round(np.array(temperatures) / t_vir, 3), "energy",
          sim.energy_error)
    assert temperatures[0] < 0.027 * t_vir  # measured 0.009
    # the brief's band (T_vir is an order-of-magnitude temperature), not 3x a measurement
    assert 0.5 * t_vir < temperatures[-1] < 2.0 * t_vir  # measured 1.06
    assert sim.energy_error < 1.5e-3  # measured 4.9e-4
