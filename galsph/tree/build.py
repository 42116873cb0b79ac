"""One octree over all particles, built from Morton keys and stored as plain arrays.

Purpose
-------
Build the octree that gravity (Barnes-Hut walk, :mod:`galsph.gravity.tree`) and, later, the SPH
neighbour search share (DESIGN §1, §2.2). The tree never reorders the particles: it keeps its own
permutation ``order`` (tree position -> particle index) and copies the particle data it needs
into tree order, so a walk reads contiguous memory.

Algorithm
---------
1. Morton keys: positions are quantised to 21 bits per dimension inside the bounding cube and the
   bits interleaved into one 63-bit key (Warren & Salmon 1993).
2. ``argsort`` of the keys gives ``order``; particles of any octree cell are then a contiguous
   range of the sorted keys.
3. Top-down, non-recursive (explicit stack) build over the sorted keys, nodes numbered in
   depth-first pre-order. Each node's cell is the *smallest* Morton cell holding all its
   particles (the common key prefix of its first and last key), so chains of single-child
   cells never appear and every internal node has at least two children (at most 2N nodes).
   A node with at most ``leaf_size`` particles (or at the 21-level resolution limit) is a leaf.
4. Pre-order numbering makes the stackless walk trivial: the first child of an internal node
   ``i`` is ``i + 1`` and ``next_node[i] = i + (size of i's subtree)`` (``-1`` past the end).
5. Moments bottom-up (reverse pre-order): mass, centre of mass, traceless quadrupole about the
   centre of mass (children combined with the parallel-axis theorem), largest softening
   inside, tight bounding box of the node's particles.

References
----------
Barnes & Hut (1986), Nature 324, 446; Warren & Salmon (1993), SC'93 (Morton-key trees);
Springel (2005), MNRAS 364, 1105, §2 (GADGET-2 tree, node geometry).

Parameters read
---------------
``Gravity: leaf_size`` (passed in by the caller; see :mod:`galsph.config`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit, prange

#: Bits per dimension of a Morton key (3 x 21 = 63 bits fit an int64).
MORTON_BITS = 21


class Tree(NamedTuple):
    """An octree as plain arrays (numba-friendly; no jitclass, STYLE).

    Node arrays are indexed by node number (depth-first pre-order; the root is node 0).
    Particle arrays are in tree order: entry ``k`` belongs to particle ``order[k]``.

    Attributes
    ----------
    order : (N,) int64
        Tree position -> original particle index.
    center : (n_nodes, 3) float64
        Centre of the node's octree cell.
    half_width : (n_nodes,) float64
        Half the side length of the cell (the cell side is ``l = 2 * half_width``).
    first, count : (n_nodes,) int64
        The node's particles are tree positions ``first .. first + count - 1``.
    next_node : (n_nodes,) int64
        Node to visit after this one is accepted or finished (stackless walk); ``-1`` ends.
    is_leaf : (n_nodes,) bool
    parent : (n_nodes,) int64
        Parent node (``-1`` for the root).
    mass : (n_nodes,) float64
    com : (n_nodes, 3) float64
        Centre of mass.
    quadrupole : (n_nodes, 6) float64
        Traceless quadrupole about ``com``, ``Q_ab = sum m (3 x_a x_b - r^2 delta_ab)``, stored
        as (xx, yy, zz, xy, xz, yz).
    max_softening : (n_nodes,) float64
        Largest Plummer-equivalent softening epsilon of the node's particles (the gravity walk
        scales it to the spline support, :mod:`galsph.gravity.softening`).
    box_min, box_max : (n_nodes, 3) float64
        Tight bounding box of the node's particles (for neighbour searches).
    positions : (N, 3) float64
        Particle positions in tree order.
    masses : (N,) float64
        Particle masses in tree order.
    softening : (N,) float64
        Plummer-equivalent softening epsilon in tree order (support is 2.8 epsilon).
    """

    order: np.ndarray
    center: np.ndarray
    half_width: np.ndarray
    first: np.ndarray
    count: np.ndarray
    next_node: np.ndarray
    is_leaf: np.ndarray
    parent: np.ndarray
    mass: np.ndarray
    com: np.ndarray
    quadrupole: np.ndarray
    max_softening: np.ndarray
    box_min: np.ndarray
    box_max: np.ndarray
    positions: np.ndarray
    masses: np.ndarray
    softening: np.ndarray


@njit(cache=True)
def _spread_bits(v):
    """Spread the low 21 bits of ``v`` so that bit b moves to bit 3b."""
    v = v & 0x1FFFFF
    v = (v | (v << 32)) & 0x1F00000000FFFF
    v = (v | (v << 16)) & 0x1F0000FF0000FF
    v = (v | (v << 8)) & 0x100F00F00F00F00F
    v = (v | (v << 4)) & 0x10C30C30C30C30C3
    v = (v | (v << 2)) & 0x1249249249249249
    return v


@njit(cache=True)
def _compact_bits(v):
    """Inverse of :func:`_spread_bits`: gather bits 0, 3, 6, ... into the low 21 bits."""
    v = v & 0x1249249249249249
    v = (v ^ (v >> 2)) & 0x10C30C30C30C30C3
    v = (v ^ (v >> 4)) & 0x100F00F00F00F00F
    v = (v ^ (v >> 8)) & 0x1F0000FF0000FF
    v = (v ^ (v >> 16)) & 0x1F00000000FFFF
    v = (v ^ (v >> 32)) & 0x1FFFFF
    return v


@njit(cache=True, parallel=True)
def coordinate_bounds(positions):
    """``(low, high)``: the smallest and largest coordinate on each axis of an (N, 3) array, NaN
    on an axis holding one (as numpy's ``min(axis=0)``), in one parallel pass (numpy's strided
    reductions took 43 ms at N = 1e6, a fifth of a tree build). Plain loops throughout: array
    methods here cost seconds of numba compile for a first run."""
    n = positions.shape[0]
    n_chunks = min(n, 64)
    part = np.empty((n_chunks, 9))  # per chunk: low, high and NaN count on each axis
    for chunk in prange(n_chunks):
        start = chunk * n // n_chunks
        stop = (chunk + 1) * n // n_chunks
        for d in range(3):
            low = np.inf
            high = -np.inf
            bad = 0.0
            for k in range(start, stop):
                x = positions[k, d]
                low = min(low, x)
                high = max(high, x)
                bad += x != x
            part[chunk, d] = low
            part[chunk, 3 + d] = high
            part[chunk, 6 + d] = bad
    low = np.empty(3)
    high = np.empty(3)
    for d in range(3):
        low[d] = np.inf
        high[d] = -np.inf
        bad = 0.0
        for chunk in range(n_chunks):
            low[d] = min(low[d], part[chunk, d])
            high[d] = max(high[d], part[chunk, 3 + d])
            bad += part[chunk, 6 + d]
        if bad > 0.0:
            low[d] = np.nan
            high[d] = np.nan
    return low, high


@njit(cache=True, parallel=True)
def morton_keys(positions, origin, cube_size):
    """63-bit Morton keys of ``positions`` inside the cube ``origin + [0, cube_size)^3``."""
    n = positions.shape[0]
    keys = np.empty(n, dtype=np.int64)
    scale = (1 << MORTON_BITS) / cube_size
    top = (1 << MORTON_BITS) - 1
    for i in prange(n):
        key = 0
        for d in range(3):
            cell = np.int64((positions[i, d] - origin[d]) * scale)
            cell = min(max(cell, 0), top)
            key |= _spread_bits(cell) << (2 - d)
        keys[i] = key
    return keys


@njit(cache=True)
def _octant_start(keys, lo, hi, shift, octant):
    """First index in ``keys[lo:hi]`` whose 3-bit digit at ``shift`` is >= ``octant``.

    The keys share all digits above ``shift`` inside the range, so the digit is sorted there.
    """
    while lo < hi:
        mid = (lo + hi) >> 1
        if ((keys[mid] >> shift) & 7) < octant:
            lo = mid + 1
        else:
            hi = mid
    return lo


@njit(cache=True)
def _common_level(key_a, key_b):
    """Depth of the smallest Morton cell containing both keys (0 = root, 21 = finest)."""
    x = key_a ^ key_b
    if x == 0:
        return MORTON_BITS
    top_bit = 0
    while x > 1:
        x >>= 1
        top_bit += 1
    return MORTON_BITS - 1 - top_bit // 3


@njit(cache=True)
def _build_topology(keys, leaf_size, origin, cube_size):
    """Depth-first pre-order node list over sorted ``keys`` (non-recursive).

    Returns trimmed arrays ``first, count, parent, level, is_leaf, center, half_width``.
    """
    n = keys.shape[0]
    capacity = 2 * n + 1
    first = np.empty(capacity, dtype=np.int64)
    count = np.empty(capacity, dtype=np.int64)
    parent = np.empty(capacity, dtype=np.int64)
    is_leaf = np.zeros(capacity, dtype=np.bool_)
    center = np.empty((capacity, 3), dtype=np.float64)
    half_width = np.empty(capacity, dtype=np.float64)
    # Stack of pending (first, count, parent); depth <= 21 levels x 8 children.
    stack_first = np.empty(8 * (MORTON_BITS + 2), dtype=np.int64)
    stack_count = np.empty(8 * (MORTON_BITS + 2), dtype=np.int64)
    stack_parent = np.empty(8 * (MORTON_BITS + 2), dtype=np.int64)
    stack_first[0] = 0
    stack_count[0] = n
    stack_parent[0] = -1
    top = 1
    n_nodes = 0
    while top > 0:
        top -= 1
        lo = stack_first[top]
        cnt = stack_count[top]
        node = n_nodes
        n_nodes += 1
        first[node] = lo
        count[node] = cnt
        parent[node] = stack_parent[top]
        level = _common_level(keys[lo], keys[lo + cnt - 1])
        cells = np.int64(1) << level
        side = cube_size / cells
        half_width[node] = 0.5 * side
        shift_cell = 3 * (MORTON_BITS - level)
        prefix = (keys[lo] >> shift_cell) if level > 0 else np.int64(0)
        for d in range(3):
            cell_d = _compact_bits(prefix >> (2 - d))
            center[node, d] = origin[d] + (cell_d + 0.5) * side
        if cnt <= leaf_size or level == MORTON_BITS:
            is_leaf[node] = True
            continue
        # Split into the (at least two) non-empty octants at depth level + 1; push them in
        # reverse so that octant 0 is popped (and numbered) first: the first child is node + 1.
        shift = 3 * (MORTON_BITS - level - 1)
        hi = lo + cnt
        ends = np.empty(9, dtype=np.int64)
        ends[0] = lo
        for octant in range(1, 8):
            ends[octant] = _octant_start(keys, ends[octant - 1], hi, shift, octant)
        ends[8] = hi
        for octant in range(7, -1, -1):
            c = ends[octant + 1] - ends[octant]
            if c > 0:
                stack_first[top] = ends[octant]
                stack_count[top] = c
                stack_parent[top] = node
                top += 1
    return (first[:n_nodes].copy(), count[:n_nodes].copy(), parent[:n_nodes].copy(),
            is_leaf[:n_nodes].copy(), center[:n_nodes].copy(), half_width[:n_nodes].copy())


@njit(cache=True)
def _link_nodes(parent):
    """``next_node`` of a pre-order node list (the stackless walk's link; an internal node's
    first child is ``node + 1``, so it needs no array)."""
    n_nodes = parent.shape[0]
    subtree = np.ones(n_nodes, dtype=np.int64)
    for i in range(n_nodes - 1, 0, -1):
        subtree[parent[i]] += subtree[i]
    next_node = np.empty(n_nodes, dtype=np.int64)
    for i in range(n_nodes):
        after = i + subtree[i]
        next_node[i] = after if after < n_nodes else -1
    return next_node


@njit(cache=True, inline="always")
def _start_node(node, j, low, high, mass, com, max_softening, box_min, box_max):
    """Zero ``node``'s sums; its box starts as that of its first member ``j``."""
    mass[node] = 0.0
    max_softening[node] = 0.0
    for d in range(3):
        com[node, d] = 0.0
        box_min[node, d] = low[j, d]
        box_max[node, d] = high[j, d]


