"""Softened gravity: the spline kernel, tree vs direct summation, and the functional API."""

import numpy as np
import pytest
from scipy.integrate import quad

from galsph.config import PARAMETERS
from galsph.gravity import accelerations, potentials
from galsph.gravity.direct import direct_gravity, potential_energy
from galsph.gravity.softening import (SPLINE_SUPPORT_FACTOR, softened_force_factor,
                                      softened_potential)
from galsph.gravity.tree import tree_gravity
from galsph.scenes.plummer import sample_plummer
from galsph.sph.kernels import KERNELS
from galsph.tree import build_tree

N_PLUMMER = 10_000
EPSILON = 0.01


# --- softening kernel -------------------------------------------------------------------------

def test_potential_at_zero_is_plummer_equivalent():
    epsilon = 0.3
    # exact identity (W2(0) = -14/5); the tolerance is a round-off floor (measured 1.1e-16)
    assert softened_potential(0.0, 2.8 * epsilon) == pytest.approx(-1.0 / epsilon, rel=1e-14)


def test_kernel_is_newtonian_beyond_support_and_continuous_at_it():
    h = 0.7
    # Exact beyond h (the same expression); tolerances are round-off floors (measured 0, 1.1e-16)
    for r in (h, 1.3 * h, 10 * h):
        assert softened_potential(r, h) == pytest.approx(-1.0 / r, rel=1e-14)
        assert softened_force_factor(r, h) == pytest.approx(r ** -3, rel=1e-14)
    # Just inside h the spline pieces equal the Newtonian forms: the kernel mass outside r is
    # O((1 - r/h)^4) = 1e-36 here, so only round-off is left (measured 4.4e-16 and 1.6e-15)
    below = h * (1 - 1e-9)
    assert softened_potential(below, h) == pytest.approx(-1.0 / below, rel=5e-15)
    assert softened_force_factor(below, h) == pytest.approx(below ** -3, rel=5e-15)
    # Continuity of the two spline pieces at u = 1/2: the offset of 1e-12 in r moves them by
    # ~1e-12 (measured 6.8e-13 and 1.4e-12); a jump between the pieces would be O(1)
    assert softened_potential(0.5 * h * (1 - 1e-12), h) == pytest.approx(
        softened_potential(0.5 * h, h), rel=3e-12)
    assert softened_force_factor(0.5 * h * (1 - 1e-12), h) == pytest.approx(
        softened_force_factor(0.5 * h, h), rel=3e-12)


def test_force_is_minus_gradient_of_potential():
    h = 1.0
    step = 1e-6
    for r in np.linspace(0.01, 1.5, 40):
        derivative = (softened_potential(r + step, h) - softened_potential(r - step, h)) / (
            2 * step)
        # a = -G m f r_vec = -dphi/dr r_hat  =>  f r = dphi/dr; central difference of step 1e-6:
        # truncation ~1e-12, round-off ~1e-10 (measured 4.8e-10 at worst)
        assert softened_force_factor(r, h) * r == pytest.approx(derivative, rel=1.5e-9)


def test_zero_softening_is_newtonian_without_self_term():
    assert softened_potential(0.0, 0.0) == 0.0
    assert softened_force_factor(0.0, 0.0) == 0.0
    assert softened_potential(2.0, 0.0) == -0.5


# --- the softened potential is that of the kernel's density (Poisson) -------------------------

def spline_support_points(epsilon):
    """Radii 0.01 h .. 1.5 h (h = SPLINE_SUPPORT_FACTOR epsilon), away from the spline's joins
    at h / 2 and h (where W' jumps, so a finite difference across them is not a derivative)."""
    h = SPLINE_SUPPORT_FACTOR * epsilon
    u = np.linspace(0.01, 1.5, 300)
    u = u[(np.abs(u - 0.5) > 2e-3) & (np.abs(u - 1.0) > 2e-3)]
    return u * h, h


