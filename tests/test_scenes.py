"""The N-body scenes (plummer, hernquist): registry, CLI options, parameter layers, units, and the
sampled equilibria against their analytic profiles (DESIGN §4).

Statistical checks use fixed seeds, so they are deterministic; their tolerances are set from the
sample's own noise (Poisson / standard error), not tuned to pass.
"""

import argparse

import numpy as np
import pytest
from scipy import integrate, stats

from galsph.config import default_parameters, merge_parameters
from galsph.particles import DARK_MATTER
from galsph.scenes import (SCENES, SceneIC, blob, close_encounter, cold_collapse,
                           constant_volume, cosmo, density_spread, evrard, gresho, halo,
                           heavy_particle, hernquist, kelvin_helmholtz, noh, plummer,
                           scene_by_name, sedov, sod, square, strong_shock, zeldovich)
from galsph.units import MSUN_IN_G, UnitSystem


def direct_potential_energy(positions, masses, G):
    """W = -G sum_{i<j} m_i m_j / r_ij by direct O(N^2) summation (unsoftened), in row blocks."""
    n = len(positions)
    total = 0.0
    block = 512
    for start in range(0, n, block):
        stop = min(start + block, n)
        d = np.sqrt(((positions[start:stop, None, :] - positions[None, :, :]) ** 2).sum(-1))
        upper = np.arange(n)[None, :] > np.arange(start, stop)[:, None]
        pair = masses[start:stop, None] * masses[None, :] / np.where(upper, d, 1.0)
        total += pair[upper].sum()
    return -G * total


def virial_ratio(positions, velocities, masses, G):
    kinetic = 0.5 * np.sum(masses * np.sum(velocities ** 2, axis=1))
    return 2.0 * kinetic / -direct_potential_energy(positions, masses, G), kinetic


def assert_dispersion_matches(radii, speeds_squared, sigma2_model, n_bins=10):
    """<v^2>/3 in equal-count radial bins against the model's mass-weighted sigma^2 there.

    The model value of a bin is the mean of sigma^2(r_i) over its particles (the Monte Carlo
    mass-weighted average); the error is the standard error of <v^2>/3 in the bin.
    """
    order = np.argsort(radii)
    z = []
    for chunk in np.array_split(order, n_bins):
        measured = speeds_squared[chunk].mean() / 3.0
        expected = sigma2_model(radii[chunk]).mean()
        error = speeds_squared[chunk].std(ddof=1) / np.sqrt(chunk.size) / 3.0
        z.append((measured - expected) / error)
    z = np.array(z)
    assert np.all(np.abs(z) < 4.0), z
    assert np.sum(z ** 2) < stats.chi2.ppf(0.999, n_bins), z


# --- registry and interface ---

def test_registry_lists_both_scenes_and_rejects_unknown_names():
    assert SCENES == {"plummer": plummer, "hernquist": hernquist, "halo": halo,
                      "evrard": evrard, "sod": sod,
                      "strong_shock": strong_shock, "sedov": sedov, "noh": noh,
                      "cold_collapse": cold_collapse, "close_encounter": close_encounter,
                      "heavy_particle": heavy_particle, "density_spread": density_spread,
                      "zeldovich": zeldovich, "constant_volume": constant_volume,
                      "cosmo": cosmo, "square": square, "gresho": gresho,
                      "kelvin_helmholtz": kelvin_helmholtz, "blob": blob}
    assert scene_by_name("hernquist") is hernquist
    with pytest.raises(ValueError, match="halo, heavy_particle, hernquist, kelvin_helmholtz, "
                                         "noh, plummer"):
        scene_by_name("plumber")


@pytest.mark.parametrize("scene", [plummer, hernquist])
def test_scene_modules_share_one_interface(scene):
    assert isinstance(scene.NAME, str) and SCENES[scene.NAME] is scene
    assert isinstance(scene.DESCRIPTION, str) and "\n" not in scene.DESCRIPTION
    assert scene.PHYSICS == {"gravity": "isolated", "hydro": "off", "cosmology": "off"}
    for name in ("add_arguments", "make_ic", "make_ic_from_args", "density", "enclosed_mass",
                 "potential", "velocity_dispersion_squared", "half_mass_crossing_time",
                 "recommended_softening"):
        assert callable(getattr(scene, name)), name


