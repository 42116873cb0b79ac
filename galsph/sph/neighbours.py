"""SPH neighbour search on the shared octree: target groups, reach per node, candidate lists.

Purpose
-------
SPH uses the *same* octree as gravity (:mod:`galsph.tree.build`; DESIGN §1: one tree over all
particles, gas and dark matter). Neighbour finding is done once per **group** of targets (the
highest tree nodes holding at most ``group_size`` particles that contain an active gas
target), as the gravity walk does: a stackless walk from the root collects every gas particle
that can interact with any target of the group into a candidate list, which each target then
filters exactly (``r_ij < h``). The candidate list is in tree order, and a target's sums run
over the filtered list in that order, so results do not depend on the group's other members
(an active-subset call returns the same numbers as an all-active call).

Reach
-----
A particle ``j`` is a candidate of a group with bounding box B and search radius R when the
distance from B to ``j`` is below ``max(R, reach_j)``: the density pass uses ``reach_j = 0``
(gather: ``r_ij < h_i``), the force pass ``reach_j = h_j`` (``r_ij < max(h_i, h_j)``). A
node's reach is the largest reach of the gas inside it, computed bottom-up per call
(:func:`node_reach`); non-gas particles and nodes without gas have reach -1 and are skipped.

Periodic boxes
--------------
Positions must lie in [0, L) per axis (the caller wraps them; a box may be non-cubic). Box
distances take the nearest periodic image per axis, pair separations the minimum image. Open
boundaries use L = inf (the same code, no wrap). Minimum image requires h < L/2 on each axis.

References
----------
Barnes (1990), J. Comp. Phys. 87, 161 (grouped walks); Springel (2005), MNRAS 364, 1105, §3
(neighbour criterion r_ij < max(h_i, h_j) of the force loop).

Parameters read
---------------
None (``group_size`` is passed by the caller; default :data:`SPH_GROUP_SIZE`).
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np
from numba import njit, prange

from galsph.tree.build import coordinate_bounds, gather, gather_rows, target_prefix

#: Largest number of tree particles sharing one neighbour walk (speed only; results do not
#: depend on it). Measured on 2 cores, 1e5 perturbed lattice: 32-128 within noise, 16 is
#: ~15 % slower (force pass). Tuned apart from the gravity walk's
#: :data:`galsph.gravity.tree.GRAVITY_GROUP_SIZE`.
SPH_GROUP_SIZE = 32


@njit(cache=True, inline="always")
def minimum_image(dx, box_length, half_length):
    """Minimum-image separation along one axis (|dx| < L for positions in [0, L))."""
    if dx > half_length:
        return dx - box_length
    if dx < -half_length:
        return dx + box_length
    return dx


@njit(cache=True, inline="always")
def separation(xi, yi, zi, xj, yj, zj, lx, ly, lz, hx, hy, hz):
    """``(dx, dy, dz, r^2)`` of x_i - x_j, minimum image per axis (box lengths l, halves h as
    scalars: array loads in a vectorised loop would each need a run-time alias check)."""
    dx = minimum_image(xi - xj, lx, hx)
    dy = minimum_image(yi - yj, ly, hy)
    dz = minimum_image(zi - zj, lz, hz)
    return dx, dy, dz, dx * dx + dy * dy + dz * dz


@njit(cache=True, inline="always")
def _interval_gap(a0, a1, b0, b1, box_length):
    """Distance along one axis between intervals [a0, a1] and [b0, b1], nearest image."""
    gap = max(b0 - a1, a0 - b1, 0.0)
    # Images of [b0, b1] shifted by +L and -L (both intervals lie in [0, L)).
    gap = min(gap, max(b0 + box_length - a1, 0.0))
    return min(gap, max(a0 - b1 + box_length, 0.0))


@njit(cache=True, inline="always")
def node_distance2(lo, hi, box_min, box_max, node, box_size):
    """Squared distance from the box [lo, hi] to the bounding box of ``node``, nearest image."""
    d2 = 0.0
    for d in range(3):
        g = _interval_gap(lo[d], hi[d], box_min[node, d], box_max[node, d], box_size[d])
        d2 += g * g
    return d2


@njit(cache=True, parallel=True)
def _same_rows(positions, order, tree_positions):
    """Whether ``positions[order] == tree_positions`` (one parallel pass, no copy)."""
    differ = 0
    for k in prange(order.shape[0]):
        p = order[k]
        for d in range(3):
            if positions[p, d] != tree_positions[k, d]:
                differ += 1
    return differ == 0


@njit(cache=True, parallel=True)
def tree_order_field(order, n_gas, values, fill):
    """``values`` (over gas, original order) copied into tree order; ``fill`` for non-gas."""
    out = np.empty(order.shape[0])
    for k in prange(order.shape[0]):
        p = order[k]
        out[k] = values[p] if p < n_gas else fill
    return out


@njit(cache=True, parallel=True)
def _leaf_reach(first, count, is_leaf, particle_reach, reach):
    for node in prange(first.shape[0]):
        if is_leaf[node]:
            r = -1.0
            for k in range(first[node], first[node] + count[node]):
                r = max(r, particle_reach[k])
            reach[node] = r


@njit(cache=True)
def node_reach(first, count, is_leaf, parent, particle_reach):
    """Largest ``particle_reach`` inside each node (-1 for nodes without gas).

    Leaves from their particles (in parallel), then bottom-up: nodes are numbered in
    pre-order, so every descendant of a node has a larger number and a reverse sweep that
    pushes each node's value to its parent finishes a node before it is pushed."""
    n_nodes = first.shape[0]
    reach = np.full(n_nodes, -1.0)
    _leaf_reach(first, count, is_leaf, particle_reach, reach)
    for node in range(n_nodes - 1, 0, -1):
        p = parent[node]
        reach[p] = max(reach[p], reach[node])
    return reach