@pytest.mark.parametrize("epsilon", [0.01, 0.3])
def test_softened_potential_solves_poisson_for_the_kernel_density(epsilon):
    # del^2 phi = (1/r^2) d/dr (r^2 dphi/dr) = phi'' + 2 phi' / r = 4 pi W(r, h) per unit G m,
    # W the cubic-spline SPH kernel of support h = 2.8 epsilon (0 beyond h: phi = -1/r there),
    # by central differences of phi with step 1e-4 h (truncation ~1e-8, round-off ~1e-8)
    r, h = spline_support_points(epsilon)
    step = 1e-4 * h
    phi = np.vectorize(lambda x: softened_potential(x, h))
    centre, plus, minus = phi(r), phi(r + step), phi(r - step)
    laplacian = (plus - 2.0 * centre + minus) / step ** 2 + (plus - minus) / (step * r)
    density = 4.0 * np.pi * KERNELS["cubic_spline"].W(r, h)
    error = np.abs(laplacian - density) / density.max()
    print(f"epsilon {epsilon}: max |del^2 phi - 4 pi W| / (4 pi W(0)) = {error.max():.2e}")
    assert error.max() < 1e-7  # measured 3.1e-8 (both epsilon)


@pytest.mark.parametrize("epsilon", [0.01, 0.3])
def test_softened_force_encloses_the_kernel_mass(epsilon):
    # Gauss: |a| r^2 / (G m) = r^3 f(r) = M(<r) / m = int_0^r 4 pi s^2 W(s, h) ds (1 beyond h)
    r, h = spline_support_points(epsilon)
    kernel = KERNELS["cubic_spline"]
    enclosed = np.array([quad(lambda s: 4.0 * np.pi * s ** 2 * kernel.W(s, h), 0.0, min(x, h),
                              points=[0.5 * h] if x > 0.5 * h else None, epsabs=0.0,
                              epsrel=1e-13)[0] for x in r])
    from_force = r ** 3 * np.array([softened_force_factor(x, h) for x in r])
    error = np.abs(from_force - enclosed) / enclosed
    print(f"epsilon {epsilon}: max |r^3 f - M(<r)| / M(<r) = {error.max():.2e}")
    assert enclosed[-1] == pytest.approx(1.0, rel=1e-14)  # the kernel holds the unit mass
    # measured 6.0e-15 (epsilon 0.3) and 1.0e-14 (0.01): round-off of the polynomial and quadrature
    assert error.max() < 3e-14


# --- tree vs direct ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def plummer():
    positions, _, masses = sample_plummer(N_PLUMMER, seed=11)
    acc, pot = direct_gravity(positions, masses, EPSILON, 1.0)
    tree = build_tree(positions, masses, EPSILON, leaf_size=PARAMETERS["Gravity"]["leaf_size"][0])
    return positions, masses, acc, pot, tree


def relative_errors(acc, reference):
    return np.linalg.norm(acc - reference, axis=1) / np.linalg.norm(reference, axis=1)


def test_direct_summation_conserves_momentum(plummer):
    _, masses, acc, _, _ = plummer
    total = (masses[:, None] * acc).sum(axis=0)
    scale = (masses[:, None] * np.abs(acc)).sum()
    # antisymmetric pair sums: round-off only (measured 3.5e-17 of the scale; a pair counted
    # once would leave ~1e-4), so the bound is a round-off floor, not 3x the measurement
    assert np.all(np.abs(total) < 1e-15 * scale)


def test_default_accuracy(plummer):
    positions, masses, acc_direct, pot_direct, tree = plummer
    everyone = np.arange(positions.shape[0])
    acc, pot, counts = tree_gravity(tree, everyone, 1.0)
    errors = relative_errors(acc, acc_direct)
    assert np.sqrt(np.mean(errors ** 2)) <= 1e-3  # measured 5.7e-4 (theta 0.6)
    assert np.percentile(errors, 99) <= 5e-3  # measured 2.0e-3
    energy, energy_direct = 0.5 * np.sum(masses * pot), 0.5 * np.sum(masses * pot_direct)
    assert abs(energy / energy_direct - 1) <= 1.2e-5  # measured 4.3e-6
    assert counts["particle_interactions"] > 0 and counts["node_interactions"] > 0


