"""SPH density and force passes against an independent O(N^2) numpy pair sum, plus lattice,
conservation and active-subset checks."""

import numpy as np
import pytest

from galsph.sph import KERNELS, balsara_factor, compute_density, compute_hydro_forces
from galsph.sph.density import GRAD_H_DENOMINATOR_MIN
from galsph.tree import build_tree

GAMMA = 5.0 / 3.0
BOX = np.array([1.0, 0.8, 0.6])  # non-cubic periodic box


# ---------------------------------------------------------------- independent brute force
def _w_and_dw(name, q):
    """Closed-form w(q) and w'(q) (Dehnen & Aly 2012 Table 1), 0 for q >= 1."""
    inside = q < 1.0
    q = np.where(inside, q, 0.0)
    t = np.where(inside, 1.0 - q, 0.0)
    if name == "cubic_spline":
        w = np.where(q <= 0.5, 8 / np.pi * (1 - 6 * q**2 + 6 * q**3), 16 / np.pi * t**3)
        dw = np.where(q <= 0.5, 8 / np.pi * (-12 * q + 18 * q**2), -48 / np.pi * t**2)
    elif name == "wendland_c2":
        w = 21 / (2 * np.pi) * t**4 * (1 + 4 * q)
        dw = 21 / (2 * np.pi) * (-20 * q) * t**3
    elif name == "wendland_c4":
        w = 495 / (32 * np.pi) * t**6 * (1 + 6 * q + 35 / 3 * q**2)
        dw = 495 / (32 * np.pi) * (-56 / 3) * q * t**5 * (1 + 5 * q)
    else:
        w = 1365 / (64 * np.pi) * t**8 * (1 + 8 * q + 25 * q**2 + 32 * q**3)
        dw = 1365 / (64 * np.pi) * (-22) * q * t**7 * (1 + 7 * q + 16 * q**2)
    return np.where(inside, w, 0.0), np.where(inside, dw, 0.0)


def _separations(x, box):
    """r_ij = x_i - x_j (minimum image if box is not None), shape (n, n, 3)."""
    d = x[:, None, :] - x[None, :, :]
    if box is not None:
        d -= box * np.round(d / box)
    return d


def brute_density(name, x, v, m, h, box):
    """rho, f, div v, |curl v|, neighbour count of every gas particle at the given h."""
    d = _separations(x, box)
    r = np.sqrt((d**2).sum(-1))
    q = r / h[:, None]
    w, dw = _w_and_dw(name, q)
    rho = (m[None, :] * w).sum(1) / h**3
    drho_dh = -(m[None, :] * (3 * w + q * dw)).sum(1) / h**4
    # the grad-h factor with the module's guard: its divisor is at least GRAD_H_DENOMINATOR_MIN
    # (it binds in the clump's outskirts for the Wendland kernels, whose f would reach ~17)
    f = 1.0 / np.maximum(1.0 + h / (3 * rho) * drho_dh, GRAD_H_DENOMINATOR_MIN)
    with np.errstate(invalid="ignore", divide="ignore"):
        grad = np.where(r[..., None] > 0, d / r[..., None], 0.0) * (dw / h[:, None] ** 4)[..., None]
    dv = v[:, None, :] - v[None, :, :]
    div = -f / rho * (m[None, :] * (dv * grad).sum(-1)).sum(1)
    curl = f / rho * np.linalg.norm((m[None, :, None] * np.cross(dv, grad)).sum(1), axis=1)
    return rho, f, div, curl, (q < 1).sum(1)


def pair_geometry(name, x, h, box):
    """The pair arrays every brute-force force sum needs: neighbour mask (0 < r < max(h_i,
    h_j)), dW/dr at h_i and at h_j, and the unit vectors r_ij / r."""
    d = _separations(x, box)
    r = np.sqrt((d**2).sum(-1))
    np.fill_diagonal(r, np.inf)
    neighbour = r < np.maximum(h[:, None], h[None, :])
    _, dw_i = _w_and_dw(name, r / h[:, None])
    _, dw_j = _w_and_dw(name, r / h[None, :])
    return neighbour, dw_i / h[:, None] ** 4, dw_j / h[None, :] ** 4, d / r[..., None]


