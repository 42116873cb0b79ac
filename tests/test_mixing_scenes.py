"""The mixing scenes of issue 17: the square test's IC, and what each SPH scheme does with it
(the pressure blip at the contact right after the start, the cube's corners later)."""

import subprocess
import sys

import numpy as np
import pytest

from galsph.scenes import SCENES, scene_by_name, square
from galsph.simulation import Simulation


def test_square_is_registered_and_its_ic_is_in_pressure_equilibrium():
    assert SCENES["square"] is square and scene_by_name("square") is square
    assert square.PHYSICS == {"gravity": "off", "hydro": "density_entropy", "cosmology": "off"}
    made = square.make_ic(resolution=8)
    p = made.particles
    k = square.cube_points(8)
    assert k == 6 and p.n_gas == 8 ** 3 - 4 ** 3 + k ** 3 and p.n_dm == 0
    assert np.ptp(p.Masses) == 0.0  # equal masses: the density contrast is in the spacing
    inside = np.all(np.abs(p.Coordinates - 0.5) < 0.25 + 1e-12, axis=1)
    assert np.count_nonzero(inside) == k ** 3
    # u from P = 2.5 at rho 4 inside and 1 outside
    np.testing.assert_allclose(p.InternalEnergy[inside], 2.5 / (2.0 / 3.0 * 4.0))
    np.testing.assert_allclose(p.InternalEnergy[~inside], 2.5 / (2.0 / 3.0))
    assert np.all(p.Velocities == 0.0)
    with pytest.raises(ValueError, match="multiple of 4"):
        square.make_ic(resolution=34)


def _square_run(tmp_path, scheme, resolution, time_end, *overrides):
    path = tmp_path / "square.hdf5"
    if not path.exists():
        subprocess.run([sys.executable, "-m", "galsph", "ic", "square", "-n", str(resolution),
                        "-o", str(path)], check=True, capture_output=True)
    out = tmp_path / scheme
    Simulation.from_ic(path, output_dir=out, verbose=False,
                       overrides=[f"SPH:scheme:{scheme}", f"TimeIntegration:time_end:{time_end}",
                                  *overrides]).run()
    return square.compare(out)


# n = 20 (11 096 particles), the start's snapshot only: the pressure of each scheme at the
# contact, max |P / 2.5 - 1|. Measured: Wendland C4 (200 neighbours) 0.77 density-entropy,
# 0.042 pressure-entropy; cubic spline (48) 0.60 and 0.057. (At the scene's n = 44: 0.75 /
# 0.038 and 0.57 / 0.069, the 57 %.) The pressure-entropy blip is the
# partition-of-unity error of the two lattices at the contact, with the exact A of the IC
# instead of the u -> A iteration larger still (n = 24: 0.15 cubic, 0.08 C4): it falls with
# the kernel's width, not with resolution, and moves by ~1 % with the cube's fit in its hole.
@pytest.mark.parametrize("kernel, expected", [("wendland_c4", (0.77, 0.042)),
                                              ("cubic_spline", (0.60, 0.057))])
def test_square_pressure_blip_at_the_start(tmp_path, kernel, expected):
    blips = {}
    for scheme in ("density_entropy", "pressure_entropy"):
        result = _square_run(tmp_path, scheme, 20, 0.001, f"SPH:kernel:{kernel}")
        assert result["scheme"] == scheme
        blips[scheme] = result["pressure_blip"]
    assert blips["density_entropy"] > 0.5 * expected[0]
    assert blips["pressure_entropy"] < 1.5 * expected[1]
    assert blips["pressure_entropy"] < 0.25 * blips["density_entropy"]


@pytest.mark.slow
def test_square_pressure_blip_at_the_scene_resolution(tmp_path):
    """The issue's check at the scene's n = 44 (a 35^3 = 42 875-particle cube; 117 411 in all),
    Wendland C4: pressure-entropy SPH keeps the contact's pressure within 5 %; density-entropy
    SPH's blip is O(1)."""
    blips = {scheme: _square_run(tmp_path, scheme, 44, 0.001)["pressure_blip"]
             for scheme in ("density_entropy", "pressure_entropy")}
    assert blips["pressure_entropy"] <= 0.05  # measured 0.038
    assert blips["density_entropy"] > 0.5  # measured 0.75 (the cubic spline: 0.57)


@pytest.mark.slow
def test_square_corners_survive_with_pressure_entropy(tmp_path):
    """n = 24 (18 955 particles) to t = 2, Wendland C4: the 99.9th percentile of the cube's
    distances from its centre stays within 10 % with pressure-entropy SPH; density-entropy SPH
    rounds the cube (the issue measured 0.77 at t = 2 on a 4.4e4-particle cube)."""
    corners = {scheme: _square_run(tmp_path, scheme, 24, 2.0)["corner_2"]
               for scheme in ("density_entropy", "pressure_entropy")}
    assert corners["pressure_entropy"] >= 0.9  # measured 0.991
    assert corners["density_entropy"] < 0.85  # measured 0.764


