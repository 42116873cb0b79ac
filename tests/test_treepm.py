"""TreePM periodic gravity: its pieces (truncated pair and multipole sums, the mesh), then the
whole against the Ewald reference, the lattice, momentum, the functional API and a periodic run.

Bounds are within ~3x of the values measured when they were written (beside each); those at
round-off say so. The default tests take a few seconds (N = 4000 against Ewald on 500
targets); the issue's full-size check (N = 1.5e4) is ``slow``.
"""

import math

import numpy as np
import pytest
from scipy.special import erfc

from galsph.config import ParameterError
from galsph.gravity import accelerations, gravity, potentials
from galsph.gravity.mesh import mesh_gravity
from galsph.gravity.shortrange import (TABLE_STEPS_PER_UNIT, truncated_node_sum,
                                       truncation_functions, truncation_table)
from galsph.gravity.sums import _node_sum, truncation_functions32
from galsph.gravity.tree import TRUNCATION_TABLE, TRUNCATION_TABLE32, tree_gravity
from galsph.gravity.treepm import mesh_scales, treepm_gravity
from galsph.references.ewald import SIMPLE_CUBIC_POTENTIAL, ewald_gravity
from galsph.scenes.plummer import clumps_in_periodic_box
from galsph.simulation import Simulation
from galsph.tree import build_tree

BOX = 1.0
EPSILON = 1e-3 * BOX


def relative_errors(acc, reference):
    return np.linalg.norm(acc - reference, axis=1) / np.linalg.norm(reference, axis=1)


# --- pieces -----------------------------------------------------------------------------------

def test_truncation_table_matches_erfc_and_ends_in_zeros():
    u = np.linspace(0.0, 7.9, 20001)
    c, s = np.array([truncation_functions(TRUNCATION_TABLE, x) for x in u]).T
    # linear interpolation in steps of 1/1024: |error| <= step^2 / 8 max|f''| (measured 1.2e-7
    # and 2.6e-7)
    assert np.abs(c - erfc(u)).max() < 3e-7
    assert np.abs(s - 2.0 / math.sqrt(math.pi) * u * np.exp(-u * u)).max() < 6e-7
    assert truncation_functions(TRUNCATION_TABLE, 1e6) == (0.0, 0.0)
    assert truncation_table().shape == (8 * TABLE_STEPS_PER_UNIT + 2, 2)


def test_float32_table_lookup_follows_the_float64_one():
    # sums.truncation_functions32 reads the float32 copy of the same table: measured 6.5e-8
    # and 5.4e-8 at most, float32's resolution of the index (u 1024 up to 8192: 2^-11 of a
    # step) and of the values
    u = np.linspace(0.0, 7.9, 20001)
    c64, s64 = np.array([truncation_functions(TRUNCATION_TABLE, x) for x in u]).T
    c32, s32 = np.array([truncation_functions32(TRUNCATION_TABLE32, np.float32(x))
                         for x in u]).T
    print(f"float32 lookup: {np.abs(c32 - c64).max():.2e} {np.abs(s32 - s64).max():.2e}")
    assert np.abs(c32 - c64).max() < 2e-7
    assert np.abs(s32 - s64).max() < 1.6e-7


def node_buffer(points, masses):
    """One node's multipoles (M, Q, T about the centre of mass) as a column of ``nbuf``."""
    com = np.average(points, axis=0, weights=masses)
    s = points - com
    r2 = np.einsum("ij,ij->i", s, s)
    q = [np.sum(masses * (3 * s[:, a] * s[:, b] - (a == b) * r2))
         for a, b in ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))]
    return np.array([*com, masses.sum(), *q, np.sum(masses * r2)])[:, None].copy()


def test_truncated_multipoles_reduce_to_the_isolated_ones_for_a_large_split():
    rng = np.random.default_rng(0)
    nbuf = node_buffer(rng.normal(size=(20, 3)) * 0.1 + 5.0, rng.uniform(1, 2, 20))
    target = (1.0, 2.0, 3.0)
    isolated = _node_sum(*target, nbuf, 1)
    # r_s = 1e12 r: erfc(u) = 1 - O(u), so the Newtonian monopole + quadrupole come back and
    # the trace term's Laplacian factor vanishes: the potential is off by 2 u / sqrt(pi) ~ 1e-11
    # (measured 6.1e-12)
    truncated = truncated_node_sum(*target, nbuf, 1, 1e9, 1e-12, 1e9, TRUNCATION_TABLE)
    np.testing.assert_allclose(truncated, isolated, rtol=2e-11)


