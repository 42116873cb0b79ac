"""Cosmological initial conditions (``galsph ic cosmo``): the Gaussian field against its input
P(k), the displacements and velocities against linear theory, 2LPT against an exact second-order
solution, and the gas / dark-matter pair (issue 15, DESIGN §4 "cosmological box")."""

import numpy as np
import pytest
from scipy import stats
from scipy.spatial import cKDTree

from galsph.analysis.power import snapshot_power
from galsph.cosmology import Cosmology
from galsph.io.comoving_snapshot import read_comoving_snapshot
from galsph.references.linear_power import LinearPower
from galsph.scenes import cosmo, write_scene_ic
from galsph.scenes.boxes import minimum_image
from galsph.units import gas_temperature

N_SIDE, BOX = 32, 100.0


@pytest.fixture(scope="module")
def dm_box(tmp_path_factory):
    path = tmp_path_factory.mktemp("cosmo") / "dm.hdf5"
    write_scene_ic(cosmo, cosmo.make_ic(n_side=N_SIDE, box_size=BOX, lpt=1, seed=4), path)
    return path


def background_of(parameters):
    c = parameters["Cosmology"]
    return Cosmology(c["h"], c["Omega_cdm"], c["Omega_b"], c["Omega_lambda"], c["a_begin"])


def test_the_field_has_the_input_power_within_cosmic_variance(dm_box):
    """chi^2 of the measured P(k) against P_lin(k) D(a_start)^2 over the complete shells below
    the particles' Nyquist wave number, each with its cosmic variance 2 / modes."""
    result = snapshot_power(dm_box)
    spectrum = result["dark_matter"]
    background = background_of(result["parameters"])
    linear = LinearPower.from_parameters(result["parameters"])
    expected = linear.power(spectrum["k"]) * background.growth_factor(result["a"]) ** 2
    k_nyquist = np.pi * N_SIDE / BOX
    complete = spectrum["k"] + 0.5 * spectrum["k_fundamental"] < k_nyquist
    sigma = expected * np.sqrt(2.0 / spectrum["modes"])
    chi2 = np.sum(((spectrum["power"] - expected) / sigma)[complete] ** 2)
    dof = int(np.count_nonzero(complete))
    assert dof >= 12
    # measured 15.5 for 15 shells; the two-sided 0.1 % bounds of chi^2(15) are 3.5 and 37.7
    assert stats.chi2.ppf(0.001, dof) < chi2 < stats.chi2.ppf(0.999, dof), (chi2, dof)


def test_displacements_and_velocities_follow_linear_theory(dm_box):
    """1LPT: rms |x - q| against the ensemble expectation D sqrt(sum_k P / (V k^2)) over the
    mesh's modes (within 3 of its realisation scatter), and v = a H f (x - q) per particle."""
    snap = read_comoving_snapshot(dm_box)
    p = snap.parameters
    h = p["Cosmology"]["h"]
    mpc_h = 1000.0 / h  # kpc per Mpc/h
    q = cosmo.lattice(N_SIDE, snap.box_size)[0]
    order = np.argsort(snap.dark_matter["ParticleIDs"])
    x = snap.dark_matter["Coordinates"][order]
    v = snap.dark_matter["Velocities"][order]
    displacement = minimum_image(x - q, snap.box_size)
    background = background_of(p)
    a = snap.a
    rate = a * background.hubble(a) * background.growth_rate(a)
    np.testing.assert_allclose(v, rate * displacement, rtol=1e-9, atol=1e-9 * np.abs(v).max())
    kx, ky, kz = cosmo.wave_numbers(N_SIDE, BOX)
    k = np.sqrt(kx ** 2 + ky ** 2 + kz ** 2)
    inside = (k > 0) & (k < np.pi * N_SIDE / BOX * (1 - 1e-12))
    terms = LinearPower.from_parameters(p).power(k[inside]) / BOX ** 3 / k[inside] ** 2
    d = background.growth_factor(a)
    expected = d ** 2 * terms.sum()
    # each |delta_k|^2 is exponential (mean P / V) and k, -k are one mode: the sum's variance
    # is sum over pairs (2 t)^2 = sum over all modes 2 t^2
    scatter = d ** 2 * np.sqrt(2.0 * np.sum(terms ** 2))
    measured = np.mean(np.sum(displacement ** 2, axis=1)) / mpc_h ** 2
    # measured 0.29 scatters below (0.0354 against 0.0373 (Mpc/h)^2, scatter 0.0068)
    assert abs(measured - expected) < 3.0 * scatter, (measured, expected, scatter)