@njit(cache=True, inline="always")
def _add_member(node, j, masses, centres, softening, low, high, mass, com, max_softening,
                box_min, box_max):
    """Add member ``j`` to ``node``: its mass, its mass times its centre (``com`` holds the
    weighted sum until :func:`_finish_node`), its softening to the largest, its box
    ``[low[j], high[j]]`` to the node's box.

    A leaf's members are its particles (centre and box: the position), an internal node's its
    children (their centre of mass and box), so both sweeps sum in one way."""
    m = masses[j]
    mass[node] += m
    for d in range(3):
        com[node, d] += m * centres[j, d]
    max_softening[node] = max(max_softening[node], softening[j])
    for d in range(3):
        box_min[node, d] = min(box_min[node, d], low[j, d])
        box_max[node, d] = max(box_max[node, d], high[j, d])


@njit(cache=True, inline="always")
def _finish_node(node, mass, com, quadrupole):
    """Divide the weighted sum by the mass (centre of mass) and zero the quadrupole."""
    for d in range(3):
        com[node, d] /= mass[node]
    for c in range(6):
        quadrupole[node, c] = 0.0


@njit(cache=True, parallel=True)
def _leaf_moments(is_leaf, first, count, positions, masses, softening, mass, com, quadrupole,
                  max_softening, box_min, box_max):
    """Moments of every leaf, directly from its particles (parallel over nodes)."""
    for node in prange(is_leaf.shape[0]):
        if not is_leaf[node]:
            continue
        lo = first[node]
        hi = lo + count[node]
        _start_node(node, lo, positions, positions, mass, com, max_softening, box_min,
                    box_max)
        for k in range(lo, hi):
            _add_member(node, k, masses, positions, softening, positions, positions, mass,
                        com, max_softening, box_min, box_max)
        _finish_node(node, mass, com, quadrupole)
        q = quadrupole[node]
        for k in range(lo, hi):
            _add_point_quadrupole(q, masses[k], positions[k, 0] - com[node, 0],
                                  positions[k, 1] - com[node, 1], positions[k, 2] - com[node, 2])


