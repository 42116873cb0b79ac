"""Octree structure invariants (galsph.tree.build)."""

import numpy as np
import pytest

from galsph.scenes.plummer import sample_plummer
from galsph.tree import build_tree, refit_tree


@pytest.fixture(scope="module")
def plummer_tree():
    positions, _, masses = sample_plummer(3000, seed=3)
    masses = masses * np.random.default_rng(0).uniform(0.5, 1.5, masses.size)
    softening = np.random.default_rng(1).uniform(0.005, 0.02, masses.size)
    return positions, masses, softening, build_tree(positions, masses, softening, leaf_size=8)


def test_every_particle_in_exactly_one_leaf(plummer_tree):
    positions, _, _, tree = plummer_tree
    n = positions.shape[0]
    assert np.array_equal(np.sort(tree.order), np.arange(n))
    hits = np.zeros(n, dtype=int)
    for node in np.flatnonzero(tree.is_leaf):
        hits[tree.first[node]:tree.first[node] + tree.count[node]] += 1
    assert np.all(hits == 1)
    assert np.all(tree.count[tree.is_leaf] <= 8)
    np.testing.assert_array_equal(tree.positions, positions[tree.order])


def test_links_form_a_stackless_preorder_walk(plummer_tree):
    _, _, _, tree = plummer_tree
    n_nodes = tree.mass.size
    internal = np.flatnonzero(~tree.is_leaf)
    # Pre-order: an internal node's first child is node + 1 (the walks rely on it).
    assert np.all(tree.parent[internal + 1] == internal)
    # Children of each internal node tile its particle range, in order.
    for node in internal:
        child = node + 1
        start = tree.first[node]
        end = tree.next_node[node] if tree.next_node[node] >= 0 else n_nodes
        n_children = 0
        while child != end:
            assert tree.first[child] == start
            start += tree.count[child]
            child = tree.next_node[child] if tree.next_node[child] >= 0 else n_nodes
            n_children += 1
        assert start == tree.first[node] + tree.count[node]
        assert n_children >= 2
    # Accepting every node at depth one visits all particles once.
    node, total = 1, 0
    while node >= 0:
        total += tree.count[node]
        node = tree.next_node[node]
    assert total == tree.count[0] == tree.order.size


def test_node_moments_match_their_particles(plummer_tree):
    # the same sums in another order: round-off only (measured 2.2e-16 in mass, 6.7e-16 in the
    # centre, 4.3e-16 of the scale in the quadrupole; the particles lie inside their cells with
    # no margin used), so the tolerances below are round-off floors, not 3x a physics error
    _, _, softening, tree = plummer_tree
    for node in range(0, tree.mass.size, 7):
        k = slice(tree.first[node], tree.first[node] + tree.count[node])
        x, m = tree.positions[k], tree.masses[k]
        assert tree.mass[node] == pytest.approx(m.sum(), rel=1e-12)
        com = (m[:, None] * x).sum(axis=0) / m.sum()
        np.testing.assert_allclose(tree.com[node], com, atol=1e-12)
        d = x - com
        r2 = (d ** 2).sum(axis=1)
        q = [np.sum(m * (3 * d[:, 0] ** 2 - r2)), np.sum(m * (3 * d[:, 1] ** 2 - r2)),
             np.sum(m * (3 * d[:, 2] ** 2 - r2)), np.sum(3 * m * d[:, 0] * d[:, 1]),
             np.sum(3 * m * d[:, 0] * d[:, 2]), np.sum(3 * m * d[:, 1] * d[:, 2])]
        scale = m.sum() * max(r2.max(), 1e-30)
        np.testing.assert_allclose(tree.quadrupole[node], q, atol=1e-10 * scale)
        assert tree.max_softening[node] == tree.softening[k].max()
        np.testing.assert_array_equal(tree.box_min[node], x.min(axis=0))
        np.testing.assert_array_equal(tree.box_max[node], x.max(axis=0))
        # Particles lie inside the node's cell.
        assert np.all(np.abs(x - tree.center[node]) <= tree.half_width[node] * (1 + 1e-9))


def test_duplicate_positions_and_single_particle():
    positions = np.zeros((20, 3))
    tree = build_tree(positions, np.ones(20), 0.1, leaf_size=4)
    assert tree.mass[0] == 20.0
    assert tree.count[tree.is_leaf].sum() == 20
    one = build_tree(np.ones((1, 3)), [2.0], 0.0)
    assert one.mass.size == 1 and one.is_leaf[0] and one.next_node[0] == -1