def brute_forces(name, x, v, m, h, rho, f, pressure, c, balsara, alpha, box):
    """Acceleration and dA/dt of every gas particle (DESIGN §2.3 written out directly)."""
    neighbour, dw_i, dw_j, unit = pair_geometry(name, x, h, box)
    dv = v[:, None, :] - v[None, :, :]
    w_ij = (dv * unit).sum(-1)
    v_sig = c[:, None] + c[None, :] - 3 * w_ij
    rho_bar = 0.5 * (rho[:, None] + rho[None, :])
    pi_ij = np.where(w_ij < 0, -0.5 * alpha * v_sig * w_ij / rho_bar, 0.0)
    pi_ij *= 0.5 * (balsara[:, None] + balsara[None, :])
    dw_bar = 0.5 * (dw_i + dw_j)
    coeff = (f * pressure / rho**2)[:, None] * dw_i + (f * pressure / rho**2)[None, :] * dw_j
    coeff = np.where(neighbour, coeff + pi_ij * dw_bar, 0.0)
    acc = -(m[None, :, None] * coeff[..., None] * unit).sum(1)
    heating = np.where(neighbour, m[None, :] * pi_ij * w_ij * dw_bar, 0.0).sum(1)
    dadt = 0.5 * (GAMMA - 1) / rho ** (GAMMA - 1) * heating
    vsig_max = np.where(neighbour, c[:, None] + c[None, :] - 3 * np.minimum(w_ij, 0), 0).max(1)
    return acc, dadt, vsig_max, int(neighbour.sum())


# ---------------------------------------------------------------- particle sets
def clumpy_set(periodic, seed=3, n_clump=600, n_background=600, n_dm=300):
    """Dense Gaussian clump + sparse background gas (gas first), then dark matter."""
    rng = np.random.default_rng(seed)
    centre = np.array([0.93, 0.05, 0.25]) if periodic else np.array([0.5, 0.35, 0.25])
    clump = centre + 0.04 * rng.standard_normal((n_clump, 3))
    background = rng.random((n_background, 3)) * BOX
    dm = rng.random((n_dm, 3)) * BOX
    x = np.concatenate([clump, background, dm])
    if periodic:
        x = np.mod(x, BOX)
    n_gas = n_clump + n_background
    m = np.concatenate([rng.uniform(0.5, 1.5, n_gas) / n_gas, np.full(n_dm, 3.0 / n_gas)])
    # Converging flow plus noise and a rotation, so viscosity and curl are non-trivial.
    v = -(x - x.mean(0)) + np.cross([0.0, 0.0, 2.0], x - x.mean(0))
    v += 0.3 * rng.standard_normal(x.shape)
    return x, v, m, n_gas


def _setup(periodic, kernel="cubic_spline", neighbours=48, h_tolerance=1e-6):
    x, v, m, n_gas = clumpy_set(periodic)
    box = BOX if periodic else None
    tree = build_tree(x, m, 0.01)
    dens = compute_density(tree, x, v, m, np.full(n_gas, 0.05), np.arange(n_gas), n_gas,
                           KERNELS[kernel].id, neighbours, h_tolerance=h_tolerance,
                           box_size=box)
    return x, v, m, n_gas, box, tree, dens


def _hydro_inputs(dens, n_gas, seed=5):
    rng = np.random.default_rng(seed)
    entropy = rng.uniform(0.5, 2.0, n_gas)
    pressure = entropy * dens.density**GAMMA
    c = np.sqrt(GAMMA * pressure / dens.density)
    balsara = balsara_factor(dens.div_v, dens.curl_v, c, dens.smoothing_length)
    return pressure, c, balsara