@pytest.mark.parametrize("scene", [plummer, hernquist])
def test_parsed_options_give_the_same_ic_as_keywords(scene):
    parser = argparse.ArgumentParser()
    parser.add_argument("-o", "--output")  # a CLI option the scene must ignore
    scene.add_arguments(parser)
    defaults = parser.parse_args([])
    assert defaults.n_particles == 10_000 and defaults.seed == 0
    args = parser.parse_args(["-n", "300", "--seed", "7", "-o", "ic.hdf5"])
    from_args = scene.make_ic_from_args(args)
    from_keywords = scene.make_ic(n_particles=300, seed=7)
    assert isinstance(from_args, SceneIC) and from_args.box_size is None
    assert from_args.particles.n == 300
    np.testing.assert_array_equal(from_args.particles.Coordinates,
                                  from_keywords.particles.Coordinates)


def test_hernquist_options_have_milky_way_defaults():
    parser = argparse.ArgumentParser()
    hernquist.add_arguments(parser)
    args = parser.parse_args([])
    assert (args.mass, args.scale_radius, args.r_max, args.softening) == (1e12, 30.0, 20.0, None)


@pytest.mark.parametrize("scene", [plummer, hernquist])
def test_same_seed_same_particles_other_seed_other_particles(scene):
    first = scene.make_ic(n_particles=500, seed=3).particles
    again = scene.make_ic(n_particles=500, seed=3).particles
    other = scene.make_ic(n_particles=500, seed=4).particles
    for field in ("Coordinates", "Velocities", "Masses", "Softening"):
        np.testing.assert_array_equal(getattr(first, field), getattr(again, field))
    assert not np.array_equal(first.Coordinates, other.Coordinates)


@pytest.mark.parametrize("scene", [plummer, hernquist])
def test_particles_are_dark_matter_at_rest_with_the_recommended_softening(scene):
    ic = scene.make_ic(n_particles=1000, seed=1)
    p = ic.particles
    assert p.n_gas == 0 and p.n_dm == 1000 and np.all(p.PartType == DARK_MATTER)
    assert len(np.unique(p.ParticleIDs)) == 1000
    np.testing.assert_allclose(np.average(p.Coordinates, axis=0, weights=p.Masses), 0.0,
                               atol=1e-12)
    np.testing.assert_allclose(np.average(p.Velocities, axis=0, weights=p.Masses), 0.0,
                               atol=1e-9)
    assert np.all(p.Softening == ic.parameters["Gravity"]["softening_dm"])
    assert np.all(p.Softening > 0)


# --- parameter layers and units ---

@pytest.mark.parametrize("scene", [plummer, hernquist])
def test_parameter_layer_uses_known_keys_and_matches_the_units(scene):
    ic = scene.make_ic(n_particles=1000)
    merged = merge_parameters(default_parameters(), ic.parameters, f"scene {scene.NAME}")
    resolved_units = UnitSystem.from_parameters(merged)
    for field in ("length_cgs", "mass_cgs", "velocity_cgs", "G"):
        assert getattr(resolved_units, field) == pytest.approx(getattr(ic.units, field),
                                                               rel=1e-12), field
    t = merged["TimeIntegration"]
    assert t["time_end"] > t["time_begin"] == 0.0
    assert 0.0 < t["dt_max"] < merged["Statistics"]["delta_time"] \
        < merged["Snapshots"]["delta_time"] <= t["time_end"]
    assert merged["Gravity"]["softening_dm"] > 0.0