def test_error_falls_as_theta_tightens(plummer):
    positions, _, acc_direct, _, tree = plummer
    everyone = np.arange(positions.shape[0])
    rms = [np.sqrt(np.mean(relative_errors(tree_gravity(tree, everyone, 1.0, theta=theta)[0],
                                           acc_direct) ** 2))
           for theta in (1.0, 0.8, 0.6, 0.4)]
    # measured 3.6e-3, 1.4e-3, 5.7e-4, 1.3e-4
    assert all(a > b for a, b in zip(rms, rms[1:]))
    assert rms[-1] < 3e-4


def test_relative_criterion_error_falls_with_alpha(plummer):
    positions, _, acc_direct, _, tree = plummer
    everyone = np.arange(positions.shape[0])
    acc_old = np.linalg.norm(acc_direct, axis=1)
    rms = [np.sqrt(np.mean(relative_errors(
        tree_gravity(tree, everyone, 1.0, opening="relative", alpha=alpha, acc_old=acc_old)[0],
        acc_direct) ** 2)) for alpha in (0.02, 0.005, 0.001)]
    # measured 9.5e-4, 3.1e-4, 9.1e-5
    assert all(a > b for a, b in zip(rms, rms[1:]))
    assert rms[1] < 9e-4


def test_relative_criterion_without_last_acceleration_takes_it_from_a_geometric_pass(plummer):
    # the first step of a run (GADGET-2): no |a_old|, or a zero in it, means one geometric
    # pass at theta gives |a|, then the relative pass; the same numbers as doing it by hand
    positions, masses = plummer[:2]
    tree = build_tree(positions, masses, np.full(masses.size, EPSILON))
    everyone = np.arange(masses.size)
    first, _, first_counts = tree_gravity(tree, everyone, 1.0, opening="geometric", theta=0.7)
    by_hand, pot_by_hand, counts = tree_gravity(
        tree, everyone, 1.0, opening="relative", alpha=0.004,
        acc_old=np.sqrt(np.einsum("ij,ij->i", first, first)))
    acc, pot, both = tree_gravity(tree, everyone, 1.0, opening="relative", theta=0.7,
                                  alpha=0.004)
    np.testing.assert_array_equal(acc, by_hand)
    np.testing.assert_array_equal(pot, pot_by_hand)
    assert both == {name: counts[name] + first_counts[name] for name in counts}
    some_zero = np.sqrt(np.einsum("ij,ij->i", first, first))
    some_zero[3] = 0.0
    np.testing.assert_array_equal(
        tree_gravity(tree, everyone, 1.0, opening="relative", theta=0.7, alpha=0.004,
                     acc_old=some_zero)[0], by_hand)


def test_active_subset_matches_full_computation(plummer):
    positions, _, _, _, tree = plummer
    everyone = np.arange(positions.shape[0])
    acc_all, pot_all, _ = tree_gravity(tree, everyone, 1.0)
    active = np.sort(np.random.default_rng(5).choice(everyone, 300, replace=False))
    acc, pot, _ = tree_gravity(tree, active, 1.0)
    # A group's interaction list depends on all its particles, not on which are active.
    np.testing.assert_array_equal(acc, acc_all[active])
    np.testing.assert_array_equal(pot, pot_all[active])
    acc_direct, _ = direct_gravity(positions, tree.masses[np.argsort(tree.order)], EPSILON, 1.0,
                                   targets=active)
    assert np.sqrt(np.mean(relative_errors(acc, acc_direct) ** 2)) <= 1e-3  # measured 5.5e-4