@njit(cache=True)
def select_groups(first, count, is_leaf, next_node, active_prefix, group_size):
    """Tree-order ranges ``(group_first, group_count)`` sharing one neighbour walk.

    The highest nodes with ``count <= group_size`` (or leaves) that hold at least one active
    target (``active_prefix`` is the running count of targets in tree order)."""
    group_first = np.empty(first.shape[0], dtype=np.int64)
    group_count = np.empty(first.shape[0], dtype=np.int64)
    n_groups = 0
    node = 0
    while node >= 0:
        if count[node] <= group_size or is_leaf[node]:
            lo = first[node]
            hi = lo + count[node]
            if active_prefix[hi] > active_prefix[lo]:
                group_first[n_groups] = lo
                group_count[n_groups] = count[node]
                n_groups += 1
            node = next_node[node]
        else:
            node = node + 1
    return group_first[:n_groups].copy(), group_count[:n_groups].copy()


#: Relative slack of the candidate test of :func:`gather_candidates` on the squared
#: distance. The test is a cheaper formula than the per-pair one (the distance to the
#: group's box from its centre and half-widths), so rounding may differ by a few ulp of the
#: coordinates; the slack keeps every true neighbour a candidate (for coordinates up to
#: ~1e8 search radii). Extra candidates cost a test each and never change a sum: the
#: per-pair tests decide.
CANDIDATE_SLACK = 1.000001
#: Nodes of at most this many particles are not descended: their particles are tested in
#: one vectorised pass (speed only; the candidates do not depend on it). Measured on 2
#: cores, 1e5 perturbed lattice: the walk visits ~3x fewer nodes than at the leaves (8).
BUCKET = 64