def test_plummer_run_is_ten_crossing_times_in_nbody_units():
    ic = plummer.make_ic(n_particles=10_000)
    assert ic.units == UnitSystem(1.0, 1.0, 1.0, 1.0)
    assert ic.parameters["PhysicalConstants"] == {"G": 1.0}
    assert ic.parameters["InternalUnitSystem"] == {"UnitLength_in_cgs": 1.0,
                                                   "UnitMass_in_cgs": 1.0,
                                                   "UnitVelocity_in_cgs": 1.0}
    t_cross = plummer.half_mass_crossing_time()
    r_h = plummer.half_mass_radius()
    assert t_cross == pytest.approx(r_h / np.sqrt(1.0 / r_h))
    assert t_cross == pytest.approx(0.6738, abs=1e-4)
    assert ic.parameters["TimeIntegration"]["time_end"] == pytest.approx(10 * t_cross)
    assert ic.parameters["Snapshots"]["delta_time"] == pytest.approx(t_cross)
    assert 0.01 <= ic.parameters["Gravity"]["softening_dm"] <= 0.02
    # Henon units: M = 1, W = -1/2, E = -1/4 for the untruncated sphere
    assert ic.particles.total_mass() == pytest.approx(1.0)
    assert plummer.potential_energy() == pytest.approx(-0.5)
    assert plummer.enclosed_mass(r_h) == pytest.approx(0.5)


def test_hernquist_is_in_galsph_units_with_mass_in_msun():
    ic = hernquist.make_ic(n_particles=2000, mass=1e12, scale_radius=30.0, r_max=20.0)
    assert ic.units == UnitSystem()
    assert ic.units.G == pytest.approx(43009.17, rel=1e-4)
    assert "PhysicalConstants" not in ic.parameters  # astropy's G, as the units derive it
    mass_msun = ic.particles.total_mass() * ic.units.mass_cgs / MSUN_IN_G
    assert mass_msun == pytest.approx(1e12 * (20.0 / 21.0) ** 2, rel=1e-12)
    radius_kpc = np.linalg.norm(ic.particles.Coordinates, axis=1) * ic.units.length_cgs \
        / UnitSystem().length_cgs
    assert radius_kpc.max() < 20.0 * 30.0 * 1.01  # truncated at 600 kpc (COM shift aside)
    t_cross = hernquist.half_mass_crossing_time(100.0, 30.0, ic.units.G)
    assert ic.parameters["TimeIntegration"]["time_end"] == pytest.approx(10 * t_cross)
    assert ic.parameters["Gravity"]["softening_dm"] == pytest.approx(
        hernquist.recommended_softening(2000, 30.0))


# --- analytic functions (properties) ---

@pytest.mark.parametrize("r", [0.01, 0.3, 1.0, 5.0, 19.0])
def test_hernquist_distribution_function_integrates_to_the_density(r):
    phi = hernquist.potential(r, 1.0, 1.0, 1.0)
    v_escape = np.sqrt(-2.0 * phi)
    integral = integrate.quad(lambda v: hernquist.distribution_function(
        phi + 0.5 * v * v, 1.0, 1.0, 1.0) * v * v, 0.0, v_escape, limit=200)[0]
    assert 4.0 * np.pi * integral == pytest.approx(hernquist.density(r, 1.0, 1.0), rel=1e-7)


@pytest.mark.parametrize("scene,model", [(plummer, {}), (hernquist, {"mass": 1.0, "scale": 1.0})])
@pytest.mark.parametrize("r", [0.05, 0.7, 3.0])
def test_dispersion_solves_the_isotropic_jeans_equation(scene, model, r):
    def integrand(s):
        return scene.density(s, **model) * scene.enclosed_mass(s, **model) / s ** 2

    pressure = integrate.quad(integrand, r, np.inf, limit=200)[0]
    assert pressure == pytest.approx(scene.density(r, **model) * scene.velocity_dispersion_squared(
        r, G=1.0, **model), rel=1e-7)


def test_hernquist_potential_energy_of_the_truncated_profile():
    def integrand(r):
        return hernquist.enclosed_mass(r, 1.0, 1.0) / r * 4 * np.pi * r ** 2 \
            * hernquist.density(r, 1.0, 1.0)

    for r_max in (1.0, 20.0):
        expected = -integrate.quad(integrand, 0.0, r_max, limit=200)[0]
        assert hernquist.potential_energy(1.0, 1.0, 1.0, r_max) == pytest.approx(expected,
                                                                                  rel=1e-8)
    assert hernquist.potential_energy(1.0, 1.0, 1.0) == pytest.approx(-1.0 / 6.0)