def _close(actual, expected, rtol=1e-10):
    """Relative agreement, with the scale of the whole array as floor for near-zero entries.

    The tree passes and the brute force add the same pair terms in other orders, so they agree
    to round-off (measured <= 3.2e-15 of the array's scale for density, f, div v and curl v,
    <= 7.5e-16 for the forces): rtol is a round-off floor, not 3x a physics error."""
    np.testing.assert_allclose(actual, expected, rtol=rtol,
                               atol=rtol * np.abs(expected).max())


# ---------------------------------------------------------------- tests
# Largest |rho - 1| and |f - 1| on the 12^3 periodic lattice at each kernel's default
# neighbour number (measured): the E0 error of a lattice, smaller for the smoother kernels.
LATTICE_DEVIATION = {"cubic_spline": (4.0e-3, 1.0e-2), "wendland_c2": (3.7e-3, 7.6e-3),
                     "wendland_c4": (6.1e-4, 1.2e-3), "wendland_c6": (1.6e-4, 4.3e-4)}


@pytest.mark.parametrize("name", sorted(KERNELS))
def test_lattice_density(name):
    kernel = KERNELS[name]
    cells = 12
    g = (np.arange(cells) + 0.5) / cells
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    n = x.shape[0]
    m = np.full(n, 1.0 / n)
    tree = build_tree(x, m, 0.01)
    guess = np.full(n, 2.0 / cells)
    res = compute_density(tree, x, np.zeros((n, 3)), m, guess, np.arange(n), n, kernel.id,
                          kernel.default_neighbours, box_size=1.0)
    assert res.converged.all()
    density_deviation, grad_h_deviation = LATTICE_DEVIATION[name]
    np.testing.assert_allclose(res.density, 1.0, rtol=2 * density_deviation)
    mass_ratio = 4 * np.pi / 3 * res.smoothing_length**3 * res.density / (
        kernel.default_neighbours * m)
    # the iteration's contract (h_tolerance 1e-4 in h), not a measurement: on the lattice it
    # converges much further (measured <= 7e-13)
    assert np.all(np.abs(np.cbrt(mass_ratio) - 1) < 1e-4)
    np.testing.assert_allclose(res.grad_h, 1.0, atol=2 * grad_h_deviation)


@pytest.mark.parametrize("periodic", [False, True])
@pytest.mark.parametrize("name", sorted(KERNELS))
def test_density_matches_brute_force(name, periodic):
    x, v, m, n_gas, box, tree, dens = _setup(periodic, name, neighbours=40, h_tolerance=1e-4)
    assert dens.converged.all()
    h = dens.smoothing_length
    rho, f, div, curl, count = brute_density(name, x[:n_gas], v[:n_gas], m[:n_gas], h, box)
    _close(dens.density, rho)
    _close(dens.grad_h, f)
    _close(dens.div_v, div)
    _close(dens.curl_v, curl)
    np.testing.assert_array_equal(dens.n_neighbours, count)
    # kernel-mass condition (4 pi / 3) h^3 rho = N m to the tolerance in h: the Newton
    # correction dh = -F / F' at the returned h, F = h^3 rho - 3 N m / (4 pi),
    # F' = 3 h^2 rho / f, is below 1e-4 h (the h_tolerance asked for; measured <= 2.7e-8)
    residual = h**3 * rho - 3 * 40 * m[:n_gas] / (4 * np.pi)
    correction = residual * f / (3 * h**3 * rho)
    assert np.all(np.abs(correction) < 1e-4)
    assert f.max() > 1.2 * f.min()  # a strongly non-uniform set (measured f ratio 8.7-15)