@njit(cache=True)
def gather_candidates(box_min, box_max, next_node, is_leaf, first, count, reach, positions,
                      particle_reach, lo, hi, radius, box_size, out, flags):
    """Stackless walk: tree positions of gas within ``max(radius, reach_j)`` of box [lo, hi].

    Writes them, in tree order, to ``out`` (``flags`` is scratch of the same length) and
    returns their number, or -1 if ``out`` is full (the caller grows it and walks again).
    Nodes of at most :data:`BUCKET` particles (and leaves) have their particles tested in
    one branch-free pass and compacted."""
    capacity = out.shape[0]
    # the group's box as centre and half-widths, for the particle test
    cx = 0.5 * (lo[0] + hi[0])
    cy = 0.5 * (lo[1] + hi[1])
    cz = 0.5 * (lo[2] + hi[2])
    wx = 0.5 * (hi[0] - lo[0])
    wy = 0.5 * (hi[1] - lo[1])
    wz = 0.5 * (hi[2] - lo[2])
    lx, ly, lz = box_size[0], box_size[1], box_size[2]
    hx, hy, hz = 0.5 * lx, 0.5 * ly, 0.5 * lz
    n = 0
    node = 0
    while node >= 0:
        node_r = reach[node]
        if node_r < 0.0:
            node = next_node[node]
            continue
        rr = max(radius, node_r)
        if node_distance2(lo, hi, box_min, box_max, node, box_size) >= rr * rr:
            node = next_node[node]
            continue
        if not is_leaf[node] and count[node] > BUCKET:
            node = node + 1
            continue
        k0 = first[node]
        m = count[node]
        if n + m > capacity:
            return -1
        for j in range(m):
            k = k0 + j
            pr = particle_reach[k]
            rk = max(radius, pr)
            gx = max(abs(minimum_image(positions[k, 0] - cx, lx, hx)) - wx, 0.0)
            gy = max(abs(minimum_image(positions[k, 1] - cy, ly, hy)) - wy, 0.0)
            gz = max(abs(minimum_image(positions[k, 2] - cz, lz, hz)) - wz, 0.0)
            flags[j] = (pr >= 0.0) & (gx * gx + gy * gy + gz * gz
                                      < rk * rk * CANDIDATE_SLACK)
        for j in range(m):
            out[n] = k0 + j
            n += flags[j]
        node = next_node[node]
    return n


@njit(cache=True)
def group_box(positions, h, slot, start, stop, lo, hi):
    """Bounding box ``[lo, hi]`` (written) and largest ``h`` (returned) of a group's targets.

    The targets are the tree positions ``start .. stop - 1`` with ``slot >= 0``; a group
    without one gets the empty box (inf, -inf) and radius 0."""
    radius = 0.0
    for d in range(3):
        lo[d] = np.inf
        hi[d] = -np.inf
    for k in range(start, stop):
        if slot[k] < 0:
            continue
        radius = max(radius, h[k])
        for d in range(3):
            lo[d] = min(lo[d], positions[k, d])
            hi[d] = max(hi[d], positions[k, d])
    return radius


@njit(cache=True)
def gather_group(box_min, box_max, next_node, is_leaf, first, count, reach, positions,
                 particle_reach, lo, hi, radius, box_size, index, flags):
    """:func:`gather_candidates` into ``index``, both buffers doubled until the candidates
    fit.

    Returns ``(n, index, flags)``: the number of candidates and the (possibly new) arrays;
    the caller sizes its per-candidate buffers to ``index.shape[0]``."""
    while True:
        n = gather_candidates(box_min, box_max, next_node, is_leaf, first, count, reach,
                              positions, particle_reach, lo, hi, radius, box_size, index, flags)
        if n >= 0:
            return n, index, flags
        index = np.empty(2 * index.shape[0], dtype=np.int64)
        flags = np.empty(2 * flags.shape[0], dtype=np.bool_)


@njit(cache=True)
def gather_into(out, values, index, n):
    """``out[c] = values[index[c]]`` for c < n (one candidate row of a group, a gather)."""
    for c in range(n):
        out[c] = values[index[c]]


@njit(cache=True)
def compact(keep, n, out):
    """The positions ``c < n`` where ``keep[c]`` (bool) is True, in order, into ``out``;
    returns their number (branch-free: every position is written, the count advances by the
    flag)."""
    m = 0
    for c in range(n):
        out[m] = c
        m += keep[c]
    return m


@njit(cache=True, parallel=True)
def active_slots(order, active):
    """Tree-order array: output slot of each active particle, -1 elsewhere."""
    n = order.shape[0]
    rank = np.empty(n, dtype=np.int64)
    for k in prange(n):
        rank[order[k]] = k
    slot = np.full(n, -1, dtype=np.int64)
    for a in prange(active.shape[0]):
        slot[rank[active[a]]] = a
    return slot


