"""Time-step limiter support: the smallest time bin among each gas particle's neighbours.

Purpose
-------
Saitoh & Makino (2009, ApJ 697, L99) showed that individual time steps break down in strong
shocks running into cold gas: a particle on a long step does not notice the shock until its
step ends. Their cure keeps every particle's bin within a fixed number of levels of its
neighbours' (here 2, i.e. a factor 4 in step) and wakes up particles whose neighbours drop to
short steps. Both need, for each gas particle, the smallest bin among its SPH neighbours
(``r_ij < max(h_i, h_j)``, the force-loop criterion); this module computes that on the shared
tree, reusing the neighbour walk of :mod:`galsph.sph.neighbours`. The integrator
(:mod:`galsph.simulation`) applies the rule.

References
----------
Saitoh & Makino (2009); Durier & Dalla Vecchia (2012), MNRAS 419, 465 (limiter and wake-up
with energy conservation).

Parameters read
---------------
None (``TimeIntegration: limiter`` is read by the simulation).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from galsph.sph.neighbours import (SPH_GROUP_SIZE, gather_group, group_box, prepare_walk,
                                   separation, tree_order_field)


@njit(cache=True)
def _smallest_bin(xi, yi, zi, h_i, own_bin, cand, bins, n_c, lx, ly, lz):
    """Smallest bin among the candidates (rows x, y, z, h of ``cand``, their ``bins``) with
    ``r^2 < max(h_i, h_j)^2``, and ``own_bin``. One branch-free pass over integer bins (it
    vectorises without fast-math flags; the pair test's arithmetic is the same as before)."""
    hx, hy, hz = 0.5 * lx, 0.5 * ly, 0.5 * lz
    smallest = own_bin
    for c in range(n_c):
        _, _, _, r2 = separation(xi, yi, zi, cand[0, c], cand[1, c], cand[2, c], lx, ly, lz,
                                 hx, hy, hz)
        h_ij = max(h_i, cand[3, c])
        smallest = min(smallest, bins[c] if r2 < h_ij * h_ij else own_bin)
    return smallest


@njit(cache=True, parallel=True)
def _min_bins(positions, h_tree, slot, candidate_reach, bin_tree, box_min, box_max,
              next_node, is_leaf, first, count, reach, group_first, group_count, box_size,
              n_chunks, out_tree):
    """Per group of targets: one candidate gather, the candidates' rows copied (a gather per
    row), then :func:`_smallest_bin` per target."""
    n_groups = group_first.shape[0]
    for chunk in prange(n_chunks):
        index = np.empty(256, dtype=np.int64)
        flags = np.empty(256, dtype=np.bool_)
        cand = np.empty((4, 256))
        bins = np.empty(256, dtype=np.int64)
        lo = np.empty(3)
        hi = np.empty(3)
        for g in range(chunk * n_groups // n_chunks, (chunk + 1) * n_groups // n_chunks):
            lo_k = group_first[g]
            hi_k = lo_k + group_count[g]
            radius = group_box(positions, h_tree, slot, lo_k, hi_k, lo, hi)
            if radius == 0.0:
                continue
            n_c, index, flags = gather_group(
                box_min, box_max, next_node, is_leaf, first, count, reach, positions,
                candidate_reach, lo, hi, radius, box_size, index, flags)
            if cand.shape[1] < index.shape[0]:
                cand = np.empty((4, index.shape[0]))
                bins = np.empty(index.shape[0], dtype=np.int64)
            for d in range(3):
                for c in range(n_c):
                    cand[d, c] = positions[index[c], d]
            for c in range(n_c):
                cand[3, c] = h_tree[index[c]]
            for c in range(n_c):
                bins[c] = np.int64(bin_tree[index[c]])
            for k in range(lo_k, hi_k):
                if slot[k] < 0:
                    continue
                out_tree[k] = _smallest_bin(
                    positions[k, 0], positions[k, 1], positions[k, 2], h_tree[k],
                    np.int64(bin_tree[k]), cand, bins, n_c, box_size[0], box_size[1],
                    box_size[2])


def min_neighbour_bin(tree, smoothing_length, time_bin, n_gas, box_size=None, targets=None,
                      candidates=None, group_size=SPH_GROUP_SIZE):
    """Smallest time bin among gas neighbours (``r_ij < max(h_i, h_j)``, itself included).

    Parameters
    ----------
    tree : galsph.tree.Tree
        The shared octree over the current positions.
    smoothing_length : (n_gas,) array
        Kernel support radii of the gas.
    time_bin : (n_gas,) int array
        Current bins of the gas.
    n_gas : int
    box_size : None or (3,) array
        Periodic box (None: open).
    targets : None or sorted int array
        Gas particles to compute it for (default: all gas).
    candidates : None or (n_gas,) bool array
        Only these gas particles count as neighbours (default: all). The limiter's wake-up
        pass uses the active ones, so a step with few active particles walks little of the
        tree.

    Returns
    -------
    (n_gas,) int64 array in particle order: the smallest bin, or the particle's own bin when it
    is not a target (or has no candidate neighbour).
    """
    n_gas = int(n_gas)
    time_bin = np.asarray(time_bin, np.int64)
    targets = np.arange(n_gas) if targets is None else np.asarray(targets, np.int64)
    box = np.full(3, np.inf) if box_size is None else \
        np.broadcast_to(np.asarray(box_size, np.float64), (3,)).copy()
    smoothing_length = np.asarray(smoothing_length, np.float64)
    h_tree = tree_order_field(tree.order, n_gas, smoothing_length, -1.0)
    reach_values = smoothing_length if candidates is None else \
        np.where(candidates, smoothing_length, -1.0)
    candidate_reach = tree_order_field(tree.order, n_gas, reach_values, -1.0)
    bin_tree = tree_order_field(tree.order, n_gas, time_bin.astype(np.float64), 0.0)
    walk = prepare_walk(tree, targets, candidate_reach, group_size)
    out_tree = bin_tree.copy()
    _min_bins(tree.positions, h_tree, walk.slot, candidate_reach, bin_tree, tree.box_min,
              tree.box_max, tree.next_node, tree.is_leaf, tree.first, tree.count, walk.reach,
              walk.group_first, walk.group_count, box, walk.n_chunks, out_tree)
    result = time_bin[:n_gas].copy()
    gas = tree.order < n_gas
    result[tree.order[gas]] = out_tree[gas].astype(np.int64)
    return result