@njit(cache=True)
def _add_point_quadrupole(q, m, x, y, z):
    """Add a point mass ``m`` at offset (x, y, z) to a traceless quadrupole.

    ``Q_ab += m (3 x_a x_b - r^2 delta_ab)`` (the parallel-axis theorem for a sub-node uses the
    same term with the sub-node's mass and centre-of-mass offset).
    """
    r2 = x * x + y * y + z * z
    q[0] += m * (3.0 * x * x - r2)
    q[1] += m * (3.0 * y * y - r2)
    q[2] += m * (3.0 * z * z - r2)
    q[3] += m * 3.0 * x * y
    q[4] += m * 3.0 * x * z
    q[5] += m * 3.0 * y * z


@njit(cache=True)
def _internal_moments(is_leaf, next_node, mass, com, quadrupole, max_softening, box_min,
                      box_max):
    """Moments of internal nodes from their children, bottom-up (reverse pre-order)."""
    n_nodes = is_leaf.shape[0]
    for node in range(n_nodes - 1, -1, -1):
        if is_leaf[node]:
            continue
        end = next_node[node]
        if end < 0:
            end = n_nodes
        _start_node(node, node + 1, box_min, box_max, mass, com, max_softening, box_min,
                    box_max)
        child = node + 1
        while child != end:
            _add_member(node, child, mass, com, max_softening, box_min, box_max, mass, com,
                        max_softening, box_min, box_max)
            child = next_node[child]
            if child < 0:
                child = n_nodes
        _finish_node(node, mass, com, quadrupole)
        q = quadrupole[node]
        child = node + 1
        while child != end:
            for c in range(6):
                q[c] += quadrupole[child, c]
            _add_point_quadrupole(q, mass[child], com[child, 0] - com[node, 0],
                                  com[child, 1] - com[node, 1], com[child, 2] - com[node, 2])
            child = next_node[child]
            if child < 0:
                child = n_nodes