def _group_list(tree, lo, hi, theta=0.6):
    """The tree walk's interaction list of tree positions lo .. hi - 1 (as one group)."""
    from galsph.gravity import tree as tree_module
    records, links = tree_module._pack_nodes(tree)
    box = tree.positions[lo:hi]
    b0, b1 = box.min(axis=0), box.max(axis=0)
    pbuf, nbuf = np.empty((5, 8192)), np.empty((11, 8192))
    support = SPLINE_SUPPORT_FACTOR * tree.softening[lo:hi].max()
    n_p, n_n, n_far, d2_min = tree_module._interaction_list(
        records, links, tree.positions, tree.masses, tree.softening, *b0, *b1, support,
        np.inf, 0, theta ** 2, 1.0, pbuf, nbuf, 1.0, 0.0, None)
    reach = np.abs(0.5 * (b0 + b1) - tree.center[0]) + tree.half_width[0]
    return nbuf, n_n, 0.5 * (b0 + b1), d2_min, float(np.sum(reach ** 2))


def test_float32_node_sums_agree_with_float64(plummer):
    from galsph.gravity.sums import _node_sum, _node_sum32, _scaled_nodes
    tree = plummer[4]
    worst_acc = worst_phi = 0.0
    for lo in range(0, N_PLUMMER, 500):
        nbuf, n_n, centre, d2_min, r2_max = _group_list(tree, lo, lo + 20)
        nbuf32 = np.empty((10, n_n), dtype=np.float32)
        length = _scaled_nodes(nbuf, n_n, *centre, d2_min, r2_max, tree.mass[0], nbuf32)
        assert length > 0  # a Plummer sphere is well inside the float32 range
        for k in range(lo, lo + 20):
            exact = np.array(_node_sum(*tree.positions[k], nbuf, n_n))
            scaled = np.array(_node_sum32(*((tree.positions[k] - centre) / length), nbuf32, n_n),
                              dtype=np.float64)
            acc = scaled[:3] * tree.mass[0] / length ** 2
            phi = scaled[3] * tree.mass[0] / length
            worst_acc = max(worst_acc, np.linalg.norm(acc - exact[:3]) / np.linalg.norm(exact[:3]))
            worst_phi = max(worst_phi, abs(phi / exact[3] - 1))
    # measured 3.7e-7 and 3.5e-7 (400 targets): float32 round-off over ~10^3 terms, three
    # orders below the tree's own error (RMS 5.7e-4 at theta 0.6)
    assert worst_acc < 1e-6 and worst_phi < 1e-6


def test_float32_sums_change_the_forces_far_below_the_tree_error(plummer):
    positions, _, acc_direct, _, tree = plummer
    everyone = np.arange(positions.shape[0])
    acc32, pot32, _ = tree_gravity(tree, everyone, 1.0)
    acc64, pot64, _ = tree_gravity(tree, everyone, 1.0, float32_sums=False)
    change = relative_errors(acc32, acc64)
    rms_change = np.sqrt(np.mean(change ** 2))
    tree_error = np.sqrt(np.mean(relative_errors(acc64, acc_direct) ** 2))
    print(f"float32 change RMS {rms_change:.2e}, max {change.max():.2e}, potential "
          f"{np.abs(pot32 / pot64 - 1).max():.2e}; tree error {tree_error:.2e}")
    assert change.max() > 0  # the switch changes the sums
    assert rms_change < 7e-7 and change.max() < 3.5e-5  # measured 2.3e-7 and 1.2e-5
    assert np.abs(pot32 / pot64 - 1).max() < 1.7e-6  # measured 5.7e-7
    assert rms_change < 1e-3 * tree_error  # tree error 5.7e-4