def test_truncated_multipoles_match_the_truncated_sum_of_their_particles():
    # a node of size l = 0.2 r_s at r = 2 r_s: the expansion's error is third order in l / r;
    # without the trace term it is second order (measured 4.8e-5 of the node's force with the
    # trace, 1.2e-3 without; potential 3.9e-5 and 2.2e-3)
    rng = np.random.default_rng(1)
    r_s = 1.0
    points = rng.uniform(-0.1, 0.1, (30, 3))
    masses = rng.uniform(1.0, 2.0, 30)
    nbuf = node_buffer(points, masses)
    target = np.array([2.0, 0.3, -0.2]) + nbuf[:3, 0]
    d = target - points
    r = np.linalg.norm(d, axis=1)
    u = r / (2 * r_s)
    factor = erfc(u) + 2 * u / math.sqrt(math.pi) * np.exp(-u * u)
    exact = -np.sum((masses * factor / r ** 3)[:, None] * d, axis=0)
    exact_phi = -np.sum(masses * erfc(u) / r)
    ax, ay, az, phi = truncated_node_sum(*target, nbuf, 1, 1e9, 0.5 / r_s, 1e9,
                                         TRUNCATION_TABLE)
    assert np.linalg.norm([ax, ay, az] - exact) < 1.4e-4 * np.linalg.norm(exact)
    assert phi == pytest.approx(exact_phi, rel=1.2e-4)
    nbuf[10] = 0.0
    without = np.array(truncated_node_sum(*target, nbuf, 1, 1e9, 0.5 / r_s, 1e9,
                                          TRUNCATION_TABLE)[:3])
    assert np.linalg.norm(without - exact) > 10 * np.linalg.norm([ax, ay, az] - exact)


def point_mass_field(n_mesh, interlace):
    """Mesh field of one unit mass at probe points against Ewald minus the short range."""
    r_s, _ = mesh_scales(BOX, n_mesh, 1.25, 4.5)
    rng = np.random.default_rng(2)
    source = rng.random(3)
    radius = np.exp(rng.uniform(np.log(0.5 * r_s), np.log(0.45 * BOX), 600))
    direction = rng.normal(size=(600, 3))
    direction /= np.linalg.norm(direction, axis=1)[:, None]
    probes = (source + radius[:, None] * direction) % BOX
    positions = np.vstack([source, probes])
    masses = np.r_[1.0, np.zeros(600)]
    acc_ewald, _ = ewald_gravity(positions[:1], 1.0, BOX, targets=probes)
    d = probes - source
    d -= BOX * np.rint(d / BOX)
    r = np.linalg.norm(d, axis=1)
    u = r / (2 * r_s)
    short = -((erfc(u) + 2 * u / math.sqrt(math.pi) * np.exp(-u * u)) / r ** 3)[:, None] * d
    acc, _ = mesh_gravity(positions, masses, BOX, n_mesh, r_s, 1.0,
                          targets=np.arange(1, 601), interlace=interlace)
    return relative_errors(acc + short, acc_ewald), r / r_s


@pytest.mark.parametrize("interlace, bound", [(False, 2e-2), (True, 5e-3)])
def test_mesh_force_of_a_point_mass(interlace, bound):
    # mesh + exact short range against Ewald, 2-4 r_s where the mesh errs most: RMS measured
    # 1.1e-2 (GADGET-2/SWIFT's mesh) and 2.4e-3 (interlaced); beyond 8 r_s 3.7e-3 and 6.2e-4
    errors, r = point_mass_field(32, interlace)
    band = (r > 2) & (r < 4)
    assert np.sqrt(np.mean(errors[band] ** 2)) < bound
    assert np.sqrt(np.mean(errors[r > 8] ** 2)) < bound / 3


def test_mesh_conserves_momentum_and_mass():
    positions, _, masses = clumps_in_periodic_box(2000, seed=5)
    r_s, _ = mesh_scales(BOX, 32, 1.25, 4.5)
    for interlace in (False, True):
        acc, _ = mesh_gravity(positions, masses, BOX, 32, r_s, 1.0, interlace=interlace)
        total = np.abs((masses[:, None] * acc).sum(axis=0)).max()
        # odd derivative, the same CIC both ways: round-off (measured 9e-17 and 5e-17 of
        # sum m |a|)
        assert total < 1e-14 * np.sum(masses * np.linalg.norm(acc, axis=1))


def test_mesh_rejects_an_unknown_gradient_and_an_odd_mesh():
    positions = np.random.default_rng(0).random((10, 3))
    with pytest.raises(ValueError, match="gradient"):
        mesh_gravity(positions, np.ones(10), BOX, 32, 0.04, 1.0, gradient="upwind")
    with pytest.raises(ValueError, match="even"):
        mesh_gravity(positions, np.ones(10), BOX, 33, 0.04, 1.0)


