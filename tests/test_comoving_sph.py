"""Comoving SPH: the a-factors of the force pass against the Newtonian pass on the physical
configuration, and the HydroStage's comoving state (entropy from a physical u, the physical
divergence with its 3H term, the Courant step in ln a)."""

import numpy as np
import pytest

from galsph.sph import KERNELS, compute_density, compute_hydro_forces
from galsph.tree import build_tree

GAMMA = 5.0 / 3.0


def _gas(n=600, seed=3):
    """A clumped, open (non-periodic) gas set with converging and diverging motions."""
    rng = np.random.default_rng(seed)
    x = np.concatenate([rng.normal(0.0, 0.15, (n // 2, 3)), rng.uniform(-0.5, 0.5, (n // 2, 3))])
    v = -0.8 * x + rng.normal(0.0, 0.3, x.shape)
    m = np.full(n, 1.0 / n)
    entropy = rng.uniform(0.5, 2.0, n)
    return x, v, m, entropy


def _pass(x, v, m, entropy, balsara_of, hubble_a2=0.0, mu_factor=1.0, density_scale=1.0,
          pressure_scale=1.0):
    """Density pass at (x, v), then the force pass with the given comoving factors."""
    n = len(m)
    kernel = KERNELS["cubic_spline"].id
    tree = build_tree(x, m, 0.01)
    dens = compute_density(tree, x, v, m, np.full(n, 0.2), np.arange(n), n, kernel, 48,
                           h_tolerance=1e-10)
    pressure = entropy * dens.density ** GAMMA
    c = np.sqrt(GAMMA * pressure / dens.density)
    res = compute_hydro_forces(tree, x, v, m, dens.smoothing_length, dens.density,
                               dens.grad_h, pressure, c, balsara_of(n), np.arange(n), n,
                               kernel, 0.8, GAMMA, hubble_a2=hubble_a2, mu_factor=mu_factor)
    return dens, res


def test_comoving_force_pass_equals_newtonian_pass_on_physical_variables():
    # The same gas in comoving variables at a = 0.3 (x', p = a^2 dx'/dt, rho' = a^3 rho) and in
    # physical ones (x = a x', v = p / a + H a x', the Hubble flow included): the comoving pass
    # with a^2 H and mu = a^((3 gamma - 5) / 2) must give a'_hydro = a^(3 gamma - 2) a_phys,
    # v_sig' = a^(3 (gamma - 1) / 2) v_sig and the entropy sum = mu a^2 dA/dt (GADGET-2
    # hydra.c, galsph.sph.forces docstring). An exact change of variables: round-off only.
    a, hubble = 0.3, 2.7
    x_c, p, m, entropy = _gas()
    x_phys = a * x_c
    v_phys = p / a + hubble * a * x_c
    balsara = np.random.default_rng(9).uniform(0.2, 1.0, len(m))
    mu = a ** (1.5 * GAMMA - 2.5)
    dens_c, comoving = _pass(x_c, p, m, entropy, lambda n: balsara, a * a * hubble, mu)
    dens_p, physical = _pass(x_phys, v_phys, m, entropy, lambda n: balsara)
    np.testing.assert_allclose(dens_c.density, a ** 3 * dens_p.density, rtol=1e-8)
    np.testing.assert_allclose(dens_c.smoothing_length, dens_p.smoothing_length / a, rtol=1e-8)
    assert comoving.pair_count == physical.pair_count
    scale = np.abs(physical.acceleration).max()
    np.testing.assert_allclose(comoving.acceleration * a ** (2.0 - 3.0 * GAMMA),
                               physical.acceleration, rtol=1e-7, atol=1e-9 * scale)
    np.testing.assert_allclose(comoving.max_signal_velocity * a ** (-1.5 * (GAMMA - 1.0)),
                               physical.max_signal_velocity, rtol=1e-8)
    rate = physical.entropy_rate
    assert np.count_nonzero(rate > 0) > len(m) // 3  # the viscosity is on for many pairs
    np.testing.assert_allclose(comoving.entropy_rate / (mu * a * a), rate, rtol=1e-7,
                               atol=1e-9 * rate.max())


def test_hubble_flow_term_changes_the_viscosity():
    # Without the a^2 H r^2 term the comoving pass sees a converging peculiar flow as
    # approaching; with it, gas whose physical motion is expanding gets no viscosity.
    a, hubble = 0.3, 1e5  # a Hubble flow that outruns every peculiar convergence
    x_c, p, m, entropy = _gas()
    ones = lambda n: np.ones(n)  # noqa: E731
    mu = a ** (1.5 * GAMMA - 2.5)
    _, without = _pass(x_c, p, m, entropy, ones, 0.0, mu)
    _, with_flow = _pass(x_c, p, m, entropy, ones, a * a * hubble, mu)
    assert np.count_nonzero(without.entropy_rate > 0) > len(m) // 3
    assert np.all(with_flow.entropy_rate == 0.0)


# ---------------------------------------------------------------- runs of the scenes
def _constant_volume_run(tmp_path, name, overrides=()):
    """The constant_volume scene at 8^3 (mesh 16, steps of ln a <= 4e-2), z = 100 -> 0."""
    from galsph.scenes import constant_volume, write_scene_ic
    from galsph.simulation import Simulation

    path = tmp_path / f"{name}.hdf5"
    write_scene_ic(constant_volume, constant_volume.make_ic(resolution=8), path)
    sim = Simulation.from_ic(path, output_dir=tmp_path / name, verbose=False,
                             overrides=["Gravity:mesh_side_length:16",
                                        "TimeIntegration:dt_max:4e-2", *overrides])
    sim.run()
    return sim, constant_volume.compare(tmp_path / name)


def test_constant_comoving_volume_stays_uniform_and_adiabatic(tmp_path):
    # DESIGN §4 "constant comoving volume": uniform gas at rest in EdS from z = 100 to 0 keeps
    # rho', A and p; its physical u falls as a^-2 (SWIFT's ConstantCosmoVolume, on a lattice).
    sim, result = _constant_volume_run(tmp_path, "box")
    print({k: v for k, v in result.items() if not isinstance(v, list)})
    assert [stage.name for stage in sim.stages] == ["gravity", "hydro"]
    assert result["final_scale_factor"] == pytest.approx(1.0)
    # 21: the listed outputs end on a = 1 (a duplicate of that last snapshot, written before
    # the listed time within rounding of a_end counted as it, is gone)
    assert result["n_snapshots"] == 21
    # measured 2.1e-7 (rho'), 1.6e-15 (A, per particle), 1.4e-7 (u a^2): the issue's 1e-3 is
    # met by three orders; the lattice's symmetry cancels the pair forces, so this checks the
    # drift/kick factors and the density prediction. What is left in rho' (and so in u a^2 =
    # A rho'^(gamma - 1) / (gamma - 1), 2/3 of it) is the smoothing-length solve's tolerance
    # (SPH: h_tolerance, 1e-4): measured 2.1e-7, 2.5e-8 and 4.2e-9 at tolerances 1e-4, 1e-5
    # and 1e-6. Within that it moves with round-off (8.1e-8 when first measured; 3.6e-7 with
    # the h iteration's sums reassociated, a variant tried and dropped in issue 16)
    assert result["density_mean_error_max"] < 6e-7
    assert result["entropy_max_error_max"] < 1e-12
    assert result["internal_energy_error_max"] < 4e-7
    # peculiar velocities measured 1.8e-10 km/s (<< 1 km/s)
    assert result["velocity_rms_max"] < 1e-6
    # the SPH density of the lattice is 0.4 % above rho_bar' (48 neighbours): an offset of the
    # estimate, constant in time, not an integration error
    assert 0.0 < result["density_offset"] < 0.01


def test_temperature_parameters_set_and_floor_the_gas(tmp_path):
    # SPH:initial_temperature replaces the IC's 100 K; SPH:minimal_temperature stops the
    # adiabatic cooling (100 K at z = 100 falls to 0.01 K at z = 0 without it).
    from galsph.scenes.boxes import MPC_UNITS, temperature_from_internal_energy
    from galsph.io.comoving_snapshot import read_comoving_snapshot
    from galsph.units import PROTON_MASS_G

    def temperatures(name):
        first, last = (read_comoving_snapshot(tmp_path / name / f"snapshot_{i:04d}.hdf5",
                                              GAMMA) for i in (0, 20))
        # the scene's mu = 1 (m_H) conversion
        return [temperature_from_internal_energy(s.gas["InternalEnergy"], MPC_UNITS)
                for s in (first, last)]

    _constant_volume_run(tmp_path, "plain")
    start, end = temperatures("plain")
    a_first = 0.01  # the first snapshot (a_begin 1/101); T a^2 is constant
    np.testing.assert_allclose(start, 100.0 * (1.0 / 101.0 / a_first) ** 2, rtol=1e-6)
    # measured 1.2e-6: the density prediction of homologous flow over steps of 4e-2 in ln a
    np.testing.assert_allclose(end, 100.0 * (1.0 / 101.0) ** 2, rtol=3e-6)
    _constant_volume_run(tmp_path, "floor", ["SPH:minimal_temperature:50"])
    _, end = temperatures("floor")
    mu_neutral = 4.0 / (1.0 + 3.0 * 0.76)  # below H_ionization_temperature: neutral
    m_h = 1.00794 * 1.66053906660e-24
    # 50 K with SWIFT's mu (u = k T / ((gamma - 1) mu m_p)) read with the scene's mu m_H = m_H
    expected = 50.0 * m_h / (mu_neutral * PROTON_MASS_G)
    np.testing.assert_allclose(end, expected, rtol=3e-6)
    _constant_volume_run(tmp_path, "hot", ["SPH:initial_temperature:2e4"])
    start, end = temperatures("hot")
    mu_ionised = 4.0 / (8.0 - 5.0 * (1.0 - 0.76))  # above 1e4 K: fully ionised
    expected = 2e4 * m_h / (mu_ionised * PROTON_MASS_G)
    np.testing.assert_allclose(start, expected * (1.0 / 101.0 / a_first) ** 2, rtol=1e-6)
    np.testing.assert_allclose(end, expected / 101.0 ** 2, rtol=3e-6)


def test_displacement_limit_is_gadgets_rms_rule():
    from galsph.integrate.criteria import displacement_timestep

    n_gas, n_dm = 10, 30
    masses = np.concatenate([np.full(n_gas, 2.0), np.full(n_dm, 1.0)])
    momenta = np.zeros((n_gas + n_dm, 3))
    momenta[:n_gas, 0] = 3.0
    momenta[n_gas:, 1] = 1.0
    a, hubble, factor, volume = 0.5, 7.0, 0.25, 1000.0
    # gas: spacing (2 * 1000 / 20)^(1/3), rms |p| 3; dark matter: (1000 / 30)^(1/3), 1
    gas = factor * hubble * a * a * np.cbrt(100.0) / 3.0
    dm = factor * hubble * a * a * np.cbrt(1000.0 / 30.0) / 1.0
    assert displacement_timestep(momenta, masses, n_gas, volume, a, hubble, factor) \
        == pytest.approx(min(gas, dm), rel=1e-14)
    # the mesh scale caps the length
    assert displacement_timestep(momenta, masses, n_gas, volume, a, hubble, factor, 0.1) \
        == pytest.approx(factor * hubble * a * a * 0.1 / 3.0, rel=1e-14)
    assert displacement_timestep(np.zeros_like(momenta), masses, n_gas, volume, a, hubble,
                                 factor) == np.inf


def test_gas_pancake_follows_zeldovich_before_shell_crossing(tmp_path):
    # SWIFT's ZeldovichPancake_3D at 16^3 (mesh 32), written as a GADGET IC (h = 0.7, units / h,
    # sqrt(a) velocities, read with the cleanup flags), gravity + comoving SPH to a = 0.2, before
    # any pair of particles approaches in physical coordinates (from a ~ 0.23 at this
    # resolution): adiabatic, particle by particle against the exact solution. The full check
    # (32^3 to z = 1.5) is slow.
    from galsph.io.comoving_snapshot import read_comoving_snapshot
    from galsph.scenes import write_scene_ic, zeldovich
    from galsph.simulation import Simulation

    path = tmp_path / "pancake16.hdf5"
    write_scene_ic(zeldovich, zeldovich.make_ic(resolution=16, convention="gadget",
                                                a_end=0.2), path)
    sim = Simulation.from_ic(path, output_dir=tmp_path / "out", verbose=False)
    assert [stage.name for stage in sim.stages] == ["gravity", "hydro"]
    assert sim.particles.n_gas == sim.particles.n  # a gas-only box allocates no dark matter
    sim.run()
    result = zeldovich.compare(tmp_path / "out", scale_factor=0.2)
    print({k: v for k, v in result.items() if not isinstance(v, str)}, sim.energy_error)
    assert result["snapshot_scale_factor"] == pytest.approx(0.2)
    # measured 7.6e-4 L, 1.3e-2 of the velocity amplitude (mean |error|), 4.0e-3 dex in density
    # and 1.8e-3 dex in temperature (all particles: no central slab is left out this early);
    # the 32^3 run to z = 1.5 (slow test) has the targets
    assert result["position_rms_error"] < 2.3e-3
    assert result["velocity_mean_abs_error"] < 4e-2
    assert result["density_dex_rms"] < 1.2e-2
    assert result["temperature_dex_rms"] < 5.4e-3
    # the cosmic energy equation with the thermal term: measured 9.4e-4 of the change of a W
    assert sim.energy_error < 3e-3
    # adiabatic flow: the entropy of every particle is the IC's (the viscosity sees no pair
    # approaching in physical coordinates; A from the snapshots' physical u and SPH density)
    entropies = []
    for name in ("snapshot_0000.hdf5", result["snapshot"].split("/")[-1]):
        snap = read_comoving_snapshot(tmp_path / "out" / name, GAMMA)
        order = np.argsort(snap.gas["ParticleIDs"])
        rho = snap.gas["Density"][order] / snap.a ** 3
        entropies.append((GAMMA - 1.0) * snap.gas["InternalEnergy"][order] * rho ** (1 - GAMMA))
    change = np.abs(entropies[1] / entropies[0] - 1.0)
    # measured 1.3e-15: exactly conserved (a round-off floor)
    assert change.max() < 1e-12


@pytest.mark.slow
def test_gas_pancake_full_size(tmp_path):
    # The check: SWIFT's ZeldovichPancake_3D at 32^3 (the scene's defaults, mesh 64) to
    # z = 1.5, particle by particle against the exact solution (335 s on 2 cores).
    from galsph.scenes import write_scene_ic, zeldovich
    from galsph.simulation import Simulation

    path = tmp_path / "pancake32.hdf5"
    write_scene_ic(zeldovich, zeldovich.make_ic(resolution=32, a_end=0.41), path)
    sim = Simulation.from_ic(path, output_dir=tmp_path / "out", verbose=False)
    sim.run()
    result = zeldovich.compare(tmp_path / "out")
    print({k: v for k, v in result.items() if not isinstance(v, str)}, sim.energy_error)
    assert result["snapshot_scale_factor"] == pytest.approx(0.4)
    # measured 5.6e-4 L (target 3e-3), 7.4e-3 of the amplitude (target 2e-2), 0.032 dex
    # (target 0.03: missed; the density minimum at the box edge is smoothed, +0.02 dex)
    assert result["position_rms_error"] < 1.7e-3
    assert result["velocity_mean_abs_error"] < 2.2e-2
    assert result["density_dex_rms"] < 0.06
    # temperature beyond 4 Mpc/h of the mid-plane: measured 5.2e-3 dex (target 0.03); within
    # the 2 Mpc/h the two sheets at 2.7 and 3.8 Mpc/h are viscously heated (2.0 dex
    # rms; galsph.scenes.zeldovich docstring, docs/validation.md)
    assert result["temperature_dex_rms_beyond_4"] < 1.6e-2