def test_float32_particle_sum_is_the_spline_kernel():
    # _particle_sum32 writes the spline's pieces again in float32 (branch-free): one source
    # at r / h from 0 to 2 against softening.py's float64 kernel
    from galsph.gravity.sums import _particle_sum32
    h = 0.3
    worst_force = worst_potential = 0.0
    for u in np.linspace(0.0, 2.0, 401):
        pbuf32 = np.array([[u * h, 0.0], [0.0, 0.0], [0.0, 0.0], [0.7, 0.3], [h, h]],
                          dtype=np.float32)  # the source, and the target itself at 0
        ax, _, _, phi = _particle_sum32(0.0, 0.0, 0.0, h, 0.3, pbuf32, 2)
        exact_phi = 0.7 * softened_potential(u * h, h)
        worst_potential = max(worst_potential, abs(phi / exact_phi - 1))
        if u > 0:
            exact_ax = 0.7 * softened_force_factor(u * h, h) * (u * h)
            worst_force = max(worst_force, abs(ax / exact_ax - 1))
    # measured 3.2e-6 (force, u = 0.93) and 1.0e-6 (potential, u = 0.98): near u = 1 the
    # outer piece's terms of up to 48 cancel to ~1, so float32's 6e-8 grows ~50x there
    assert worst_force < 1e-5 and worst_potential < 3e-6


def test_float32_node_sums_refuse_what_float32_cannot_hold():
    from galsph.gravity.sums import FLOAT32_RANGE, _scaled_nodes
    nbuf = np.zeros((11, 4))
    nbuf[:4] = 1.0
    nbuf32 = np.empty((10, 4), dtype=np.float32)
    assert _scaled_nodes(nbuf, 0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, nbuf32) == 0.0  # empty list
    assert _scaled_nodes(nbuf, 4, 0.0, 0.0, 0.0, 1.0, 0.99 * FLOAT32_RANGE ** 2, 1.0,
                         nbuf32) > 0.0
    assert _scaled_nodes(nbuf, 4, 0.0, 0.0, 0.0, 1.0, 1.01 * FLOAT32_RANGE ** 2, 1.0,
                         nbuf32) == 0.0
    assert _scaled_nodes(nbuf, 4, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, nbuf32) == 0.0


def test_float32_node_sums_flush_quadrupole_residues():
    from galsph.gravity.sums import _scaled_nodes
    nbuf = np.zeros((11, 2))
    nbuf[0] = (3.0, 0.0)
    nbuf[1] = (0.0, 4.0)
    nbuf[3] = 1.0
    nbuf[4] = (1e-45, 0.5)   # a round-off residue, and a real component
    nbuf32 = np.empty((10, 2), dtype=np.float32)
    length = _scaled_nodes(nbuf, 2, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, nbuf32)
    assert length == 1.0
    assert nbuf32[4, 0] == 0.0  # would be a denormal float32 (1.4e-45)
    assert nbuf32[4, 1] == np.float32(0.5)


def test_tiny_cluster_in_a_huge_system_without_softening():
    # a cluster of size 1e-9 at the centre of particles out to 1e4 with zero softening: the
    # cluster's lists span more than float32 can hold and take the float64 sums
    rng = np.random.default_rng(3)
    cluster = 1e-9 * rng.normal(size=(64, 3))
    halo = rng.normal(size=(3000, 3)) * np.exp(rng.uniform(0, np.log(1e4), 3000))[:, None]
    positions = np.vstack([cluster, halo])
    masses = np.ones(positions.shape[0])
    acc = accelerations(positions, masses, 0.0)
    acc_direct, _ = direct_gravity(positions, masses, 0.0, 1.0)
    errors = relative_errors(acc, acc_direct)
    assert np.all(np.isfinite(acc))
    assert np.sqrt(np.mean(errors ** 2)) < 8e-4  # measured 2.6e-4 (theta 0.6)
    assert errors[:64].max() < 1e-12  # measured 9e-16: the cluster's own pairs dominate


