"""Barnes-Hut tree gravity: one walk per group of targets, monopole + quadrupole.

Purpose
-------
Accelerations and potentials of the *active* particles from all particles, with the octree of
:mod:`galsph.tree.build` (DESIGN §2.2). The walk is done once per **group** of targets (the
highest tree nodes holding at most ``group_size`` particles, consecutive small siblings merged,
restricted to groups containing active targets), not once per particle: the opening of every
node is decided against the bounding box of all the group's particles (so the forces do not
depend on which particles are active), so the resulting interaction list (particles to
sum directly, nodes to use as multipoles) is valid for every target in the group and is
shared by them. The list is copied into contiguous scratch buffers (structure of arrays) and
then evaluated for each target: the inner loops stream through memory and vectorise
(``fastmath``, ``error_model="numpy"``: numba's Python error model puts a zero check on every
division, which measured 3.5x slower loops), particles of opened leaves that lie beyond
every target's softening support join the (Newtonian) node list, and the per-node
decision cost is paid once per group instead of once per particle. Groups are processed in
parallel (``prange`` over chunks of groups, each chunk owning its scratch buffers). With a box
the same walk is TreePM's short range (minimum images, a cut; :mod:`galsph.gravity.shortrange`).

Opening criteria (a node is *opened* -- its children, or for a leaf its particles, are used --
when any of these holds; otherwise its multipole is accepted):

- the group's box intersects the node's cell extended to 0.6 l per axis around its centre
  (GADGET-2; so a node containing, or hugging, a target is always opened);
- the distance d from the node's centre of mass to the group's box is below the larger of the
  node's and the group's largest spline support (so accepted multipoles are Newtonian);
- geometric (Barnes & Hut 1986): ``l / d >= theta``, l the node's cell side; or
- relative (GADGET-2, Springel 2005 eq. 18): ``G M l^2 / d^4 >= alpha |a_old|``, with
  ``|a_old|`` the smallest previous-step acceleration among the group's active targets.

Because d is measured to the group's box rather than to each target, every target sees the
node at an opening angle no larger than the one tested: group walks are at least as accurate
as per-particle walks at the same theta.

Precision: the lists are built in float64, then each group's list is
rescaled (relative to the group's centre, in units of a length L and of the root's mass) and
summed in float32, eight entries per AVX2 instruction instead of four (the softened
particle sum branch-free): the node sum 0.68 against 1.52 ns per interaction in a
micro-benchmark, all the sums of a Plummer 1e6 step 1.07 -> 0.45 s, the whole gravity step
1.5-1.6x (docs/performance.md). Each target's sums are converted back and added in
float64. The change of the forces against the float64 sums (Plummer 2e5, theta 0.6): RMS
1.8e-7, largest 8.3e-6 of |a|, potentials 1.5e-7, the potential energy 3e-8 (float32's
approximate reciprocal square root) -- against the tree's own RMS error of 5e-4. A group whose
list float32 cannot hold safely takes the float64 sums: nodes spanning more than
:data:`~galsph.gravity.sums.FLOAT32_RANGE` in distance, softening below
1 / :data:`~galsph.gravity.sums.FLOAT32_SOFTENED` of the near region (close unsoftened
encounters). TreePM's short range does the same (:mod:`galsph.gravity.shortrange`) where
imaging a group's list about its centre gives every target's minimum image.

Multipoles are monopole plus traceless quadrupole about the centre of mass, pairs softened
with GADGET-2's spline; the list sums, in both precisions, are :mod:`galsph.gravity.sums`.

References
----------
Barnes & Hut (1986), Nature 324, 446; Barnes (1990), J. Comp. Phys. 87, 161 (grouped walks:
one interaction list per group of nearby particles); Springel (2005), MNRAS 364, 1105, §2.1.

Parameters read (passed in by the caller; defaults from :mod:`galsph.config`)
-----------------------------------------------------------------------------
``Gravity: opening, theta, alpha``.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import njit, prange

from galsph.config import PARAMETERS
from galsph.gravity.shortrange import (BOX_TRACE, IMAGE_REACH, image_about, node_boxes,
                                       scale_traces, target_sums, truncation_table)
from galsph.gravity.softening import SPLINE_SUPPORT_FACTOR, softened_potential
from galsph.gravity.sums import _scaled_nodes, _scaled_particles
from galsph.tree.build import target_prefix

OPENING_CRITERIA = {"geometric": 0, "relative": 1}
#: Largest number of particles sharing one gravity walk. Measured on 2 cores, Plummer 1e6,
#: theta 0.8: 32 and 64 within noise of each other, 8-16 and 128 slower (walk cost vs list
#: length). Tuned apart from :data:`galsph.sph.neighbours.SPH_GROUP_SIZE` (another walk, other
#: costs); the two agree today by measurement, not by construction.
GRAVITY_GROUP_SIZE = 32
#: Extension of a node's cell, in units of its side l, within which a target forces the node
#: open (GADGET-2 uses 0.6 l around the centre, i.e. 1.2 half widths).
BOX_EXTENSION = 0.6
#: c(u), s(u) of the short-range truncation (built once; :mod:`galsph.gravity.shortrange`).
TRUNCATION_TABLE = truncation_table()
TRUNCATION_TABLE32 = TRUNCATION_TABLE.astype(np.float32)


@njit(cache=True)
def _select_groups(first, count, is_leaf, next_node, parent, active_prefix, group_size):
    """Tree-order ranges of particles that share one walk.

    Candidates are the highest nodes with ``count <= group_size`` (or leaves); consecutive
    sibling candidates are merged while the total stays ``<= group_size`` (octree children
    are often far below the limit: merging measured ~2x fewer walks at group_size 32). Only
    ranges holding an active target are kept. Returns ``(group_first, group_count)``."""
    group_first = np.empty(first.shape[0], dtype=np.int64)
    group_count = np.empty(first.shape[0], dtype=np.int64)
    n_groups = 0
    current_lo = -1
    current_count = 0
    current_parent = -2
    node = 0
    while True:
        is_candidate = node >= 0 and (count[node] <= group_size or is_leaf[node])
        if node < 0 or is_candidate:
            merge = (node >= 0 and current_lo >= 0 and parent[node] == current_parent
                     and current_count + count[node] <= group_size)
            if merge:
                current_count += count[node]
            else:
                if current_lo >= 0 and (active_prefix[current_lo + current_count]
                                        > active_prefix[current_lo]):
                    group_first[n_groups] = current_lo
                    group_count[n_groups] = current_count
                    n_groups += 1
                if node < 0:
                    break
                current_lo = first[node]
                current_count = count[node]
                current_parent = parent[node]
            node = next_node[node]
        else:
            node = node + 1
    return group_first[:n_groups].copy(), group_count[:n_groups].copy()


@njit(cache=True)
def _grow(buffer, needed):
    """A copy of the (rows, capacity) scratch ``buffer`` with room for ``needed`` columns."""
    capacity = buffer.shape[1]
    while capacity < needed:
        capacity *= 2
    bigger = np.empty((buffer.shape[0], capacity))
    # element loops, not a slice assignment: numba compiles a slice assignment with its
    # shape-mismatch error path (string formatting), measured 1-3 s of a cold start
    for row in range(buffer.shape[0]):
        for column in range(buffer.shape[1]):
            bigger[row, column] = buffer[row, column]
    return bigger


# Columns of the packed node records the walk reads (one 128-byte row per node, so a visit
# touches two cache lines instead of one line in each of ten arrays; measured 2-3x faster walks).
_CENTER = 0      # 0..2 cell centre
_EXTENT = 3      # half side of the extended cell, BOX_EXTENSION * l
_COM = 4         # 4..6 centre of mass
_MASS = 7
_SUPPORT = 8     # largest spline support inside
_SIDE2 = 9       # l^2
_QUAD = 10       # 10..15 traceless quadrupole (xx, yy, zz, xy, xz, yz)
_RECORD = 16
# Integer columns: next node, first particle, particle count, leaf flag.
_NEXT = 0
_FIRST = 1
_COUNT = 2
_LEAF = 3


@njit(cache=True, parallel=True)
def _pack_nodes(tree):
    """Node data in walk order as one float record and one int record per node."""
    n_nodes = tree.mass.shape[0]
    records = np.empty((n_nodes, _RECORD))
    links = np.empty((n_nodes, 4), dtype=np.int64)
    for node in prange(n_nodes):
        for d in range(3):
            records[node, _CENTER + d] = tree.center[node, d]
            records[node, _COM + d] = tree.com[node, d]
        records[node, _EXTENT] = 2.0 * BOX_EXTENSION * tree.half_width[node]
        records[node, _MASS] = tree.mass[node]
        # Spline support of the largest softening: 2.8 max(eps) = max(2.8 eps) exactly
        # (rounding is monotonic), so the tree stores the softening, not the support.
        records[node, _SUPPORT] = SPLINE_SUPPORT_FACTOR * tree.max_softening[node]
        records[node, _SIDE2] = 4.0 * tree.half_width[node] ** 2
        for c in range(6):
            records[node, _QUAD + c] = tree.quadrupole[node, c]
        links[node, _NEXT] = tree.next_node[node]
        links[node, _FIRST] = tree.first[node]
        links[node, _COUNT] = tree.count[node]
        links[node, _LEAF] = 1 if tree.is_leaf[node] else 0
    return records, links


@njit(cache=True)
def _interaction_list(records, links, positions, masses, softening, bx0, by0, bz0, bx1, by1,
                      bz1, h_group, alpha_a, criterion, theta2, G, pbuf, nbuf, box_size, cut2,
                      boxes):
    """Stackless walk from the root for one group with box [b0, b1]: its interaction list.

    Particles of opened leaves go to ``pbuf`` (rows x, y, z, m, h), accepted nodes to ``nbuf``
    (rows com x, y, z, M, Q, and with ``boxes`` the trace T); particles of opened leaves
    that are beyond the softening support of every target are unsoftened and go to ``nbuf``
    as point masses (Q = 0, T = 0).
    Returns ``(n_p, n_n, n_far, d2_min)`` (``n_far`` of the ``n_n`` are such particles;
    ``d2_min`` the smallest squared distance of a ``nbuf`` entry to the group's box), or
    ``(-1, -1, 0, 0)`` if a buffer is full (the
    caller grows it and walks again: reassigning arrays inside this loop would cost numba
    reference counting on every node, measured 3x slower walks).

    ``boxes`` is None for isolated boundaries; an array (the tight particle box and trace of
    every node, :func:`galsph.gravity.shortrange.node_boxes`) makes this the short-range walk
    of TreePM: every distance is to the node's image nearest the group's centre (a shift by a
    multiple of ``box_size``, 0 otherwise); a node whose tight box is farther than the cut
    (``cut2`` = r_cut^2) from the group's box is skipped, unopened, as is a particle beyond
    it; a node larger than the cut is opened (only small nodes have one nearest image for
    every target). The test ``boxes is None`` is decided when numba compiles (its branch
    pruning of None arguments), so the isolated walk is compiled without the periodic code
    and gives the same bits as before it existed (measured: cached runs bit-identical)."""
    cap_p = pbuf.shape[1]
    cap_n = nbuf.shape[1]
    d2_min = np.inf
    n_p = 0
    n_n = 0
    n_far = 0
    gcx = 0.5 * (bx0 + bx1)
    gcy = 0.5 * (by0 + by1)
    gcz = 0.5 * (bz0 + bz1)
    inv_box = 1.0 / box_size
    node = 0
    while node >= 0:
        sx = 0.0
        sy = 0.0
        sz = 0.0
        if boxes is not None:
            ux = boxes[node, 0] - gcx
            uy = boxes[node, 1] - gcy
            uz = boxes[node, 2] - gcz
            gx = max(abs(ux - box_size * np.rint(ux * inv_box)) - boxes[node, 3] - (gcx - bx0),
                     0.0)
            gy = max(abs(uy - box_size * np.rint(uy * inv_box)) - boxes[node, 4] - (gcy - by0),
                     0.0)
            gz = max(abs(uz - box_size * np.rint(uz * inv_box)) - boxes[node, 5] - (gcz - bz0),
                     0.0)
            if gx * gx + gy * gy + gz * gz > cut2:
                node = links[node, _NEXT]
                continue
            sx = box_size * np.rint((records[node, 0] - gcx) * inv_box)
            sy = box_size * np.rint((records[node, 1] - gcy) * inv_box)
            sz = box_size * np.rint((records[node, 2] - gcz) * inv_box)
        extent = records[node, _EXTENT]
        ccx = records[node, 0] - sx
        ccy = records[node, 1] - sy
        ccz = records[node, 2] - sz
        open_node = (bx0 <= ccx + extent and bx1 >= ccx - extent
                     and by0 <= ccy + extent and by1 >= ccy - extent
                     and bz0 <= ccz + extent and bz1 >= ccz - extent)
        if not open_node:
            cx = records[node, _COM] - sx
            cy = records[node, _COM + 1] - sy
            cz = records[node, _COM + 2] - sz
            dx = max(bx0 - cx, 0.0, cx - bx1)
            dy = max(by0 - cy, 0.0, cy - by1)
            dz = max(bz0 - cz, 0.0, cz - bz1)
            d2 = dx * dx + dy * dy + dz * dz
            h = max(h_group, records[node, _SUPPORT])
            if d2 < h * h:
                open_node = True
            elif boxes is not None and records[node, _SIDE2] > cut2:
                open_node = True
            elif criterion == 0:
                open_node = records[node, _SIDE2] >= theta2 * d2
            else:
                open_node = G * records[node, _MASS] * records[node, _SIDE2] >= alpha_a * d2 * d2
        if open_node:
            if links[node, _LEAF]:
                k0 = links[node, _FIRST]
                c = links[node, _COUNT]
                if n_p + c > cap_p:
                    return -1, -1, n_far, 0.0
                if n_n + c > cap_n:
                    return -1, -1, n_far, 0.0
                for k in range(k0, k0 + c):
                    x = positions[k, 0]
                    y = positions[k, 1]
                    z = positions[k, 2]
                    if boxes is not None:
                        x -= box_size * np.rint((x - gcx) * inv_box)
                        y -= box_size * np.rint((y - gcy) * inv_box)
                        z -= box_size * np.rint((z - gcz) * inv_box)
                    h = max(h_group, SPLINE_SUPPORT_FACTOR * softening[k])
                    dx = max(bx0 - x, 0.0, x - bx1)
                    dy = max(by0 - y, 0.0, y - by1)
                    dz = max(bz0 - z, 0.0, z - bz1)
                    d2 = dx * dx + dy * dy + dz * dz
                    if boxes is not None and d2 > cut2:
                        continue
                    # d2 > 0: outside the group's box, so r > 0 for every target (with zero
                    # softening the group's own particles stay in the guarded particle list)
                    if d2 >= h * h and d2 > 0.0:
                        # Newtonian for every target of the group: a point-mass "node"
                        # (vectorised loop instead of the branchy softened one).
                        nbuf[0, n_n] = x
                        nbuf[1, n_n] = y
                        nbuf[2, n_n] = z
                        nbuf[3, n_n] = masses[k]
                        for q in range(6):
                            nbuf[4 + q, n_n] = 0.0
                        if boxes is not None:
                            nbuf[10, n_n] = 0.0
                        n_n += 1
                        n_far += 1
                        d2_min = min(d2_min, d2)
                    else:
                        pbuf[0, n_p] = x
                        pbuf[1, n_p] = y
                        pbuf[2, n_p] = z
                        pbuf[3, n_p] = masses[k]
                        pbuf[4, n_p] = SPLINE_SUPPORT_FACTOR * softening[k]
                        n_p += 1
                node = links[node, _NEXT]
            else:
                node = node + 1
        else:
            if n_n >= cap_n:
                return -1, -1, n_far, 0.0
            for c in range(4):
                nbuf[c, n_n] = records[node, _COM + c]
            for c in range(6):
                nbuf[4 + c, n_n] = records[node, _QUAD + c]
            if boxes is not None:
                nbuf[10, n_n] = boxes[node, BOX_TRACE]
            n_n += 1
            d2_min = min(d2_min, d2)
            node = links[node, _NEXT]
    return n_p, n_n, n_far, d2_min


@njit(cache=True, parallel=True)
def _walk_groups(tree, records, links, group_first, group_count, active_slot, acc_old_tree,
                 criterion, theta, alpha, G, n_chunks, acc, pot, box_size, r_s, r_cut, boxes,
                 table, table32, float32_sums):
    """Walk once per group, build its interaction list, evaluate it for its active targets.

    Results go to ``acc[slot]``, ``pot[slot]`` with ``slot = active_slot[tree position]``.
    Returns the numbers of particle-particle and particle-node interactions. With ``boxes``
    (not None: :func:`_interaction_list`) the list is cut at ``r_cut`` and evaluated with the
    erfc-truncated, minimum-image sums of :mod:`galsph.gravity.shortrange` (split scale
    ``r_s``, truncation ``table``)."""
    positions = tree.positions
    masses = tree.masses
    softening = tree.softening
    n_groups = group_first.shape[0]
    theta2 = theta * theta
    root_x = tree.center[0, 0]
    root_y = tree.center[0, 1]
    root_z = tree.center[0, 2]
    root_reach = tree.half_width[0]
    scale_m = tree.mass[0]
    cut2 = r_cut * r_cut
    inv_two_rs = 0.5 / r_s
    particle_counts = np.zeros(n_chunks, dtype=np.int64)
    node_counts = np.zeros(n_chunks, dtype=np.int64)
    for chunk in prange(n_chunks):
        pbuf = np.empty((5, 1024))
        nbuf = np.empty((11, 512))
        nbuf32 = np.empty((11, 512), dtype=np.float32)
        pbuf32 = np.empty((5, 1024), dtype=np.float32)
        n_particle_interactions = 0
        n_node_interactions = 0
        for g in range(chunk * n_groups // n_chunks, (chunk + 1) * n_groups // n_chunks):
            lo = group_first[g]
            hi = lo + group_count[g]
            # Bounding box and largest support of *all* the group's particles (so the list,
            # and the forces, do not depend on which of them are active), smallest old
            # acceleration of its active targets.
            bx0 = np.inf
            by0 = np.inf
            bz0 = np.inf
            bx1 = -np.inf
            by1 = -np.inf
            bz1 = -np.inf
            h_group = 0.0
            a_min = np.inf
            n_targets = 0
            for k in range(lo, hi):
                bx0 = min(bx0, positions[k, 0])
                by0 = min(by0, positions[k, 1])
                bz0 = min(bz0, positions[k, 2])
                bx1 = max(bx1, positions[k, 0])
                by1 = max(by1, positions[k, 1])
                bz1 = max(bz1, positions[k, 2])
                h_group = max(h_group, SPLINE_SUPPORT_FACTOR * softening[k])
                if active_slot[k] >= 0:
                    n_targets += 1
                    a_min = min(a_min, acc_old_tree[k])
            while True:
                n_p, n_n, n_far, d2_min = _interaction_list(
                    records, links, positions, masses, softening, bx0, by0, bz0, bx1, by1,
                    bz1, h_group, alpha * a_min, criterion, theta2, G, pbuf, nbuf, box_size,
                    cut2, boxes)
                if n_p >= 0:
                    break
                pbuf = _grow(pbuf, 2 * pbuf.shape[1])
                nbuf = _grow(nbuf, 2 * nbuf.shape[1])
            gcx = 0.5 * (bx0 + bx1)
            gcy = 0.5 * (by0 + by1)
            gcz = 0.5 * (bz0 + bz1)
            length = length_p = 0.0  # float32 scales of the node and particle lists (0: none)
            half_diagonal = 0.5 * np.sqrt((bx1 - bx0) ** 2 + (by1 - by0) ** 2
                                          + (bz1 - bz0) ** 2)
            # periodic: float32 only where the list imaged about the group's centre gives every
            # target its minimum image (shortrange.IMAGE_REACH)
            if float32_sums and (boxes is None
                                 or IMAGE_REACH * r_cut + half_diagonal < 0.5 * box_size):
                if pbuf32.shape[1] < n_p:
                    pbuf32 = np.empty((5, pbuf.shape[1]), dtype=np.float32)
                length_p = _scaled_particles(pbuf, n_p, gcx, gcy, gcz, half_diagonal, h_group,
                                             scale_m, pbuf32)
                if nbuf32.shape[1] < n_n:
                    nbuf32 = np.empty((11, nbuf.shape[1]), dtype=np.float32)
                if boxes is None:
                    # every node lies in the root cell: a bound on the list's farthest distance
                    ux = abs(gcx - root_x) + root_reach
                    uy = abs(gcy - root_y) + root_reach
                    uz = abs(gcz - root_z) + root_reach
                    r2_max = ux * ux + uy * uy + uz * uz
                else:
                    # in place: the float64 fallback's per-pair minimum image is unchanged by it
                    image_about(nbuf, n_n, gcx, gcy, gcz, box_size)
                    r2_max = (half_diagonal + 2.0 * IMAGE_REACH * r_cut) ** 2
                length = _scaled_nodes(nbuf, n_n, gcx, gcy, gcz, d2_min, r2_max, scale_m,
                                       nbuf32)
                if boxes is not None and length > 0.0:
                    scale_traces(nbuf, nbuf32, n_n, 1.0 / (scale_m * length * length))
            n_particle_interactions += n_targets * (n_p + n_far - 1)
            n_node_interactions += n_targets * (n_n - n_far)
            # Evaluate the shared list for each active target of the group.
            for k in range(lo, hi):
                slot = active_slot[k]
                if slot < 0:
                    continue
                xi = positions[k, 0]
                yi = positions[k, 1]
                zi = positions[k, 2]
                hi_k = SPLINE_SUPPORT_FACTOR * softening[k]
                pax, pay, paz, pphi, nax, nay, naz, nphi = target_sums(
                    xi, yi, zi, gcx, gcy, gcz, hi_k, masses[k] / scale_m, pbuf, pbuf32, n_p,
                    length_p, nbuf, nbuf32, n_n, length, scale_m, box_size, inv_two_rs, cut2,
                    table, table32)
                # The target itself is in the particle list (its leaf is always opened); it
                # adds no force and the potential m_i phi(0, h_i) (erfc(0) = 1), removed here
                # (the float32 particle sum removes it itself: _particle_sum32).
                self_phi = 0.0 if length_p > 0.0 else masses[k] * softened_potential(0.0, hi_k)
                acc[slot, 0] = G * (pax + nax)
                acc[slot, 1] = G * (pay + nay)
                acc[slot, 2] = G * (paz + naz)
                pot[slot] = G * (pphi + nphi - self_phi)
        particle_counts[chunk] = n_particle_interactions
        node_counts[chunk] = n_node_interactions
    return particle_counts.sum(), node_counts.sum()


@njit(cache=True, parallel=True)
def _scatter_active(order_rank, active, acc_old, n, active_slot, acc_old_tree):
    """Fill tree-order ``active_slot`` (-1: inactive) and ``acc_old_tree`` from ``active``."""
    for a in prange(active.shape[0]):
        k = order_rank[active[a]]
        active_slot[k] = a
        acc_old_tree[k] = acc_old[a]


@njit(cache=True, parallel=True)
def _inverse_permutation(order):
    """``rank`` with ``rank[order[k]] = k``."""
    rank = np.empty(order.shape[0], dtype=np.int64)
    for k in prange(order.shape[0]):
        rank[order[k]] = k
    return rank


def tree_gravity(tree, active, G, opening=None, theta=None, alpha=None, acc_old=None,
                 group_size=GRAVITY_GROUP_SIZE, box_size=None, r_s=None, r_cut=None,
                 float32_sums=True):
    """Tree accelerations and potentials of the active particles.

    Isolated by default; with ``box_size`` TreePM's short range (:mod:`galsph.gravity.shortrange`;
    :func:`galsph.gravity.treepm.treepm_gravity` adds the mesh).

    Parameters
    ----------
    tree : galsph.tree.Tree
        Octree over all particles (:func:`galsph.tree.build_tree`).
    active : (M,) array_like of int
        Sorted indices (original particle order) of the particles that receive forces.
    G : float
        Gravitational constant.
    opening : {"geometric", "relative"}, optional
        Opening criterion (default: ``Gravity:opening`` of :mod:`galsph.config`).
    theta : float, optional
        Geometric opening angle (default ``Gravity:theta``).
    alpha : float, optional
        Relative criterion tolerance (default ``Gravity:alpha``).
    acc_old : (M,) array_like of float, optional
        Previous-step acceleration magnitudes of the active particles, for
        ``opening="relative"``. Without it (or where an entry is not positive, as on a run's
        first step) a geometric pass at ``theta`` gives |a| first, as GADGET-2 does on its
        first step, and its work is in ``counts``.
    group_size : int, optional
        Largest number of particles sharing one walk (speed only, never accuracy).
    box_size : float, optional
        Side L of a periodic cube holding every particle in [0, L): the short-range walk.
        With the relative criterion pass ``acc_old`` of the *total* (tree + mesh) force: the
        geometric pass this function would make in its place sees the short range only.
    r_s, r_cut : float
        With ``box_size``: the split scale and the cut (r_cut < L / 2).
    float32_sums : bool, optional
        Sum the lists in float32 where they can be (default; module docstring and
        :mod:`galsph.gravity.shortrange`); False sums them in float64 (for the benchmarks'
        comparisons, and the tests).

    Returns
    -------
    acc : (M, 3) ndarray
        Accelerations of the active particles, in the order of ``active``.
    pot : (M,) ndarray
        Potentials of the active particles (self-interaction excluded).
    counts : dict
        ``particle_interactions`` and ``node_interactions`` (ints), ``groups`` (walks done).
    """
    defaults = PARAMETERS["Gravity"]
    opening = defaults["opening"][0] if opening is None else opening
    theta = defaults["theta"][0] if theta is None else float(theta)
    alpha = defaults["alpha"][0] if alpha is None else float(alpha)
    if opening not in OPENING_CRITERIA:
        raise ValueError(f"unknown opening criterion {opening!r}; options: "
                         f"{', '.join(OPENING_CRITERIA)}")
    criterion = OPENING_CRITERIA[opening]
    periodic = box_size is not None
    if periodic:
        box_size, r_s, r_cut = float(box_size), float(r_s), float(r_cut)
        if not (box_size > 0 and r_s > 0 and 0 < r_cut < 0.5 * box_size):
            raise ValueError(f"periodic tree: need box_size > 0, r_s > 0 and 0 < r_cut < L / 2, "
                             f"got {box_size!r}, {r_s!r}, {r_cut!r}")
        boxes = node_boxes(tree)
        table = TRUNCATION_TABLE
        table32 = TRUNCATION_TABLE32
    else:
        box_size, r_s, r_cut = 1.0, 1.0, 0.0
        boxes = table = table32 = None
    n = tree.order.shape[0]
    active = np.ascontiguousarray(active, dtype=np.int64)
    if active.ndim != 1 or (active.size and (active[0] < 0 or active[-1] >= n)):
        raise ValueError("active must be a sorted 1-d array of particle indices in [0, N)")
    first_counts = {}
    if criterion == 1:
        if acc_old is not None:
            acc_old = np.ascontiguousarray(acc_old, dtype=np.float64)
            if acc_old.shape != active.shape:
                raise ValueError(f"acc_old must have shape {active.shape}, got {acc_old.shape}")
        if acc_old is None or not np.all(acc_old > 0):
            first, _, first_counts = tree_gravity(
                tree, active, G, opening="geometric", theta=theta, group_size=group_size,
                box_size=box_size if periodic else None, r_s=r_s, r_cut=r_cut,
                float32_sums=float32_sums)
            acc_old = np.sqrt(np.einsum("ij,ij->i", first, first))
    else:
        acc_old = np.zeros(active.shape[0])
    rank = _inverse_permutation(tree.order)
    active_slot = np.full(n, -1, dtype=np.int64)
    acc_old_tree = np.zeros(n)
    _scatter_active(rank, active, acc_old, n, active_slot, acc_old_tree)
    active_prefix = target_prefix(active_slot)
    group_first, group_count = _select_groups(tree.first, tree.count, tree.is_leaf,
                                              tree.next_node, tree.parent, active_prefix,
                                              int(group_size))
    acc = np.zeros((active.shape[0], 3))
    pot = np.zeros(active.shape[0])
    n_chunks = max(1, min(group_first.shape[0], 64 * numba.get_num_threads()))
    records, links = _pack_nodes(tree)
    n_particle, n_node = _walk_groups(tree, records, links, group_first, group_count,
                                      active_slot, acc_old_tree, criterion, theta, alpha,
                                      float(G), n_chunks, acc, pot, box_size, r_s, r_cut,
                                      boxes, table, table32, bool(float32_sums))
    counts = {"particle_interactions": int(n_particle), "node_interactions": int(n_node),
              "groups": int(group_first.shape[0])}
    for name, value in first_counts.items():
        counts[name] += value
    return acc, pot, counts