@pytest.mark.parametrize("periodic", [False, True])
def test_forces_match_brute_force(periodic):
    x, v, m, n_gas, box, tree, dens = _setup(periodic)
    pressure, c, balsara = _hydro_inputs(dens, n_gas)
    alpha = 0.8
    res = compute_hydro_forces(tree, x, v, m, dens.smoothing_length, dens.density,
                               dens.grad_h, pressure, c, balsara, np.arange(n_gas), n_gas,
                               KERNELS["cubic_spline"].id, alpha, GAMMA, box_size=box)
    acc, dadt, vsig, pairs = brute_forces("cubic_spline", x[:n_gas], v[:n_gas], m[:n_gas],
                                          dens.smoothing_length, dens.density, dens.grad_h,
                                          pressure, c, balsara, alpha, box)
    _close(res.acceleration, acc)
    _close(res.entropy_rate, dadt)
    _close(res.max_signal_velocity, vsig, rtol=1e-12)
    assert res.pair_count == pairs
    assert np.count_nonzero(dadt > 0) > n_gas // 2  # viscosity is really on


def test_momentum_conservation_and_entropy_increase():
    x, v, m, n_gas, box, tree, dens = _setup(True)
    pressure, c, balsara = _hydro_inputs(dens, n_gas)
    res = compute_hydro_forces(tree, x, v, m, dens.smoothing_length, dens.density,
                               dens.grad_h, pressure, c, balsara, np.arange(n_gas), n_gas,
                               KERNELS["cubic_spline"].id, 1.0, GAMMA, box_size=box)
    mg = m[:n_gas, None]
    total = np.abs((mg * res.acceleration).sum(0))
    # antisymmetric pair forces: round-off only (measured 4.3e-17); a round-off floor
    assert np.all(total <= 1e-12 * np.abs(mg * res.acceleration).sum(0))
    assert np.all(res.entropy_rate >= 0.0)


@pytest.mark.parametrize("periodic", [False, True])
def test_energy_conservation_without_viscosity(periodic):
    # grad-h SPH: sum m v.a + sum m du/dt = 0 with du/dt = (P/rho^2) drho/dt
    # = -(P/rho) div v (div v includes f, so drho/dt = -rho div v exactly).
    x, v, m, n_gas, box, tree, dens = _setup(periodic, h_tolerance=1e-8)
    pressure, c, balsara = _hydro_inputs(dens, n_gas)
    res = compute_hydro_forces(tree, x, v, m, dens.smoothing_length, dens.density,
                               dens.grad_h, pressure, c, balsara, np.arange(n_gas), n_gas,
                               KERNELS["cubic_spline"].id, 0.0, GAMMA, box_size=box)
    assert np.all(res.entropy_rate == 0.0)
    mg = m[:n_gas]
    kinetic_power = mg * (v[:n_gas] * res.acceleration).sum(1)
    thermal_power = mg * (-(pressure / dens.density) * dens.div_v)
    balance = kinetic_power.sum() + thermal_power.sum()
    # an identity of the grad-h equations: round-off only (measured 0 and 2.3e-17)
    assert abs(balance) <= 1e-12 * np.abs(kinetic_power).sum()