def test_functional_api_matches_direct_and_tree(plummer):
    positions, masses, acc_direct, pot_direct, _ = plummer
    small = slice(0, 500)
    acc = accelerations(positions[small], masses[small], EPSILON, method="direct")
    # the same kernel behind the front: identical (measured 0); rtol is a round-off floor
    np.testing.assert_allclose(acc, direct_gravity(positions[small], masses[small], EPSILON,
                                                   1.0)[0], rtol=1e-12)
    acc = accelerations(positions, masses, EPSILON)
    assert np.sqrt(np.mean(relative_errors(acc, acc_direct) ** 2)) <= 1e-3  # measured 5.7e-4
    pot = potentials(positions, masses, np.full(masses.size, EPSILON), G=2.0, theta=0.5)
    np.testing.assert_allclose(pot, 2.0 * pot_direct, rtol=3.5e-4)  # measured 1.2e-4 at worst
    acc = accelerations(positions, masses, EPSILON, opening="relative", alpha=0.002)
    # measured 1.6e-4
    assert np.sqrt(np.mean(relative_errors(acc, acc_direct) ** 2)) <= 4.5e-4


def test_two_particles_exact():
    # beyond the softening the pair force is exactly Newtonian: by direct summation to
    # float64 round-off (measured error 0), by the tree to float32's (its sums are float32:
    # measured 1.5e-7 in the force, 6.7e-8 in the potential; float32 resolves 6e-8)
    positions = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
    for method, rtol in (("direct", 1e-12), ("tree", 1e-6)):
        acc = accelerations(positions, [1.0, 3.0], 0.1, G=2.0, method=method)
        np.testing.assert_allclose(acc, [[1.5, 0, 0], [-0.5, 0, 0]], rtol=rtol)
        pot = potentials(positions, [1.0, 3.0], 0.1, G=2.0, method=method)
        np.testing.assert_allclose(pot, [-3.0, -1.0], rtol=rtol)


def test_potential_energy_counts_each_pair_once():
    # two particles beyond the softening: W = -G m1 m2 / r; one particle: no pairs, W = 0
    # (exact: measured error 0, rel is a round-off floor)
    positions = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
    assert potential_energy(positions, [1.0, 3.0], 0.1, G=2.0) == pytest.approx(-3.0, rel=1e-14)
    assert potential_energy(positions[:1], [1.0], 0.1, G=2.0) == 0.0


@pytest.mark.parametrize("n", [3, 8, 1001])
def test_potential_energy_is_half_the_sum_of_direct_potentials(n):
    # the pair-symmetric sum (rows paired for load balance, odd and even n) against the
    # per-target sum of direct_gravity, with softenings overlapping many pairs
    rng = np.random.default_rng(n)
    positions = rng.normal(size=(n, 3))
    masses = rng.uniform(0.5, 1.5, n)
    softening = rng.uniform(0.05, 0.5, n)
    _, pot = direct_gravity(positions, masses, softening, 1.5)
    # the same pair terms summed in another order: round-off only (measured <= 2.2e-16)
    assert potential_energy(positions, masses, softening, 1.5) == \
        pytest.approx(0.5 * np.sum(masses * pot), rel=1e-12)


@pytest.mark.parametrize("arguments, message", [
    ((np.zeros((4, 2)), np.ones(4), 0.1), "positions must have shape"),
    ((np.array([[0, 0, 0], [1, np.nan, 0], [2, 0, 0.]]), np.ones(3), 0.1), "particle 1"),
    ((np.zeros((3, 3)), np.array([1.0, 1.0, 0.0]), 0.1), "masses: particle 2"),
    ((np.zeros((3, 3)), np.ones(2), 0.1), "masses must be"),
    ((np.zeros((3, 3)), np.ones(3), np.array([0.1, -1.0, 0.1])), "softening: particle 1"),
])
def test_functional_api_rejects_bad_input(arguments, message):
    with pytest.raises(ValueError, match=message):
        accelerations(*arguments)


def test_functional_api_rejects_unknown_options():
    positions = np.random.default_rng(0).normal(size=(10, 3))
    with pytest.raises(ValueError, match="unknown method"):
        accelerations(positions, np.ones(10), 0.1, method="fmm")
    with pytest.raises(ValueError, match="opening"):
        potentials(positions, np.ones(10), 0.1, opening="sideways")
    with pytest.raises(ValueError, match="unknown accuracy keyword"):
        accelerations(positions, np.ones(10), 0.1, thetta=0.5)