def test_second_order_displacement_of_two_crossed_waves_is_exact():
    """delta = A cos(k1 x) + B cos(k2 y): phi2's source is A B cos(k1 x) cos(k2 y), so psi2_x =
    A B k1 sin(k1 x) cos(k2 y) / (k1^2 + k2^2) (and x <-> y), psi2_z = 0; psi1 = (A sin(k1 x) /
    k1, B sin(k2 y) / k2, 0)."""
    n, box = 16, 10.0
    k1, k2 = 2 * np.pi / box, 3 * 2 * np.pi / box
    A, B = 0.3, 0.2
    grid = np.arange(n) * box / n
    x, y, _ = np.meshgrid(grid, grid, grid, indexing="ij")
    delta = A * np.cos(k1 * x) + B * np.cos(k2 * y)
    delta_k = np.fft.fftn(delta) / n ** 3
    psi1, psi2 = cosmo.lpt_fields(delta_k, box, 0.0, True)
    np.testing.assert_allclose(psi1[..., 0], -A * np.sin(k1 * x) / k1, atol=1e-14)
    np.testing.assert_allclose(psi1[..., 1], -B * np.sin(k2 * y) / k2, atol=1e-14)
    k_sum = k1 ** 2 + k2 ** 2
    np.testing.assert_allclose(psi2[..., 0], A * B * k1 * np.sin(k1 * x) * np.cos(k2 * y) / k_sum,
                               atol=1e-15)
    np.testing.assert_allclose(psi2[..., 1], A * B * k2 * np.cos(k1 * x) * np.sin(k2 * y) / k_sum,
                               atol=1e-15)
    np.testing.assert_allclose(psi2[..., 2], 0.0, atol=1e-15)
    # the same field half a cell on (the DM lattice) by the phase shift
    shifted1, shifted2 = cosmo.lpt_fields(delta_k, box, 0.5, True)
    xs = x + 0.5 * box / n
    ys = y + 0.5 * box / n
    np.testing.assert_allclose(shifted2[..., 0],
                               A * B * k1 * np.sin(k1 * xs) * np.cos(k2 * ys) / k_sum, atol=1e-15)


def test_second_order_grows_as_D1_squared(tmp_path):
    """|x_2LPT - x_1LPT| / |x_1LPT - q| grows in proportion to D1 (times Omega_m(a)^(-1/143)):
    2LPT differs from 1LPT at the next order, with the sign that deepens the wells."""
    ratios = {}
    for z in (49.0, 24.0):
        runs = {}
        for order in (1, 2):
            made = cosmo.make_ic(n_side=16, box_size=BOX, lpt=order, z_start=z, seed=2)
            p = made.particles
            runs[order] = p.Coordinates[np.argsort(p.ParticleIDs)]
        q = cosmo.lattice(16, made.box_size)[0]
        first = np.sqrt(np.mean(np.sum(minimum_image(runs[1] - q, made.box_size) ** 2, 1)))
        second = np.sqrt(np.mean(np.sum(minimum_image(runs[2] - runs[1], made.box_size) ** 2,
                                        1)))
        background = background_of(made.parameters)
        d = background.growth_factor(1 / (1 + z))
        d2_ratio, _ = cosmo.second_order_growth(background, 1 / (1 + z))
        ratios[z] = (second / first, d * abs(d2_ratio))
    measured = ratios[24.0][0] / ratios[49.0][0]
    expected = ratios[24.0][1] / ratios[49.0][1]
    assert measured == pytest.approx(expected, rel=1e-12)
    assert 0.002 < ratios[49.0][0] < 0.008  # measured 0.0040 at z = 49 (0.0079 at z = 24)


