"""Artificial conduction (Price 2008): the pair sum against an independent O(N^2) numpy sum,
exact conservation of the thermal energy it moves, and its effect in a run (a contact's
entropy jump is smoothed only where a pressure difference drives it)."""

import numpy as np
import pytest

from galsph.sph import KERNELS, balsara_factor, compute_density, compute_hydro_forces
from galsph.tree import build_tree
from test_sph import _close, _separations, clumpy_set, pair_geometry

GAMMA = 5.0 / 3.0
BOX = np.array([1.0, 0.8, 0.6])


def brute_conduction(x, m, h, rho, u, pressure, alpha, box):
    """du_i/dt = sum_j m_j alpha v_u (u_i - u_j) / rhobar_ij dWbar/dr (sph.forces docstring)."""
    neighbour, dw_i, dw_j, _ = pair_geometry("cubic_spline", x, h, box)
    dw_bar = 0.5 * (dw_i + dw_j)
    rho_ij = 0.5 * (rho[:, None] + rho[None, :])
    v_u = np.sqrt(np.abs(pressure[:, None] - pressure[None, :]) / rho_ij)
    term = m[None, :] * alpha * v_u * (u[:, None] - u[None, :]) / rho_ij * dw_bar
    return np.where(neighbour, term, 0.0).sum(1)


def _state(periodic):
    x, v, m, n_gas = clumpy_set(periodic)
    box = BOX if periodic else None
    tree = build_tree(x, m, 0.01)
    dens = compute_density(tree, x, v, m, np.full(n_gas, 0.05), np.arange(n_gas), n_gas,
                           KERNELS["cubic_spline"].id, 48, box_size=box)
    entropy = np.random.default_rng(2).uniform(0.5, 2.0, n_gas)
    pressure = entropy * dens.density ** GAMMA
    u = entropy * dens.density ** (GAMMA - 1) / (GAMMA - 1)
    c = np.sqrt(GAMMA * pressure / dens.density)
    balsara = balsara_factor(dens.div_v, dens.curl_v, c, dens.smoothing_length)
    return x, v, m, n_gas, box, tree, dens, pressure, u, c, balsara


def _forces(state, alpha_c, viscosity=0.0):
    x, v, m, n_gas, box, tree, dens, pressure, u, c, balsara = state
    return compute_hydro_forces(tree, x, v, m, dens.smoothing_length, dens.density,
                                dens.grad_h, pressure, c, balsara, np.arange(n_gas), n_gas,
                                KERNELS["cubic_spline"].id, viscosity, GAMMA, box_size=box,
                                conduction_alpha=alpha_c, internal_energy=u)


@pytest.mark.parametrize("periodic", [False, True])
def test_conduction_matches_brute_force_and_conserves_energy(periodic):
    state = _state(periodic)
    x, v, m, n_gas, box, tree, dens, pressure, u, c, balsara = state
    res = _forces(state, 1.0)
    du_dt = res.entropy_rate * dens.density ** (GAMMA - 1) / (GAMMA - 1)
    _close(du_dt, brute_conduction(x[:n_gas], m[:n_gas], dens.smoothing_length, dens.density,
                                   u, pressure, 1.0, box))
    # antisymmetric: the thermal energy moved sums to zero (round-off floor)
    flux = m[:n_gas] * du_dt
    assert abs(flux.sum()) <= 1e-12 * np.abs(flux).sum()
    # the coefficient scales it linearly, and off is off
    _close(_forces(state, 0.5).entropy_rate, 0.5 * res.entropy_rate)
    assert np.all(_forces(state, 0.0).entropy_rate == 0.0)
    # it leaves the accelerations alone
    np.testing.assert_array_equal(res.acceleration, _forces(state, 0.0).acceleration)


def test_conduction_adds_to_the_viscous_entropy_rate():
    state = _state(True)
    both = _forces(state, 1.0, viscosity=0.8)
    _close(both.entropy_rate, _forces(state, 1.0).entropy_rate
           + _forces(state, 0.0, viscosity=0.8).entropy_rate)


# --- SPHENIX's conduction (Borrow et al. 2022; galsph.sph.conduction) ---------------------

def brute_sphenix(x, v, m, h, rho, f, u, pressure, alpha_d, alpha_v, box):
    """du_i/dt, lap u_i and max_j alpha_V,j of the SPHENIX form (sph.forces docstring)."""
    neighbour, dw_i, dw_j, unit = pair_geometry("cubic_spline", x, h, box)
    w_ij = ((v[:, None, :] - v[None, :, :]) * unit).sum(-1)
    rho_ij = 0.5 * (rho[:, None] + rho[None, :])
    v_u = np.sqrt(np.abs(pressure[:, None] - pressure[None, :]) / rho_ij)
    alpha_ij = ((pressure * alpha_d)[:, None] + (pressure * alpha_d)[None, :]) \
        / (pressure[:, None] + pressure[None, :])
    v_d = 0.5 * alpha_ij * (v_u + np.abs(w_ij))
    du = u[:, None] - u[None, :]
    gradient = (f / rho)[:, None] * dw_i + (f / rho)[None, :] * dw_j
    du_dt = np.where(neighbour, m[None, :] * v_d * du * gradient, 0.0).sum(1)
    r = np.sqrt((_separations(x, box) ** 2).sum(-1))
    np.fill_diagonal(r, np.inf)
    laplacian = np.where(neighbour, 2 * m[None, :] * du / rho[None, :] * dw_i / r, 0.0).sum(1)
    alpha_max = np.where(neighbour, alpha_v[None, :], 0.0).max(1)
    return du_dt, laplacian, alpha_max