# --- TreePM against Ewald ---------------------------------------------------------------------

def against_ewald(n, n_targets, seed=0, **mesh):
    positions, _, masses = clumps_in_periodic_box(n, seed=seed)
    targets = np.sort(np.random.default_rng(1).choice(n, n_targets, replace=False))
    acc_ewald, pot_ewald = ewald_gravity(positions, masses, BOX, softening=EPSILON,
                                         targets=targets)
    acc, pot = gravity(positions, masses, EPSILON, box_size=BOX, **mesh)
    errors = relative_errors(acc[targets], acc_ewald)
    pot_error = np.sqrt(np.mean((pot[targets] - pot_ewald) ** 2)) / np.std(pot_ewald)
    momentum = np.abs((masses[:, None] * acc).sum(axis=0)).max() / np.sum(
        masses * np.linalg.norm(acc, axis=1))
    return np.sqrt(np.mean(errors ** 2)), np.percentile(errors, 99), pot_error, momentum


def test_clustered_box_against_ewald():
    rms, p99, pot, momentum = against_ewald(4000, 500)
    print(f"TreePM defaults, N = 4000: RMS {rms:.2e}, p99 {p99:.2e}, potential {pot:.2e}, "
          f"momentum {momentum:.1e}")
    assert rms < 3e-3  # measured 1.5e-3
    assert p99 < 1e-2  # measured 4.4e-3
    assert pot < 3e-3  # measured 1.0e-3 of the potentials' spread
    assert momentum < 1e-4  # measured 2.9e-5 (the tree's multipoles are not pairwise)


def test_gadget_mesh_against_ewald():
    # GADGET-2/SWIFT's mesh (no interlacing): its aliasing keeps it above the issue's 3e-3
    rms, p99, _, _ = against_ewald(4000, 500, mesh_interlacing=0)
    assert rms < 1.2e-2  # measured 3.9e-3
    assert p99 < 3e-2  # measured 1.0e-2


@pytest.mark.slow
def test_full_size_clustered_box_meets_the_issue_target():
    """The issue's target at N >= 1.5e4: RMS <= 3e-3, 99th percentile <= 1e-2 (~10 s)."""
    rms, p99, pot, momentum = against_ewald(15000, 1000)
    assert rms < 3e-3  # measured 1.55e-3
    assert p99 < 1e-2  # measured 4.4e-3
    assert pot < 3e-3  # measured 9.9e-4
    assert momentum < 4e-5  # measured 1.3e-5


@pytest.mark.parametrize("offset", [(0.5, 0.5, 0.5), (0.13, 0.71, 0.4)])
def test_lattice_feels_no_force(offset):
    n = 16
    spacing = BOX / n
    axis = np.arange(n) * spacing
    positions = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), axis=-1).reshape(-1, 3)
    positions = positions + np.asarray(offset) * spacing
    mass = 1.0 / n ** 3
    acc, pot = gravity(positions, mass, EPSILON, box_size=BOX)
    # the issue's bound is 1e-4 G m / d^2. The short range's float32 sums leave their
    # round-off: measured 6.8e-8 G m / d^2 at both offsets (float32 resolves 6e-8)
    assert np.abs(acc).max() < 2e-7 * mass / spacing ** 2
    # in float64, round-off: measured 1.6e-18 and 7.9e-15 (every particle sees the same mesh
    # cell offsets and a mirror-symmetric cut neighbourhood)
    acc64, _, _ = treepm_gravity(build_tree(positions, np.full(n ** 3, mass), EPSILON),
                                 np.arange(n ** 3), 1.0, BOX, 64, 1.25, 4.5,
                                 float32_sums=False)
    assert np.abs(acc64).max() < 1e-12 * mass / spacing ** 2
    # phi = 2.8373 G m / d (Ewald, the Wigner constant): measured 0.26 % and 0.40 % (the cut
    # and the mesh's own potential at r = 0 err; the forces cancel by symmetry)
    np.testing.assert_allclose(pot * spacing / mass, SIMPLE_CUBIC_POTENTIAL, rtol=1.2e-2)