# ---------------------------------------------------------------- Gresho-Chan vortex
def test_gresho_ic_is_the_steady_vortex():
    from galsph.scenes import gresho

    assert SCENES["gresho"] is gresho
    # the pressure gradient holds the ring: dP/dr = rho v_phi^2 / r (finite differences)
    r = np.linspace(0.01, 0.49, 481)
    step = 1e-6
    gradient = (gresho.pressure(r + step) - gresho.pressure(r - step)) / (2 * step)
    away = (np.abs(r - 0.2) > 2e-6) & (np.abs(r - 0.4) > 2e-6)  # the profile's kinks
    np.testing.assert_allclose(gradient[away], (gresho.azimuthal_velocity(r) ** 2 / r)[away],
                               rtol=1e-7, atol=1e-7)
    # P and v_phi are continuous at the kinks
    for kink in (0.2, 0.4):
        for f in (gresho.pressure, gresho.azimuthal_velocity):
            assert abs(f(kink - 1e-12) - f(kink + 1e-12)) < 1e-9
    made = gresho.make_ic(resolution=16, layers=6)
    p = made.particles
    assert p.n_gas == 16 * 16 * 6 and np.ptp(p.Masses) == 0.0
    np.testing.assert_allclose(made.box_size, [1.0, 1.0, 6 / 16])
    assert np.all(p.Velocities[:, 2] == 0.0)
    assert gresho.velocity_errors({"Coordinates": p.Coordinates,
                                   "Velocities": p.Velocities})["L1_v_phi"] < 1e-15


@pytest.mark.slow
def test_gresho_l1_falls_with_resolution(tmp_path):
    """v_phi's L1 at t = 1 against the exact profile, n = 32 and 64 (8 layers), the scene's
    parameters (density-entropy SPH, cubic spline, fixed alpha with the Balsara switch)."""
    from galsph.scenes import gresho

    errors = {}
    for n in (32, 64):
        path = tmp_path / f"gresho_{n}.hdf5"
        subprocess.run([sys.executable, "-m", "galsph", "ic", "gresho", "-n", str(n), "-o",
                        str(path)], check=True, capture_output=True)
        Simulation.from_ic(path, output_dir=tmp_path / str(n), verbose=False).run()
        result = gresho.compare(tmp_path / str(n))
        assert result["snapshot_time"] == pytest.approx(1.0)
        errors[n] = result["L1_v_phi"]
    assert errors[32] < 0.25  # measured 0.169
    # measured 0.128: 0.757 of n = 32, a slope of 0.40 (fixed alpha dissipates the ring's
    # peak to 0.46 and 0.57 of its 1)
    assert errors[64] < 0.85 * errors[32]


# ---------------------------------------------------------------- Kelvin-Helmholtz
def test_kelvin_helmholtz_ic_follows_the_smooth_profile():
    from scipy.integrate import quad

    from galsph.scenes import kelvin_helmholtz as kh

    assert SCENES["kelvin_helmholtz"] is kh
    # the profile: continuous at the ramps' joins, the plateaus reached away from them
    for y in (0.25, 0.5, 0.75):
        for f in (kh.density, kh.shear_velocity):
            assert abs(f(y - 1e-12) - f(y + 1e-12)) < 1e-9
    assert kh.density(0.5) == pytest.approx(2.0 - 0.5 * np.exp(-10.0))
    made = kh.make_ic(resolution=32)
    p = made.particles
    assert np.ptp(p.Masses) == 0.0
    y = p.Coordinates[:, 1]
    # the rows follow the mass coordinate: cumulative mass within one row's mass of exact
    order = np.sort(y)
    row_mass = p.Masses[0] * 32 * 8 * 1.26 ** 2
    for cut in np.linspace(0.05, 0.95, 19):
        exact = quad(kh.density, 0.0, cut, points=[0.25, 0.5, 0.75])[0] * made.box_size[2]
        assert abs(p.Masses[0] * np.searchsorted(order, cut) - exact) < row_mass
    # u gives a uniform pressure with the particles' own SPH density, which follows the
    # profile smoothed by the kernel (measured: within 11.5 % of rho(y) at n = 32, Wendland C4
    # at 200 neighbours, the scene's kernel)
    rho, _ = kh.sph_density(p.Coordinates, p.Masses[0], p.SmoothingLength, made.box_size)
    # (a second density pass from the first one's h moves h within its 1e-4 tolerance: the
    # pressures agree to 3.5e-6)
    np.testing.assert_allclose((2.0 / 3.0) * rho * p.InternalEnergy, 2.5, rtol=1e-5)
    assert np.abs(rho / kh.density(y) - 1.0).max() < 0.15
    # the seeded mode has M = 0.01 exactly
    gas = {"Coordinates": p.Coordinates, "Velocities": p.Velocities, "Masses": p.Masses,
           "Density": kh.density(y)}
    assert kh.mode_amplitude(gas) == pytest.approx(0.01, rel=1e-12)
    np.testing.assert_allclose(p.Velocities[:, 0], kh.shear_velocity(y))