def test_gas_and_dark_matter_pair(tmp_path):
    """--gas: equal counts, the cosmic baryon fraction, distinct positions, the CMB-coupled
    temperature, and a file that reads back with the input cosmology."""
    path = tmp_path / "box.hdf5"
    write_scene_ic(cosmo, cosmo.make_ic(n_side=16, box_size=25.0, gas=True), path)
    snap = read_comoving_snapshot(path)
    c = snap.parameters["Cosmology"]
    gas, dm = snap.gas, snap.dark_matter
    assert len(gas["Masses"]) == len(dm["Masses"]) == 16 ** 3
    fraction = gas["Masses"].sum() / (gas["Masses"].sum() + dm["Masses"].sum())
    assert fraction == pytest.approx(c["Omega_b"] / (c["Omega_b"] + c["Omega_cdm"]),
                                     rel=1e-12)
    points = np.concatenate([gas["Coordinates"], dm["Coordinates"]])
    distance, _ = cKDTree(np.mod(points, snap.box_size), boxsize=snap.box_size).query(points,
                                                                                       k=2)
    spacing = snap.box_size / 16
    assert distance[:, 1].min() > 0.3 * spacing  # measured 0.78 spacings
    # neutral primordial gas, mu = 4 / (1 + 3 X): T_CMB (1 + z_dec) ((1 + z) / (1 + z_dec))^2
    T = gas_temperature(gas["InternalEnergy"] * snap.units.velocity_cgs ** 2, 5 / 3,
                        cosmo.NEUTRAL_MU)
    np.testing.assert_allclose(T, 2.7255 * 50 ** 2 / 151, rtol=1e-12)
    assert snap.h == pytest.approx(0.6766) and snap.a == pytest.approx(0.02)
    assert snap.parameters["LinearPower"]["sigma8"] == pytest.approx(0.8102)


def test_a_glass_pre_ic_is_tiled_and_displaced_by_the_interpolated_field(tmp_path):
    """--glass: a "glass" that is the lattice itself (8^3 in a unit box, tiled 2^3 times to
    16^3) gives the lattice IC's 1LPT displacements to round-off (its points lie on the finer
    mesh; measured 5e-15 of the rms displacement); a glass whose count does not tile is refused
    by name."""
    import h5py

    glass = tmp_path / "glass.hdf5"
    points = cosmo.lattice(8, 1.0)[0]
    with h5py.File(glass, "w") as handle:
        handle.create_group("Header").attrs["BoxSize"] = 1.0
        handle.create_group("PartType1").create_dataset("Coordinates", data=points)
    options = {"n_side": 16, "box_size": 50.0, "lpt": 1, "seed": 3}
    on_lattice = cosmo.make_ic(**options)
    on_glass = cosmo.make_ic(glass=str(glass), **options)
    box = on_lattice.box_size
    q = cosmo.lattice(16, box)[0]
    x = on_lattice.particles.Coordinates[np.argsort(on_lattice.particles.ParticleIDs)]
    # the glass's own order: match each glass particle to its lattice point
    qg = np.mod(cosmo.read_glass(glass, 16, 50.0) * (box / 50.0), box)
    index = cKDTree(q, boxsize=box).query(qg)[1]
    reference = minimum_image(x[index] - q[index], box)
    moved = minimum_image(on_glass.particles.Coordinates - qg, box)
    error = np.sqrt(np.mean(np.sum((moved - reference) ** 2, 1))
                    / np.mean(np.sum(reference ** 2, 1)))
    assert error < 1e-12, error
    with h5py.File(glass, "w") as handle:
        handle.create_group("Header").attrs["BoxSize"] = 1.0
        handle.create_group("PartType1").create_dataset("Coordinates", data=points[:500])
    with pytest.raises(ValueError, match="glass has 500 particles"):
        cosmo.make_ic(glass=str(glass), **options)