def test_hernquist_rejection_envelope_covers_the_speed_distribution():
    r = np.geomspace(1e-4, 20.0, 40)
    phi = hernquist.potential(r, 1.0, 1.0, 1.0)
    v_escape = np.sqrt(-2.0 * phi)
    maximum = hernquist._speed_weight_maximum(phi, v_escape, 1.0, 1.0, 1.0)
    grid = np.linspace(0.0, 1.0, 20001)[:, None]
    dense = hernquist._speed_weight(grid, phi, v_escape, 1.0, 1.0, 1.0).max(axis=0)
    assert np.all(maximum >= dense * (1.0 - 1e-9))


# --- the sampled equilibria ---

def test_plummer_radii_follow_the_cumulative_mass():
    ic = plummer.make_ic(n_particles=10_000, seed=11)
    r = np.linalg.norm(ic.particles.Coordinates, axis=1)
    # sample_plummer keeps the inner 99.9 per cent of the mass
    result = stats.kstest(r, lambda x: np.minimum(plummer.enclosed_mass(x) / 0.999, 1.0))
    assert result.pvalue > 1e-3, result


def test_hernquist_radii_follow_the_truncated_cumulative_mass():
    r_max = 20.0
    ic = hernquist.make_ic(n_particles=10_000, seed=11, r_max=r_max)
    a = 30.0
    r = np.linalg.norm(ic.particles.Coordinates, axis=1)
    truncated = hernquist.enclosed_mass(r_max * a, 1.0, a)
    result = stats.kstest(r, lambda x: np.minimum(hernquist.enclosed_mass(x, 1.0, a) / truncated,
                                                  1.0))
    assert result.pvalue > 1e-3, result


def test_plummer_velocity_dispersion_profile():
    ic = plummer.make_ic(n_particles=10_000, seed=12)
    p = ic.particles
    assert_dispersion_matches(np.linalg.norm(p.Coordinates, axis=1),
                              np.sum(p.Velocities ** 2, axis=1),
                              plummer.velocity_dispersion_squared)


def test_hernquist_velocity_dispersion_profile():
    ic = hernquist.make_ic(n_particles=10_000, seed=12)
    p = ic.particles
    mass = 1e12 * MSUN_IN_G / ic.units.mass_cgs
    assert_dispersion_matches(np.linalg.norm(p.Coordinates, axis=1),
                              np.sum(p.Velocities ** 2, axis=1),
                              lambda r: hernquist.velocity_dispersion_squared(r, mass, 30.0,
                                                                              ic.units.G))


def test_plummer_is_virialised_with_henon_energy():
    ic = plummer.make_ic(n_particles=3000, seed=5)
    p = ic.particles
    ratio, kinetic = virial_ratio(p.Coordinates, p.Velocities, p.Masses, 1.0)
    assert ratio == pytest.approx(1.0, abs=0.05)
    assert kinetic == pytest.approx(0.25, rel=0.05)


def test_hernquist_is_virialised():
    ic = hernquist.make_ic(n_particles=3000, seed=5)
    p = ic.particles
    ratio, _ = virial_ratio(p.Coordinates, p.Velocities, p.Masses, ic.units.G)
    assert ratio == pytest.approx(1.0, abs=0.05)
    # the truncated model's own expectation (surface-pressure term of the cut at 20 a)
    mass, a, G, r_max = 100.0, 30.0, ic.units.G, 600.0
    kinetic = integrate.quad(lambda r: 4 * np.pi * r ** 2 * hernquist.density(r, mass, a) * 1.5
                             * hernquist.velocity_dispersion_squared(r, mass, a, G),
                             0.0, r_max, limit=200)[0]
    expected = 2.0 * kinetic / -hernquist.potential_energy(mass, a, G, r_max)
    assert expected == pytest.approx(1.005, abs=0.002)
    assert ratio == pytest.approx(expected, abs=0.05)


@pytest.mark.parametrize("scene", [plummer, hernquist])
def test_velocities_are_isotropic(scene):
    p = scene.make_ic(n_particles=10_000, seed=13).particles
    radial = p.Coordinates / np.linalg.norm(p.Coordinates, axis=1)[:, None]
    v_radial_squared = np.sum(p.Velocities * radial, axis=1) ** 2
    v_tangential_squared = np.sum(p.Velocities ** 2, axis=1) - v_radial_squared
    beta = 1.0 - v_tangential_squared.mean() / (2.0 * v_radial_squared.mean())
    assert beta == pytest.approx(0.0, abs=0.05)