@pytest.mark.slow
def test_kelvin_helmholtz_converges_to_linear_theory(tmp_path):
    """The scene's defaults (Wendland C4 at 200 neighbours) at n = 32 and 64 to t = 1.5, and
    pressure-entropy SPH at 64: M(t) approaches linear theory's M_lin(t) of the same seed as n
    grows (rms ln(M / M_lin) over 0 < t <= 1), and pressure-entropy SPH grows no slower than
    density-entropy SPH. The cubic spline does not converge (0.29 at n = 32, 0.62 at 64:
    docs/validation.md), which is why C4 is the scene's kernel."""
    from galsph.scenes import kelvin_helmholtz as kh

    results = {}
    for n, scheme in ((32, "density_entropy"), (64, "density_entropy"),
                      (64, "pressure_entropy")):
        path = tmp_path / f"kh{n}.hdf5"
        if not path.exists():
            subprocess.run([sys.executable, "-m", "galsph", "ic", "kelvin_helmholtz", "-n",
                            str(n), "-o", str(path)], check=True, capture_output=True)
        out = tmp_path / f"{scheme}_{n}"
        Simulation.from_ic(path, output_dir=out, verbose=False,
                           overrides=[f"SPH:scheme:{scheme}",
                                      "TimeIntegration:time_end:1.5"]).run()
        result = kh.compare(out)
        assert result["amplitude"][0] == pytest.approx(0.01, rel=0.02)
        results[(n, scheme)] = result
        print(n, scheme, {key: round(float(result[key]), 4) for key in
                          ("amplitude_1", "amplitude_1.5", "growth_rate", "growth_rate_error",
                           "amplitude_error", "energy_error_max")})
    coarse, fine = results[(32, "density_entropy")], results[(64, "density_entropy")]
    pressure = results[(64, "pressure_entropy")]
    # measured 0.340 -> 0.163 (ratio 0.48), and the growth rate 2.09 -> 2.35 against linear
    # theory's 2.66 over the same window (growth_rate_error 0.21 -> 0.12)
    assert fine["amplitude_error"] < 0.7 * coarse["amplitude_error"]
    assert fine["amplitude_error"] < 0.3
    assert fine["growth_rate_error"] < coarse["growth_rate_error"]
    # measured 2.46 against 2.35 (amplitude error 0.094)
    assert pressure["growth_rate"] >= 0.95 * fine["growth_rate"]


# ---------------------------------------------------------------- Agertz et al. blob
def test_blob_ic_is_a_cloud_at_rest_in_pressure_equilibrium_with_the_wind():
    from galsph.scenes import blob

    assert SCENES["blob"] is blob
    made = blob.make_ic(resolution=12)
    p = made.particles
    assert np.ptp(p.Masses) == 0.0 and p.n_dm == 0
    np.testing.assert_array_equal(made.box_size, [32.0, 8.0, 8.0])
    cloud = np.sum((p.Coordinates - blob.CLOUD_CENTRE) ** 2, axis=1) < 1.0
    # the cloud at rest, the wind at Mach 2.7 of its own sound speed c_w = 1
    assert np.all(p.Velocities[cloud] == 0.0)
    np.testing.assert_allclose(p.Velocities[~cloud], [[2.7, 0.0, 0.0]] * np.sum(~cloud))
    gamma = 5.0 / 3.0
    u_wind = blob.pressure() / ((gamma - 1) * 1.0)
    np.testing.assert_allclose(np.sqrt(gamma * (gamma - 1) * u_wind), 1.0)
    np.testing.assert_allclose(p.InternalEnergy[cloud], u_wind / 10.0)  # P equal, rho 10x
    # the cloud's lattice holds 10 times the mass per volume: its mass is 10 x 4 pi / 3 rho_w
    cloud_mass = p.Masses[cloud].sum()
    assert cloud_mass == pytest.approx(10.0 * 4.0 * np.pi / 3.0, rel=0.05)
    # the criterion counts the whole cloud and no wind at the exact densities
    gas = {"Density": np.where(cloud, 10.0, 1.0), "InternalEnergy": p.InternalEnergy,
           "Masses": p.Masses}
    assert blob.cloud_mass_fraction(gas, cloud_mass, gamma) == 1.0
    assert blob.kh_time() == pytest.approx(1.6 * 2.0 * np.sqrt(10.0) / 2.7)


def test_a_kernel_wider_than_the_slab_is_named(tmp_path):
    """Too many neighbours for the thin slab: h cannot converge below half the box's shortest
    side, and the error says so (not only that h did not converge)."""
    from galsph.errors import RunError

    path = tmp_path / "kh.hdf5"
    subprocess.run([sys.executable, "-m", "galsph", "ic", "kelvin_helmholtz", "-n", "16", "-o",
                    str(path)], check=True, capture_output=True)
    with pytest.raises(RunError, match="half the periodic box's shortest side"):
        Simulation.from_ic(path, output_dir=tmp_path / "out", verbose=False,
                           overrides=["SPH:neighbours:400",
                                      "TimeIntegration:time_end:0.01"]).run()