@njit(cache=True, parallel=True)
def gather_rows(source, order):
    """``source[order]`` for an (N, 3) array, in parallel."""
    out = np.empty((order.shape[0], source.shape[1]), dtype=source.dtype)
    for k in prange(order.shape[0]):
        for d in range(source.shape[1]):
            out[k, d] = source[order[k], d]
    return out


@njit(cache=True, parallel=True)
def gather(source, order):
    """``source[order]`` for an (N,) array, in parallel."""
    out = np.empty(order.shape[0], dtype=source.dtype)
    for k in prange(order.shape[0]):
        out[k] = source[order[k]]
    return out


def _tree_data(positions, masses, softening, order, first, count, is_leaf, next_node):
    """The particle data in tree order and the moments of every node (leaves from their
    particles, then internal nodes bottom-up): ``(positions, masses, softening, moments)``
    with moments ``(mass, com, quadrupole, max_softening, box_min, box_max)``."""
    tree_positions = gather_rows(positions, order)
    tree_masses = gather(masses, order)
    tree_softening = gather(softening, order)
    n_nodes = first.shape[0]
    moments = (np.empty(n_nodes), np.empty((n_nodes, 3)), np.empty((n_nodes, 6)),
               np.empty(n_nodes), np.empty((n_nodes, 3)), np.empty((n_nodes, 3)))
    _leaf_moments(is_leaf, first, count, tree_positions, tree_masses, tree_softening, *moments)
    _internal_moments(is_leaf, next_node, *moments)
    return tree_positions, tree_masses, tree_softening, moments