def test_displacements_at_off_mesh_points_match_the_fourier_sum():
    """The glass path's interpolation (fields on the 2x finer mesh, cubic splines) against the
    exact sum over the modes at random points, for a P ~ k^-2 field on 12^3 (measured 1.4e-3
    of the rms displacement)."""
    n, box = 12, 30.0
    delta_k = cosmo.gaussian_field(n, box, lambda k: k ** -2.0, seed=5)
    psi1, _ = cosmo.lpt_fields(cosmo.upsampled(delta_k), box, 0.0, False)
    points = np.random.default_rng(2).uniform(0, box, (300, 3))
    interpolated = cosmo._at_points(psi1, points, box)
    kx, ky, kz = cosmo.wave_numbers(n, box)
    k = np.stack(np.broadcast_arrays(kx, ky, kz), -1).reshape(-1, 3)
    k2 = np.sum(k ** 2, 1)
    k2[0] = 1.0
    coefficients = (1j * k / k2[:, None]) * delta_k.reshape(-1)[:, None]
    exact = np.real(np.exp(1j * points @ k.T) @ coefficients)
    error = np.sqrt(np.mean(np.sum((interpolated - exact) ** 2, 1)) / np.mean(np.sum(exact ** 2,
                                                                                     1)))
    assert error < 4e-3, error


def test_a_camb_table_sets_the_spectrum_and_its_amplitude(tmp_path):
    """--power FILE: a table of twice the default P(k) gives sqrt(2) times its displacements
    (same seed: the same modes; measured to 1.3e-7, the table's log-log interpolation); with
    --sigma8 the table is rescaled to it, so the default's displacements come back (measured to
    1.0e-5, colossus's sigma_8 integrals); a missing file is an error naming it."""
    from galsph.references.linear_power import LinearPower

    default = cosmo.make_ic(n_side=16, box_size=BOX, lpt=1, seed=8)
    model = cosmo.realisation("Planck18")
    theory = LinearPower(model["h"], model["Omega_cdm"], model["Omega_b"], model["Omega_lambda"],
                         sigma8=model["sigma8"], n_s=model["n_s"])
    k = np.logspace(-4, 2, 400)
    table = tmp_path / "matterpower.dat"
    np.savetxt(table, np.column_stack((k, 2.0 * theory.power(k))), header="k P (CAMB)")
    q = cosmo.lattice(16, default.box_size)[0]

    def rms(made):
        x = made.particles.Coordinates[np.argsort(made.particles.ParticleIDs)]
        return np.sqrt(np.mean(np.sum(minimum_image(x - q, made.box_size) ** 2, 1)))

    doubled = cosmo.make_ic(n_side=16, box_size=BOX, lpt=1, seed=8, power=str(table))
    assert rms(doubled) / rms(default) == pytest.approx(np.sqrt(2.0), rel=4e-7)
    rescaled = cosmo.make_ic(n_side=16, box_size=BOX, lpt=1, seed=8, power=str(table),
                             sigma8=model["sigma8"])
    assert rms(rescaled) / rms(default) == pytest.approx(1.0, rel=3e-5)
    with pytest.raises(ValueError, match="nothing.dat"):
        cosmo.make_ic(n_side=8, power=str(tmp_path / "nothing.dat"))


def test_large_displacements_warn():
    with pytest.warns(UserWarning, match="largest displacement"):
        cosmo.make_ic(n_side=16, box_size=20.0, z_start=4.0)