def test_refit_on_unchanged_positions_is_the_built_tree(plummer_tree):
    positions, masses, softening, tree = plummer_tree
    refit = refit_tree(tree, positions, masses, softening)
    for name in tree._fields:
        np.testing.assert_array_equal(getattr(refit, name), getattr(tree, name), err_msg=name)


def test_refit_after_a_drift_has_the_moments_of_the_drifted_particles(plummer_tree):
    # a lazy rebuild keeps the topology and refits it (galsph.simulation.build_tree): every
    # moment must be that of the new positions, and every cell must still hold its particles
    positions, masses, softening, tree = plummer_tree
    rng = np.random.default_rng(5)
    moved = positions + 0.05 * rng.standard_normal(positions.shape)
    refit = refit_tree(tree, moved, masses, 2.0 * softening)
    np.testing.assert_array_equal(refit.order, tree.order)
    np.testing.assert_array_equal(refit.positions, moved[tree.order])
    grew = 0
    for node in range(tree.mass.size):
        k = slice(tree.first[node], tree.first[node] + tree.count[node])
        x, m = refit.positions[k], refit.masses[k]
        com = (m[:, None] * x).sum(axis=0) / m.sum()
        np.testing.assert_allclose(refit.com[node], com, atol=1e-12)
        np.testing.assert_array_equal(refit.box_min[node], x.min(axis=0))
        np.testing.assert_array_equal(refit.box_max[node], x.max(axis=0))
        assert refit.max_softening[node] == 2.0 * tree.max_softening[node]
        assert np.all(np.abs(x - refit.center[node]) <= refit.half_width[node] * (1 + 1e-12))
        assert refit.half_width[node] >= tree.half_width[node]
        grew += refit.half_width[node] > tree.half_width[node]
    assert grew > 0  # the drift moved particles out of their cells: the test has teeth


def test_refit_tree_forces_against_direct_summation(plummer_tree):
    # gravity on a refitted tree (particles drifted by ~ the mean spacing) is as accurate as on
    # a tree built on the new positions: measured RMS 4.0e-4 refit, 6.1e-4 rebuilt at theta 0.6
    # (the grown cells are opened more often)
    from galsph.gravity.direct import direct_gravity
    from galsph.gravity.tree import tree_gravity

    positions, masses, softening, tree = plummer_tree
    moved = positions + 0.02 * np.random.default_rng(6).standard_normal(positions.shape)
    everyone = np.arange(positions.shape[0])
    exact, _ = direct_gravity(moved, masses, softening, 1.0)
    errors = {}
    for label, t in (("refit", refit_tree(tree, moved, masses, softening)),
                     ("rebuilt", build_tree(moved, masses, softening, leaf_size=8))):
        acc, _, _ = tree_gravity(t, everyone, 1.0, opening="geometric", theta=0.6)
        e = np.linalg.norm(acc - exact, axis=1) / np.linalg.norm(exact, axis=1)
        errors[label] = np.sqrt(np.mean(e ** 2))
    assert errors["refit"] < 1.5 * errors["rebuilt"]
    assert errors["refit"] < 1.2e-3


def test_wrap_into_box_reports_the_coordinates_it_moved():
    # the integrator rebuilds the tree instead of refitting it after a wrap
    # (galsph.simulation.Simulation.build_tree): the count must see every crossing
    from galsph.integrate.kdk import wrap_into_box

    box = np.array([1.0, 2.0, 1.0])
    x = np.array([[0.5, 0.5, 0.5], [1.25, 0.5, 0.5], [0.5, -0.5, 0.5], [0.5, 0.5, 0.999]])
    assert wrap_into_box(x, box) == 2
    np.testing.assert_allclose(x, [[0.5, 0.5, 0.5], [0.25, 0.5, 0.5], [0.5, 1.5, 0.5],
                                   [0.5, 0.5, 0.999]])
    assert wrap_into_box(x, box) == 0


def test_coordinate_bounds_are_numpy_min_and_max():
    # the tree build's bounding box: one parallel pass in chunks, exact, NaN as numpy's
    from galsph.tree.build import coordinate_bounds
    rng = np.random.default_rng(7)
    for n in (1, 2, 63, 64, 65, 10007):
        points = rng.standard_normal((n, 3))
        low, high = coordinate_bounds(points)
        np.testing.assert_array_equal(low, points.min(axis=0))
        np.testing.assert_array_equal(high, points.max(axis=0))
    points[5, 1] = np.nan
    low, high = coordinate_bounds(points)
    np.testing.assert_array_equal(low, points.min(axis=0))  # NaN on that axis only
    assert np.isnan(low[1]) and np.isnan(high[1]) and np.isfinite(low[[0, 2]]).all()