def build_tree(positions, masses, softening, leaf_size=8) -> Tree:
    """Build the octree over all particles.

    Parameters
    ----------
    positions : (N, 3) array_like of float
        Particle positions.
    masses : (N,) array_like of float
        Particle masses (positive).
    softening : float or (N,) array_like of float
        Plummer-equivalent softening epsilon (>= 0); the spline support is 2.8 epsilon.
    leaf_size : int, optional
        Largest number of particles in a leaf (default 8).

    Returns
    -------
    Tree
        The tree, with node moments and the particle data in tree order.
    """
    positions = np.ascontiguousarray(positions, dtype=np.float64)
    n = positions.shape[0] if positions.ndim == 2 else 0
    if positions.ndim != 2 or positions.shape[1] != 3 or n == 0:
        raise ValueError(f"positions must have shape (N, 3) with N >= 1, got {positions.shape}")
    masses = np.ascontiguousarray(np.broadcast_to(np.asarray(masses, dtype=np.float64), (n,)))
    softening = np.ascontiguousarray(
        np.broadcast_to(np.asarray(softening, dtype=np.float64), (n,)))
    leaf_size = int(leaf_size)
    if leaf_size < 1:
        raise ValueError(f"leaf_size must be >= 1, got {leaf_size}")
    low, high = coordinate_bounds(positions)
    extent = float(np.max(high - low))
    # Pad the cube so the highest coordinate still quantises inside it.
    cube_size = extent * (1.0 + 1e-9) if extent > 0 else 1.0
    origin = low - 1e-12 * max(cube_size, 1.0)
    cube_size += 2e-12 * max(cube_size, 1.0)
    keys = morton_keys(positions, origin, cube_size)
    # Quicksort: 3-4x faster than a stable sort here; ties (equal keys) may go in any order.
    order = np.argsort(keys).astype(np.int64)
    sorted_keys = keys[order]
    first, count, parent, is_leaf, center, half_width = _build_topology(
        sorted_keys, leaf_size, origin, cube_size)
    next_node = _link_nodes(parent)
    tree_positions, tree_masses, tree_softening, (mass, com, quadrupole, max_softening,
                                                  box_min, box_max) = _tree_data(
        positions, masses, softening, order, first, count, is_leaf, next_node)
    return Tree(order=order, center=center, half_width=half_width, first=first, count=count,
                next_node=next_node, is_leaf=is_leaf, parent=parent, mass=mass, com=com,
                quadrupole=quadrupole, max_softening=max_softening, box_min=box_min,
                box_max=box_max, positions=tree_positions, masses=tree_masses,
                softening=tree_softening)