class Walk(NamedTuple):
    """What a grouped walk over the targets needs (:func:`prepare_walk`), in tree order.

    Attributes
    ----------
    reach : (n_nodes,) float64
        Largest particle reach inside each node (:func:`node_reach`).
    slot : (N,) int64
        Output slot of each target, -1 elsewhere (:func:`active_slots`).
    group_first, group_count : (n_groups,) int64
        Tree-order ranges of the target groups (:func:`select_groups`).
    n_chunks : int
        Chunks of groups for ``prange`` (many per thread, so uneven groups balance).
    """

    reach: np.ndarray
    slot: np.ndarray
    group_first: np.ndarray
    group_count: np.ndarray
    n_chunks: int


def prepare_walk(tree, targets, particle_reach, group_size) -> Walk:
    """Common driver work of the density, force and limiter passes: node reach, tree-order
    slots of the ``targets`` (original particle indices) and the target groups."""
    reach = node_reach(tree.first, tree.count, tree.is_leaf, tree.parent, particle_reach)
    slot = active_slots(tree.order, targets)
    prefix = target_prefix(slot)
    group_first, group_count = select_groups(tree.first, tree.count, tree.is_leaf,
                                             tree.next_node, prefix, int(group_size))
    n_chunks = max(1, min(group_first.shape[0], 64 * numba.get_num_threads()))
    return Walk(reach, slot, group_first, group_count, n_chunks)


def validate_common(tree, positions, velocities, masses, active, n_gas, kernel_id, box_size,
                    check_tree=True):
    """Shared input checks of the density and force drivers, and their dtype coercion.

    Returns ``(active, box_size, velocities, masses)``: int64 active indices, a float (3,)
    box (inf if open), and the velocities and masses of all particles in tree order
    (contiguous float64). ``check_tree=False`` skips the O(N) checks that the tree was made
    over ``positions`` (wrapped into the box): the integrator's own calls, whose tree is."""
    from galsph.sph.kernels import KERNELS

    n = tree.order.shape[0]
    positions = np.asarray(positions)
    if positions.shape != (n, 3):
        raise ValueError(f"positions must have shape ({n}, 3) like the tree, got "
                         f"{positions.shape}")
    if np.asarray(masses).shape != (n,):
        raise ValueError(f"masses must have shape ({n},), got {np.asarray(masses).shape}")
    if check_tree and not _same_rows(positions, tree.order, tree.positions):
        raise ValueError("positions differ from the positions the tree was built on; "
                         "rebuild the tree over the current positions")
    n_gas = int(n_gas)
    if not 0 <= n_gas <= n:
        raise ValueError(f"n_gas must be in [0, {n}], got {n_gas}")
    active = np.ascontiguousarray(active, dtype=np.int64)
    if active.ndim != 1:
        raise ValueError("active must be a 1-d array of gas particle indices")
    if active.size:
        if active[0] < 0 or active[-1] >= n_gas or np.any(np.diff(active) <= 0):
            raise ValueError(f"active must be sorted, unique gas indices in [0, {n_gas})")
    if not 0 <= int(kernel_id) < len(KERNELS):
        raise ValueError(f"unknown kernel id {kernel_id}; ids: "
                         + ", ".join(f"{k.id} ({k.name})" for k in KERNELS.values()))
    if box_size is None:
        box = np.full(3, np.inf)
    else:
        box = np.asarray(box_size, dtype=np.float64)
        box = np.broadcast_to(box, (3,)).copy()
        if np.any(~np.isfinite(box)) or np.any(box <= 0):
            raise ValueError(f"box_size must be three positive lengths, got {box_size}")
        if check_tree:
            low, high = coordinate_bounds(tree.positions)
            if (low < 0).any() or (high > box).any():
                raise ValueError("periodic positions must be wrapped into [0, box_size) per "
                                 "axis")
    velocities = np.ascontiguousarray(velocities, dtype=np.float64)
    if velocities.shape != (n, 3):
        raise ValueError(f"velocities must have shape ({n}, 3), got {velocities.shape}")
    masses = np.ascontiguousarray(masses, dtype=np.float64)
    return active, box, gather_rows(velocities, tree.order), gather(masses, tree.order)