def _sphenix(state, alpha_d, alpha_v):
    x, v, m, n_gas, box, tree, dens, pressure, u, c, balsara = state
    return compute_hydro_forces(tree, x, v, m, dens.smoothing_length, dens.density,
                                dens.grad_h, pressure, c, balsara, np.arange(n_gas), n_gas,
                                KERNELS["cubic_spline"].id, 0.0, GAMMA, box_size=box,
                                internal_energy=u, diffusion_alphas=alpha_d,
                                viscosity_alphas=alpha_v)


@pytest.mark.parametrize("periodic", [False, True])
def test_sphenix_conduction_matches_brute_force_and_conserves_energy(periodic):
    state = _state(periodic)
    x, v, m, n_gas, box, tree, dens, pressure, u, c, balsara = state
    rng = np.random.default_rng(5)
    alpha_d = rng.uniform(0.0, 1.0, n_gas)
    alpha_v = rng.uniform(0.0, 2.0, n_gas)
    res = _sphenix(state, alpha_d, alpha_v)
    du_dt = res.entropy_rate * dens.density ** (GAMMA - 1) / (GAMMA - 1)
    want_du, want_lap, want_alpha = brute_sphenix(
        x[:n_gas], v[:n_gas], m[:n_gas], dens.smoothing_length, dens.density, dens.grad_h, u,
        pressure, alpha_d, alpha_v, box)
    _close(du_dt, want_du)
    _close(res.energy_laplacian, want_lap)
    np.testing.assert_array_equal(res.neighbour_viscosity_max, want_alpha)
    flux = m[:n_gas] * du_dt
    assert abs(flux.sum()) <= 1e-12 * np.abs(flux).sum()
    # the pair coefficient is linear in alpha_D, and alpha_D = 0 conducts nothing
    _close(_sphenix(state, 0.5 * alpha_d, alpha_v).entropy_rate, 0.5 * res.entropy_rate)
    assert np.all(_sphenix(state, 0.0 * alpha_d, alpha_v).entropy_rate == 0.0)


def test_sphenix_laplacian_of_a_quadratic_field():
    """lap u of u = |x - x0|^2 on a lattice is 6 (Brookshaw 1985's estimate is exact for a
    quadratic field on a symmetric lattice, up to the kernel sum's discreteness)."""
    n = 12
    grid = (np.arange(n) + 0.5) / n
    x = np.stack(np.meshgrid(grid, grid, grid, indexing="ij"), -1).reshape(-1, 3)
    m = np.full(len(x), 1.0 / len(x))
    v = np.zeros_like(x)
    tree = build_tree(x, m, 0.01)
    dens = compute_density(tree, x, v, m, np.full(len(x), 0.2), np.arange(len(x)), len(x),
                           KERNELS["cubic_spline"].id, 48)
    u = 1.0 + ((x - 0.5) ** 2).sum(1)
    pressure = (GAMMA - 1) * dens.density * u
    c = np.sqrt(GAMMA * pressure / dens.density)
    res = compute_hydro_forces(tree, x, v, m, dens.smoothing_length, dens.density,
                               dens.grad_h, pressure, c, np.zeros(len(x)), np.arange(len(x)),
                               len(x), KERNELS["cubic_spline"].id, 0.0, GAMMA,
                               internal_energy=u, diffusion_alphas=np.zeros(len(x)),
                               viscosity_alphas=np.zeros(len(x)))
    inner = np.all(np.abs(x - 0.5) < 0.5 - dens.smoothing_length.max(), axis=1)
    assert inner.sum() > 20
    np.testing.assert_allclose(res.energy_laplacian[inner], 6.0, rtol=0.03)  # measured 0.0099