def test_active_subset_and_relative_criterion():
    positions, _, masses = clumps_in_periodic_box(3000, seed=2)
    tree = build_tree(positions, masses, EPSILON)
    everyone = np.arange(3000)
    mesh = {"mesh_side_length": 32, "a_smooth": 1.25, "r_cut_max": 4.5}
    acc_all, pot_all, _ = treepm_gravity(tree, everyone, 1.0, BOX, **mesh)
    active = np.sort(np.random.default_rng(3).choice(3000, 200, replace=False))
    acc, pot, _ = treepm_gravity(tree, active, 1.0, BOX, **mesh)
    # the same lists (they depend on all particles of a group) and the same mesh
    np.testing.assert_array_equal(acc, acc_all[active])
    np.testing.assert_array_equal(pot, pot_all[active])
    # relative criterion with no |a_old|: a geometric TreePM pass first, then the relative one
    first, _, _ = treepm_gravity(tree, everyone, 1.0, BOX, opening="geometric", **mesh)
    by_hand, _, _ = treepm_gravity(tree, everyone, 1.0, BOX, opening="relative", alpha=0.002,
                                   acc_old=np.linalg.norm(first, axis=1), **mesh)
    acc, _, _ = treepm_gravity(tree, everyone, 1.0, BOX, opening="relative", alpha=0.002,
                               **mesh)
    np.testing.assert_array_equal(acc, by_hand)


def test_float32_short_range_sums_change_the_forces_far_below_the_treepm_error():
    # TreePM errs by RMS 1.6e-3 against Ewald (bench_periodic.py); float32 moves |a| by
    # measured RMS 3.4e-7, largest 8.1e-6 (N = 2e4; 2.7e-7 and 1.2e-5 at N = 1e5), the
    # potentials by 2.2e-7 of the largest
    positions, _, masses = clumps_in_periodic_box(20000, seed=5)
    tree = build_tree(positions, masses, EPSILON)
    everyone = np.arange(20000)
    r_s, r_cut = mesh_scales(BOX, 64, 1.25, 4.5)
    short = {"box_size": BOX, "r_s": r_s, "r_cut": r_cut}
    acc32, pot32, _ = tree_gravity(tree, everyone, 1.0, **short)
    acc64, pot64, _ = tree_gravity(tree, everyone, 1.0, float32_sums=False, **short)
    change = relative_errors(acc32, acc64)
    rms = np.sqrt(np.mean(change ** 2))
    print(f"float32 change RMS {rms:.2e}, max {change.max():.2e}, potential "
          f"{np.abs(pot32 - pot64).max() / np.abs(pot64).max():.2e}")
    assert 0.0 < rms < 8e-7
    assert change.max() < 2.4e-5
    assert np.abs(pot32 - pot64).max() < 6.6e-7 * np.abs(pot64).max()


def test_float32_short_range_sums_need_the_group_image():
    # a cut of 0.35 L: imaging a group's list about its centre no longer gives every target's
    # minimum image (shortrange.IMAGE_REACH), so every list takes the float64 sums
    positions, _, masses = clumps_in_periodic_box(3000, seed=6)
    tree = build_tree(positions, masses, EPSILON)
    r_s, r_cut = mesh_scales(BOX, 16, 1.25, 4.5)
    assert r_cut == pytest.approx(0.3515625)
    short = {"box_size": BOX, "r_s": r_s, "r_cut": r_cut}
    acc32, pot32, _ = tree_gravity(tree, np.arange(3000), 1.0, **short)
    acc64, pot64, _ = tree_gravity(tree, np.arange(3000), 1.0, float32_sums=False, **short)
    np.testing.assert_array_equal(acc32, acc64)
    np.testing.assert_array_equal(pot32, pot64)


def spline_force_factor(r, h):
    """The cubic-spline f(r, h) of :mod:`galsph.gravity.softening`, in numpy (u < 1)."""
    u = r / h
    inner = (32 / 3 - 192 / 5 * u ** 2 + 32 * u ** 3) / h ** 3
    outer = (64 / 3 - 48 * u + 192 / 5 * u ** 2 - 32 / 3 * u ** 3 - 1 / (15 * u ** 3)) / h ** 3
    return np.where(u >= 1, 1 / r ** 3, np.where(u < 0.5, inner, outer))