@njit(cache=True, parallel=True)
def _enclosing_half_width(center, half_width, box_min, box_max):
    """The cell half widths grown, about their fixed centres, to hold each node's tight box
    (a refitted node's particles may have drifted out of the Morton cell it was built as)."""
    out = np.empty(half_width.shape[0])
    for node in prange(half_width.shape[0]):
        w = half_width[node]
        for d in range(3):
            w = max(w, box_max[node, d] - center[node, d], center[node, d] - box_min[node, d])
        out[node] = w
    return out


def refit_tree(tree, positions, masses, softening) -> Tree:
    """The tree's topology over new positions: the same nodes and particle ranges, with the
    particle data gathered again and every moment recomputed (no sort, no new topology).

    Parameters
    ----------
    tree : Tree
        A tree as :func:`build_tree` made it: its topology and cells are kept, so the result
        depends on that tree and the new data alone (refitting a refit would grow the cells
        from the refit's).
    positions, masses, softening : as for :func:`build_tree`, same N.

    Returns
    -------
    Tree
        Exact moments (mass, centre of mass, quadrupole, largest softening, tight boxes) of the
        new positions. A node's cell keeps its centre; its half width grows where the node's
        particles have left the cell, so that the cell still holds them (the gravity walk's
        geometric tests stay conservative; the SPH searches use the tight boxes). The walks
        cost more as nodes overlap: the caller rebuilds from time to time
        (``Gravity: rebuild_frequency``; :mod:`galsph.simulation`).
    """
    positions = np.ascontiguousarray(positions, dtype=np.float64)
    n = tree.order.shape[0]
    if positions.shape != (n, 3):
        raise ValueError(f"refit_tree: positions must have shape ({n}, 3) like the tree, got "
                         f"{positions.shape}")
    masses = np.ascontiguousarray(np.broadcast_to(np.asarray(masses, dtype=np.float64), (n,)))
    softening = np.ascontiguousarray(
        np.broadcast_to(np.asarray(softening, dtype=np.float64), (n,)))
    tree_positions, tree_masses, tree_softening, (mass, com, quadrupole, max_softening,
                                                  box_min, box_max) = _tree_data(
        positions, masses, softening, tree.order, tree.first, tree.count, tree.is_leaf,
        tree.next_node)
    return tree._replace(
        half_width=_enclosing_half_width(tree.center, tree.half_width, box_min, box_max),
        mass=mass, com=com, quadrupole=quadrupole, max_softening=max_softening,
        box_min=box_min, box_max=box_max, positions=tree_positions, masses=tree_masses,
        softening=tree_softening)


@njit(cache=True)
def target_prefix(slot):
    """Running count of targets (``slot >= 0``) in tree order: ``prefix[k]`` targets before
    tree position k (length N + 1)."""
    prefix = np.empty(slot.shape[0] + 1, dtype=np.int64)
    prefix[0] = 0
    for k in range(slot.shape[0]):
        prefix[k + 1] = prefix[k] + (slot[k] >= 0)
    return prefix