def test_sphenix_alpha_update_by_hand():
    """One forward-Euler step of d alpha_D/dt = beta H lap u / sqrt(u) - (alpha_D - alpha_min)
    v_sig / H, then the clip to [alpha_min, alpha_max (1 - max_j alpha_V,j / alpha_V,max)]."""
    from galsph.sph.conduction import update_diffusion_alpha

    alpha = np.array([0.2, 0.2, 0.2, 0.9, 0.5])
    laplacian = np.array([4.0, -400.0, 4.0, 4.0, 0.0])
    energy = np.full(5, 4.0)
    support = np.full(5, 0.1)
    v_sig = np.full(5, 2.0)
    neighbour_alpha = np.array([0.0, 0.0, 1.8, 0.0, 0.0])
    dt = np.array([0.01, 0.01, 0.01, 0.01, 0.0])
    update_diffusion_alpha(alpha, np.arange(5), laplacian, energy, support, v_sig,
                           neighbour_alpha, dt, 1.0, 0.05, 1.0, 2.0)
    # rate = 1 * 0.1 * 4 / 2 - (0.2 - 0.05) * 2 / 0.1 = 0.2 - 3.0 = -2.8: 0.2 - 0.028 = 0.172
    assert alpha[0] == pytest.approx(0.172, rel=1e-12)
    assert alpha[1] == 0.05  # 0.2 + 0.01 (-20 - 3) < alpha_min: clipped to it
    # the same step as [0], but a neighbour's viscosity alpha 1.8 caps it at 1 - 1.8 / 2
    assert alpha[2] == pytest.approx(0.1, rel=1e-12)
    # 0.9 + 0.01 (0.2 - 0.85 * 20) = 0.732, under the cap 1
    assert alpha[3] == pytest.approx(0.732, rel=1e-12)
    assert alpha[4] == 0.5  # dt = 0 (the first pass): unchanged
    alpha = np.array([0.9])
    update_diffusion_alpha(alpha, np.arange(1), np.zeros(1), np.ones(1), np.ones(1),
                           np.zeros(1), np.array([1.5]), np.zeros(1), 1.0, 0.0, 1.0, 2.0)
    assert alpha[0] == pytest.approx(0.25)  # the shock limiter: 1 - 1.5 / 2


def test_sphenix_conducts_at_the_contact_and_not_at_the_shock(tmp_path):
    """Sod tube at n = 16 (7200 particles) to t = 0.2, Cullen & Dehnen viscosity: SPHENIX's
    alpha_D is raised at the contact discontinuity and held at 0 at the shock by the viscosity
    limiter; its conduction lowers the contact's pressure blip (the switch changes the
    result). Measured: alpha_D 0.285 within 0.05 of the contact, 0.0 at the shock, 2.5e-4 in
    the undisturbed gas; the blip max |P / P* - 1| within 0.1 of the contact 0.123 off, 0.105
    sphenix (0.092 price2008)."""
    import h5py

    from galsph.analysis.profiles import snapshot_times
    from galsph.references.riemann import solve_riemann
    from galsph.scenes import sod, write_scene_ic
    from galsph.simulation import Simulation

    path = tmp_path / "sod.hdf5"
    write_scene_ic(sod, sod.make_ic(resolution=16), path)
    solution = solve_riemann(*sod.LEFT, *sod.RIGHT, sod.GAMMA)
    contact = sod.INTERFACES[1] + solution.u_star * sod.TIME_END
    shock = float(solution.shock_position(sod.TIME_END, sod.INTERFACES[1]))
    measured = {}
    for conduction in ("off", "sphenix"):
        out = tmp_path / conduction
        Simulation.from_ic(path, output_dir=out, verbose=False,
                           overrides=[f"SPH:conduction:{conduction}",
                                      "SPH:viscosity_switch:cullen_dehnen"]).run()
        with h5py.File(snapshot_times(out)[-1][1]) as handle:
            gas = {name: handle["PartType0"][name][...] for name in handle["PartType0"]}
        x, _ = sod.fold_tube(gas["Coordinates"][:, 0], gas["Velocities"][:, 0])
        pressure = (sod.GAMMA - 1) * gas["Density"] * gas["InternalEnergy"]
        measured[conduction] = np.abs(pressure[np.abs(x - contact) < 0.1]
                                      / solution.p_star - 1).max()
        if conduction == "sphenix":
            alpha = gas["DiffusionAlpha"]
            assert alpha[np.abs(x - contact) < 0.05].mean() > 0.1  # measured 0.285
            # measured 0.0: alpha_V reaches alpha_V,max at the shock, and the cap is 0
            assert alpha[np.abs(x - shock) < 0.05].mean() < 0.01
            assert alpha[x < 1.2].mean() < 1e-3  # measured 2.5e-4
        else:
            assert "DiffusionAlpha" not in gas
    assert measured["sphenix"] < 0.95 * measured["off"]  # measured 0.105 against 0.123


def test_sphenix_needs_the_cullen_dehnen_switch_and_checks_its_parameters():
    from galsph.config import ParameterError, default_parameters
    from galsph.sph.stage import HydroStage

    parameters = default_parameters()
    parameters["SPH"]["conduction"] = "sphenix"
    with pytest.raises(ParameterError, match="viscosity_switch cullen_dehnen"):
        HydroStage(parameters)
    parameters["SPH"]["viscosity_switch"] = "cullen_dehnen"
    stage = HydroStage(parameters)
    assert stage.diffusion_alpha == 0.0  # SWIFT's starting alpha_D
    parameters["SPH"]["diffusion_alpha_min"] = 2.0
    with pytest.raises(ParameterError, match="diffusion_alpha_min"):
        HydroStage(parameters)
    parameters["SPH"].update(conduction="price2008", diffusion_alpha_min=0.0)
    assert HydroStage(parameters).diffusion_alpha == 1.0  # Price (2008)'s coefficient