def test_short_range_walk_converges_to_the_direct_truncated_sum():
    # the tree's short range alone (no mesh) against every softened minimum-image pair within
    # the cut, the error's RMS over the RMS short-range force (a per-particle relative error
    # is ill-posed here: a particle whose neighbours all sit near the cut has almost none).
    # Measured 3.2e-4 (theta 0.6), 6.6e-6 (0.3), 2.3e-7 (0.1): nodes are cut by their
    # centre of mass, pairs one by one, so only opening every node gives the direct sum.
    n = 1000
    positions, _, masses = clumps_in_periodic_box(n, seed=4)
    r_s, r_cut = mesh_scales(BOX, 32, 1.25, 4.5)
    tree = build_tree(positions, masses, EPSILON)
    d = positions[:, None, :] - positions[None, :, :]
    d -= BOX * np.rint(d / BOX)
    r = np.linalg.norm(d, axis=2)
    np.fill_diagonal(r, 1.0)
    u = r / (2 * r_s)
    pair = spline_force_factor(r, 2.8 * EPSILON) * np.where(
        r < r_cut, erfc(u) + 2 * u / math.sqrt(math.pi) * np.exp(-u * u), 0.0)
    np.fill_diagonal(pair, 0.0)
    exact = -np.einsum("ij,ijk->ik", masses[None, :] * pair, d)
    scale = np.sqrt(np.mean(np.sum(exact ** 2, axis=1)))
    for theta, bound in ((0.6, 1e-3), (0.3, 2e-5), (0.1, 7e-7)):
        acc, _, _ = tree_gravity(tree, np.arange(n), 1.0, theta=theta, box_size=BOX, r_s=r_s,
                                 r_cut=r_cut)
        error = np.sqrt(np.mean(np.sum((acc - exact) ** 2, axis=1))) / scale
        assert error < bound, theta


# --- the functional API and a periodic run ----------------------------------------------------

def test_api_wraps_positions_and_checks_its_keywords():
    positions, _, masses = clumps_in_periodic_box(1000, seed=3)
    acc = accelerations(positions, masses, EPSILON, box_size=BOX, mesh_side_length=32)
    shifted = accelerations(positions - 3.0 * BOX, masses, EPSILON, box_size=[BOX] * 3,
                            mesh_side_length=32)
    # the same particles after the wrap up to the last bits of x - 3L + 3L (measured 1.9e-13)
    np.testing.assert_allclose(shifted, acc, rtol=0, atol=1e-9 * np.abs(acc).max())
    assert potentials(positions, masses, EPSILON, box_size=BOX, mesh_side_length=32).shape \
        == (1000,)
    with pytest.raises(ValueError, match="need box_size"):
        accelerations(positions, masses, EPSILON, a_smooth=2.0)
    with pytest.raises(ValueError, match="ewald"):
        accelerations(positions, masses, EPSILON, box_size=BOX, method="direct")
    with pytest.raises(ValueError, match="cubic"):
        accelerations(positions, masses, EPSILON, box_size=[1.0, 1.0, 2.0])
    with pytest.raises(ParameterError, match="too small"):
        accelerations(positions, masses, EPSILON, box_size=BOX, mesh_side_length=10)
    with pytest.raises(ParameterError, match="even"):
        accelerations(positions, masses, EPSILON, box_size=BOX, mesh_side_length=31)


def test_periodic_box_runs_and_conserves_energy():
    """A Newtonian periodic box (no cosmology): Plummer clumps in equilibrium, TreePM forces,
    the potential energy in the Ewald convention."""
    positions, velocities, masses = clumps_in_periodic_box(1000, seed=6)
    sim = Simulation.from_arrays(
        positions, velocities, masses, 2e-3, G=1.0, box_size=BOX, verbose=False,
        parameters={"InitialConditions": {"periodic": 1},
                    "Gravity": {"mesh_side_length": 32},
                    "TimeIntegration": {"time_end": 0.02, "dt_max": 0.005}})
    assert sim.physics["gravity"] == "periodic"
    assert sim.stage("gravity").record()["gravity_method"] == "treepm"
    sim.run()
    quantities = sim.energy()
    assert np.all((sim.particles.Coordinates >= 0) & (sim.particles.Coordinates < BOX))
    kinetic = quantities["E_kin"]
    # energy error against the kinetic energy (the periodic total can be near zero): measured
    # 4.2e-4 (isolated gravity on these clumps, for comparison: 8.5e-4; the cut's jump of the
    # potential, G m erfc(2.25) / r_cut, is in it too)
    assert abs(quantities["E_total"] - sim.energy_initial) < 1.3e-3 * kinetic
    momentum = np.abs(sim.particles.Velocities.T @ sim.particles.Masses).max()
    # the tree's multipoles are not pairwise: measured 1.9e-4 of sum m |v|
    assert momentum < 6e-4 * np.sum(masses * np.linalg.norm(velocities, axis=1))


def test_periodic_gravity_needs_a_cubic_box():
    positions, velocities, masses = clumps_in_periodic_box(100, seed=6)
    with pytest.raises(ParameterError, match="cubic box.*Physics:gravity:off"):
        Simulation.from_arrays(positions, velocities, masses, 2e-3, G=1.0,
                               box_size=[BOX, BOX, 2 * BOX], verbose=False,
                               parameters={"InitialConditions": {"periodic": 1}})