def test_active_subset_matches_all_active():
    x, v, m, n_gas, box, tree, dens = _setup(True)
    pressure, c, balsara = _hydro_inputs(dens, n_gas)
    rng = np.random.default_rng(11)
    active = np.sort(rng.choice(n_gas, n_gas // 3, replace=False))
    sub = compute_density(tree, x, v, m, np.full(n_gas, 0.05), active, n_gas,
                          KERNELS["cubic_spline"].id, 48, h_tolerance=1e-6, box_size=box)
    for field in sub._fields:
        np.testing.assert_array_equal(getattr(sub, field), getattr(dens, field)[active])
    args = (dens.smoothing_length, dens.density, dens.grad_h, pressure, c, balsara)
    full = compute_hydro_forces(tree, x, v, m, *args, np.arange(n_gas), n_gas, 0, 0.8, GAMMA,
                                box_size=box)
    part = compute_hydro_forces(tree, x, v, m, *args, active, n_gas, 0, 0.8, GAMMA,
                                box_size=box)
    np.testing.assert_array_equal(part.acceleration, full.acceleration[active])
    np.testing.assert_array_equal(part.entropy_rate, full.entropy_rate[active])
    np.testing.assert_array_equal(part.max_signal_velocity, full.max_signal_velocity[active])


@pytest.mark.parametrize("name", ["cubic_spline", "wendland_c4"])
def test_active_subset_with_scattered_guesses(name):
    """Scattered h guesses (5 %) on a perturbed periodic lattice: a target whose Newton step
    converges just beyond its group's search radius must not take one more step in a group
    whose radius is smaller (an active subset) than in the all-active call. Before the fix,
    one particle of 8000 (Wendland C4) differed by 4e-12 in h between the two calls."""
    rng = np.random.default_rng(1)
    n_side = 20
    g = (np.arange(n_side) + 0.5) / n_side
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    x = np.mod(x + (rng.random(x.shape) - 0.5) * 0.2 / n_side, 1.0)
    v = 0.1 * rng.standard_normal(x.shape)
    n = x.shape[0]
    m = np.full(n, 1.0 / n)
    kernel = KERNELS[name]
    n_ngb = kernel.default_neighbours
    tree = build_tree(x, m, 0.01)
    guess = np.cbrt(3 * n_ngb / (4 * np.pi * n)) * (1 + 0.05 * rng.standard_normal(n))
    for seed in range(3):
        full = compute_density(tree, x, v, m, guess, np.arange(n), n, kernel.id, n_ngb,
                               box_size=1.0)
        active = np.sort(np.random.default_rng(seed).choice(n, n // 7, replace=False))
        sub = compute_density(tree, x, v, m, guess, active, n, kernel.id, n_ngb, box_size=1.0)
        for field in sub._fields:
            np.testing.assert_array_equal(getattr(sub, field), getattr(full, field)[active])


def test_h_bounds_hold_particles_at_the_bound():
    x, v, m, n_gas = clumpy_set(False)
    tree = build_tree(x, m, 0.01)
    args = (tree, x, v, m, np.full(n_gas, 0.05), np.arange(n_gas), n_gas, 0, 48)
    free = compute_density(*args)
    res = compute_density(*args, h_max=0.08)
    # the sparse background needs h > 0.08 (590 of its 600, and 27 of the clump's outskirts):
    # held at the bound with no grad-h term (f = 1, the contract of galsph.sph.density)
    needs_more = free.smoothing_length > 0.08
    assert needs_more[600:].sum() > 500
    assert res.converged.all()
    assert np.all(res.smoothing_length[needs_more] == 0.08)
    assert np.all(res.grad_h[needs_more] == 1.0)
    # below the bound the same density to the iteration's tolerance (1e-4 in h, so 3e-4 in rho:
    # a contract, not a measurement; the bracket at the bound changes the Newton path by ~1e-11)
    np.testing.assert_allclose(res.density[~needs_more], free.density[~needs_more], rtol=3e-4)


def test_bad_input_is_an_error():
    x, v, m, n_gas = clumpy_set(True)
    tree = build_tree(x, m, 0.01)
    with pytest.raises(ValueError, match="gas indices"):
        compute_density(tree, x, v, m, np.full(n_gas, 0.05), np.array([0, n_gas]), n_gas, 0,
                        48)
    with pytest.raises(ValueError, match="wrapped"):
        compute_density(tree, x, v, m, np.full(n_gas, 0.05), np.arange(n_gas), n_gas, 0, 48,
                        box_size=0.3)


def test_periodic_h_beyond_half_box_is_flagged():
    g = (np.arange(4) + 0.5) / 4  # 64 particles: N_ngb = 48 needs h > L/2
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    m = np.full(64, 1 / 64)
    res = compute_density(build_tree(x, m, 0.01), x, np.zeros_like(x), m, np.full(64, 0.3),
                          np.arange(64), 64, 0, 48, box_size=1.0)
    assert not res.converged.any()
