"""The short-range half of TreePM: the erfc-truncated pair and multipole sums of the tree walk.

Purpose
-------
DESIGN §2.2, Springel (2005) §2.3: in a periodic box the tree sums only the short-range part
of the Gaussian split of the potential (the mesh, :mod:`galsph.gravity.mesh`, adds the
rest). For a point mass m at distance r, with u = r / (2 r_s),

    phi_short(r) = -G m erfc(u) / r,                                     (Springel 2005, eq. 21)
    a_short(r)   = -G m r_vec / r^3 [erfc(u) + (2 u / sqrt(pi)) exp(-u^2)],

i.e. GADGET's factors: the (softened) Newtonian force times ``erfc(u) + r / (r_s sqrt(pi))
exp(-u^2)`` and the (softened) potential times ``erfc(u)``. Pairs use the minimum image.
Each target leaves out every pair (and node centre of mass) beyond r_cut, as GADGET-2 does,
whatever else its group's interaction list holds: the force then depends on the target's
surroundings only. (Summing the whole group list instead measured 1.2e-2 G m / d^2 of
spurious force on a 16^3 lattice, whose sqrt(2) d shell lies at 1.006 r_cut and entered the
lists of some targets and not of their mirror images.)

Multipoles of the truncated kernel. The tree's nodes carry the mass M, the traceless
quadrupole Q_ab = sum m (3 s_a s_b - s^2 delta_ab) about the centre of mass and, for this
kernel, the trace of the second moment, T = sum m s^2 (the kernel psi(r) = erfc(u) / r is not
harmonic, so the trace no longer drops out as it does for 1 / r). With the radial derivatives
D_{n+1} = (1 / r) dD_n / dr of D_0 = psi, which for this kernel are (c = erfc(u),
s = (2 u / sqrt(pi)) exp(-u^2))

    D_0 =   c / r,
    D_1 = - (c + s) / r^3,
    D_2 =   3 (c + s (1 + 2 u^2 / 3)) / r^5,
    D_3 = -15 (c + s (1 + 2 u^2 / 3 + 4 u^4 / 15)) / r^7

(the Newtonian 1, 1/r^3, 3/r^5, 15/r^7 for r_s -> infinity), the expansion of
sum_j m_j psi(|r - s_j|) to second order about the centre of mass is

    M D_0 + (1/6) D_2 (r.Q.r) + (T / 6) (D_2 r^2 + 3 D_1),

and the potential and acceleration of a node at r = x_target - com are

    phi / G = -[M D_0 + (1/6) D_2 (r.Q.r) + (T/6) (D_2 r^2 + 3 D_1)],
    a / G   =  [M D_1 + (1/6) D_3 (r.Q.r) + (T/6) (D_3 r^2 + 5 D_2)] r + (1/3) D_2 Q.r,

which reduce to the isolated walk's monopole + quadrupole (:mod:`galsph.gravity.tree`) for
r_s -> infinity (there D_2 r^2 + 3 D_1 = 0 = D_3 r^2 + 5 D_2). The trace term is the
Laplacian of psi, exp(-u^2) / (2 sqrt(pi) r_s^3) per unit T / 6. It matters: TreePM against
Ewald (``scripts/bench_periodic.py``, N = 2e4, defaults) errs by RMS 1.65e-3 with it and
5.2e-3 without it (theta 0.6; 2.7e-3 and 9.2e-3 at theta 0.8).

Speed: numba has no vector erfc or exp (no SVML here); calling them per pair made the
short-range walk 3.8x slower (0.30 s against 0.078 s on a clustered box of 1.5e4 particles,
where the isolated walk takes 0.027 s), so c(u) and s(u) are read from a table
(:func:`truncation_table`, linear interpolation in steps of 1/1024 in u: error below 3e-7 of
the factors, far under the mesh's ~3e-3), as GADGET-2 tabulates its factors. The table ends
at u = 8 (erfc(8) = 1e-29) with zeros, so list entries beyond the cut read zero.

Precision: as the isolated walk (:mod:`galsph.gravity.tree`), each group's list is summed
in float32 (:func:`galsph.gravity.sums._particle_sum32` with the table arguments,
:func:`truncated_node_sum32`: twice the entries per vector instruction, the table as
float32), after imaging it about the group's centre, which is every target's minimum image
while r_cut + w + the group's half diagonal < L / 2 (:data:`IMAGE_REACH`), so the sums need
no image per pair; lists that fail this or the isolated walk's float32 range tests take the
float64 sums above. Measured on 2 cores, clustered box of 1e5 (``scripts/bench_periodic.py``):
the walk 0.418 -> 0.276 s, |a| changed by RMS 2.7e-7 (largest 1.2e-5) against TreePM's RMS
error of 1.6e-3 against Ewald. Conditionals inside these loops (the cut, the table lookup as
an ``inline="always"`` helper, the spline's branches) kept them scalar: the cut is now a
factor of 0 or 1 (float32) or a select (float64), the lookup a plain function LLVM inlines.

numba's disk cache does not see a change here from the walk that inlines these sums
(:func:`galsph.gravity.tree._walk_groups` is cached by ``tree.py``'s own date): after editing
this module, delete ``galsph/gravity/__pycache__/tree.*``.

References
----------
Springel (2005), MNRAS 364, 1105, §2.3, eqs. 20-22; Hernquist (1987), ApJS 64, 715
(quadrupole expansion); Springel, Yoshida & White (2001), eq. A2 (softening).

Parameters read: none (``r_s`` and the box reach the walk through
:func:`galsph.gravity.tree.tree_gravity`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from galsph.gravity.softening import softened_force_factor, softened_potential
from galsph.gravity.sums import (TABLE_STEPS_PER_UNIT, _node_sum, _node_sum32, _particle_sum,
                                 _particle_sum32, truncation_functions32, unscaled)

TWO_OVER_SQRT_PI = 2.0 / math.sqrt(math.pi)

# Columns of the per-node record of the periodic walk (beside tree.py's packed records).
BOX_CENTER = 0   # 0..2 centre of the node's tight particle box
BOX_HALF = 3     # 3..5 its half sides
BOX_TRACE = 6    # trace of the second moment about the centre of mass, sum m |x - com|^2
BOX_RECORD = 8


#: Where the truncation table ends (zeros from there on); its steps per unit u,
#: TABLE_STEPS_PER_UNIT, are defined in :mod:`galsph.gravity.sums` for its float32 lookup.
TABLE_END = 8.0


def truncation_table():
    """``c(u) = erfc(u)`` and ``s(u) = (2 u / sqrt(pi)) exp(-u^2)`` at u = k / 1024, k = 0 ..
    8 * 1024 + 1, as an (n, 2) array (c, s side by side: one cache line per lookup); the last
    two rows are 0, so a clamped lookup past the end reads 0."""
    u = np.arange(int(TABLE_END * TABLE_STEPS_PER_UNIT) + 2) / TABLE_STEPS_PER_UNIT
    table = np.empty((u.size, 2))
    table[:, 0] = [math.erfc(x) for x in u]
    table[:, 1] = TWO_OVER_SQRT_PI * u * np.exp(-u * u)
    table[-2:] = 0.0
    return table


@njit(cache=True, fastmath=True, error_model="numpy")
def truncation_functions(table, u):
    """``(c, s)`` = (erfc(u), (2 u / sqrt(pi)) exp(-u^2)) by linear interpolation in
    :func:`truncation_table`; GADGET's short-range factors are ``c + s`` (force) and ``c``
    (potential), Springel (2005), eq. 21."""
    x = min(u * TABLE_STEPS_PER_UNIT, table.shape[0] - 2.0)
    k = int(x)
    f = x - k
    return (table[k, 0] + f * (table[k + 1, 0] - table[k, 0]),
            table[k, 1] + f * (table[k + 1, 1] - table[k, 1]))


@njit(cache=True, fastmath=True, error_model="numpy")
def truncated_particle_sum(xi, yi, zi, hi, pbuf, n_p, box_size, inv_two_rs, cut2, table):
    """Softened, erfc-truncated sum over the particle part of an interaction list, minimum
    image, pairs beyond the cut (r^2 > ``cut2``) left out (per unit G). Rows of ``pbuf``: x,
    y, z, m, h. Returns (ax, ay, az, phi); a pair at r = 0 with zero softening (the target
    itself) is skipped."""
    ax = 0.0
    ay = 0.0
    az = 0.0
    phi = 0.0
    inv_box = 1.0 / box_size
    px = pbuf[0]
    py = pbuf[1]
    pz = pbuf[2]
    pm = pbuf[3]
    ph = pbuf[4]
    for j in range(n_p):
        dx = xi - px[j]
        dy = yi - py[j]
        dz = zi - pz[j]
        dx -= box_size * np.rint(dx * inv_box)
        dy -= box_size * np.rint(dy * inv_box)
        dz -= box_size * np.rint(dz * inv_box)
        r2 = dx * dx + dy * dy + dz * dz
        h = max(hi, ph[j])
        r = np.sqrt(r2)
        # beyond the cut: read the table's zero rows (branch-free, so the loop vectorises; a
        # pair at r = 0 without softening has f = p = 0)
        c, s = truncation_functions(table, r * inv_two_rs if r2 <= cut2 else TABLE_END)
        m = pm[j]
        mf = m * softened_force_factor(r, h) * (c + s)
        ax -= mf * dx
        ay -= mf * dy
        az -= mf * dz
        phi += m * softened_potential(r, h) * c
    return ax, ay, az, phi


@njit(cache=True, fastmath=True, error_model="numpy")
def truncated_node_sum(xi, yi, zi, nbuf, n_n, box_size, inv_two_rs, cut2, table):
    """erfc-truncated multipole sum over the node part of an interaction list, minimum image,
    nodes whose centre of mass is beyond the cut (r^2 > ``cut2``) left out (per unit G;
    module docstring equations). Rows of ``nbuf``: com x, y, z, M, Qxx, Qyy, Qzz, Qxy, Qxz,
    Qyz, T. Returns (ax, ay, az, phi)."""
    ax = 0.0
    ay = 0.0
    az = 0.0
    phi = 0.0
    inv_box = 1.0 / box_size
    cx = nbuf[0]
    cy = nbuf[1]
    cz = nbuf[2]
    cm = nbuf[3]
    qxx = nbuf[4]
    qyy = nbuf[5]
    qzz = nbuf[6]
    qxy = nbuf[7]
    qxz = nbuf[8]
    qyz = nbuf[9]
    trace = nbuf[10]
    for j in range(n_n):
        rx = xi - cx[j]
        ry = yi - cy[j]
        rz = zi - cz[j]
        rx -= box_size * np.rint(rx * inv_box)
        ry -= box_size * np.rint(ry * inv_box)
        rz -= box_size * np.rint(rz * inv_box)
        r2 = rx * rx + ry * ry + rz * rz
        inv_r2 = 1.0 / r2
        inv_r = np.sqrt(inv_r2)
        # beyond the cut: read the table's zero rows (branch-free, so the loop vectorises)
        u = r2 * inv_r * inv_two_rs if r2 <= cut2 else TABLE_END
        c, s = truncation_functions(table, u)
        u2 = u * u
        d0 = c * inv_r
        d1 = -(c + s) * inv_r * inv_r2
        d2 = 3.0 * (c + s * (1.0 + 0.6666666666666666 * u2)) * inv_r * inv_r2 * inv_r2
        d3 = -15.0 * (c + s * (1.0 + u2 * (0.6666666666666666 + 0.26666666666666666 * u2))) \
            * inv_r * inv_r2 * inv_r2 * inv_r2
        qrx = qxx[j] * rx + qxy[j] * ry + qxz[j] * rz
        qry = qxy[j] * rx + qyy[j] * ry + qyz[j] * rz
        qrz = qxz[j] * rx + qyz[j] * ry + qzz[j] * rz
        rqr = rx * qrx + ry * qry + rz * qrz
        t6 = trace[j] * 0.16666666666666666
        radial = cm[j] * d1 + 0.16666666666666666 * d3 * rqr + t6 * (d3 * r2 + 5.0 * d2)
        third_d2 = 0.3333333333333333 * d2
        ax += radial * rx + third_d2 * qrx
        ay += radial * ry + third_d2 * qry
        az += radial * rz + third_d2 * qrz
        phi -= cm[j] * d0 + 0.16666666666666666 * d2 * rqr + t6 * (d2 * r2 + 3.0 * d1)
    return ax, ay, az, phi


@njit(cache=True, fastmath=True, error_model="numpy")
def truncated_node_sum32(xi, yi, zi, nbuf32, n_n, inv_two_rs, cut2, table32):
    """:func:`truncated_node_sum` in float32 on a list scaled by
    :func:`galsph.gravity.sums._scaled_nodes` from one imaged about the group's centre (row
    10, the trace T, scaled by :func:`scale_traces`), at the scaled target; returns float32
    sums in those units. The powers of 1 / r are formed as in
    :func:`galsph.gravity.sums._node_sum32`, inside float32's range."""
    x = np.float32(xi)
    y = np.float32(yi)
    z = np.float32(zi)
    inv_2rs = np.float32(inv_two_rs)
    cut = np.float32(cut2)
    one = np.float32(1.0)
    sixth = np.float32(0.16666666666666666)
    third = np.float32(0.3333333333333333)
    two_thirds = np.float32(0.6666666666666666)
    four_fifteenths = np.float32(0.26666666666666666)
    ax = np.float32(0.0)
    ay = np.float32(0.0)
    az = np.float32(0.0)
    phi = np.float32(0.0)
    cx = nbuf32[0]
    cy = nbuf32[1]
    cz = nbuf32[2]
    cm = nbuf32[3]
    qxx = nbuf32[4]
    qyy = nbuf32[5]
    qzz = nbuf32[6]
    qxy = nbuf32[7]
    qxz = nbuf32[8]
    qyz = nbuf32[9]
    trace = nbuf32[10]
    for j in range(n_n):
        rx = x - cx[j]
        ry = y - cy[j]
        rz = z - cz[j]
        r2 = rx * rx + ry * ry + rz * rz
        inv_r2 = one / r2
        inv_r = np.sqrt(inv_r2)
        u = r2 * inv_r * inv_2rs
        # zero beyond the cut, by a factor (a conditional here stops the loop vectorising)
        inside = np.float32(r2 <= cut)
        c, s = truncation_functions32(table32, u)
        c = c * inside
        s = s * inside
        u2 = u * u
        d0 = c * inv_r
        d1 = -(c + s) * inv_r * inv_r2
        d2 = np.float32(3.0) * (c + s * (one + two_thirds * u2)) * inv_r * inv_r2 * inv_r2
        d3 = np.float32(-15.0) * (c + s * (one + u2 * (two_thirds + four_fifteenths * u2))) \
            * inv_r * inv_r2 * inv_r2 * inv_r2
        qrx = qxx[j] * rx + qxy[j] * ry + qxz[j] * rz
        qry = qxy[j] * rx + qyy[j] * ry + qyz[j] * rz
        qrz = qxz[j] * rx + qyz[j] * ry + qzz[j] * rz
        rqr = rx * qrx + ry * qry + rz * qrz
        t6 = trace[j] * sixth
        radial = cm[j] * d1 + sixth * d3 * rqr + t6 * (d3 * r2 + np.float32(5.0) * d2)
        third_d2 = third * d2
        ax += radial * rx + third_d2 * qrx
        ay += radial * ry + third_d2 * qry
        az += radial * rz + third_d2 * qrz
        phi -= cm[j] * d0 + sixth * d2 * rqr + t6 * (d2 * r2 + np.float32(3.0) * d1)
    return ax, ay, az, phi


@njit(cache=True)
def target_sums(xi, yi, zi, gcx, gcy, gcz, h, m_scaled, pbuf, pbuf32, n_p, length_p, nbuf,
                nbuf32, n_n, length, mass, box_size, inv_two_rs, cut2, table, table32):
    """The particle and node sums ``(pax, pay, paz, pphi, nax, nay, naz, nphi)`` per unit G of
    one target at (xi, yi, zi) (support ``h``, mass ``m_scaled`` in units of ``mass``): each
    in float32 on its list scaled about the group's centre (gcx, gcy, gcz) where that list's
    scale (``length_p``, ``length``) is > 0, else in float64 on the list itself. ``table``
    None: isolated (:mod:`galsph.gravity.sums`); else TreePM's short range, erfc-truncated
    (this module). None is pruned when numba compiles; here rather than in ``sums.py`` because
    it calls both modules' sums."""
    if length_p > 0.0:
        inv_l = 1.0 / length_p
        rx, ry, rz = (xi - gcx) * inv_l, (yi - gcy) * inv_l, (zi - gcz) * inv_l
        if table is None:
            sax, say, saz, sphi = _particle_sum32(rx, ry, rz, h * inv_l, m_scaled, pbuf32, n_p)
        else:
            sax, say, saz, sphi = _particle_sum32(rx, ry, rz, h * inv_l, m_scaled, pbuf32, n_p,
                                                  inv_two_rs * length_p,
                                                  cut2 * inv_l * inv_l, table32)
        pax, pay, paz, pphi = unscaled(sax, say, saz, sphi, mass, inv_l)
    elif table is None:
        pax, pay, paz, pphi = _particle_sum(xi, yi, zi, h, pbuf, n_p)
    else:
        pax, pay, paz, pphi = truncated_particle_sum(xi, yi, zi, h, pbuf, n_p, box_size,
                                                     inv_two_rs, cut2, table)
    if length > 0.0:
        inv_l = 1.0 / length
        rx, ry, rz = (xi - gcx) * inv_l, (yi - gcy) * inv_l, (zi - gcz) * inv_l
        if table is None:
            sax, say, saz, sphi = _node_sum32(rx, ry, rz, nbuf32, n_n)
        else:
            sax, say, saz, sphi = truncated_node_sum32(rx, ry, rz, nbuf32, n_n,
                                                       inv_two_rs * length,
                                                       cut2 * inv_l * inv_l, table32)
        nax, nay, naz, nphi = unscaled(sax, say, saz, sphi, mass, inv_l)
    elif table is None:
        nax, nay, naz, nphi = _node_sum(xi, yi, zi, nbuf, n_n)
    else:
        nax, nay, naz, nphi = truncated_node_sum(xi, yi, zi, nbuf, n_n, box_size, inv_two_rs,
                                                 cut2, table)
    return pax, pay, paz, pphi, nax, nay, naz, nphi


#: The float32 short-range sums need every list entry imaged about its group's centre, which
#: is each target's minimum image when r_cut + w + the group's half diagonal < L / 2 (w: half
#: the diagonal of an accepted node, at most sqrt(3) r_cut / 2 since larger ones are opened);
#: this factor of r_cut bounds r_cut + w.
IMAGE_REACH = 1.0 + 0.5 * math.sqrt(3.0)


@njit(cache=True, fastmath=True, error_model="numpy")
def image_about(nbuf, n_n, gcx, gcy, gcz, box_size):
    """Rows 0-2 of a node list (centres of mass) moved, in place, to their periodic images
    nearest the group's centre (particles are imaged so when the list is built)."""
    inv_box = 1.0 / box_size
    for j in range(n_n):
        nbuf[0, j] -= box_size * np.rint((nbuf[0, j] - gcx) * inv_box)
    for j in range(n_n):
        nbuf[1, j] -= box_size * np.rint((nbuf[1, j] - gcy) * inv_box)
    for j in range(n_n):
        nbuf[2, j] -= box_size * np.rint((nbuf[2, j] - gcz) * inv_box)


@njit(cache=True, fastmath=True, error_model="numpy")
def scale_traces(nbuf, nbuf32, n_n, factor):
    """Row 10 (the trace T = sum m s^2) of a node list into float32, times ``factor`` (1 / (M
    L^2) in the units of :func:`galsph.gravity.sums._scaled_nodes`)."""
    for j in range(n_n):
        nbuf32[10, j] = np.float32(nbuf[10, j] * factor)


@njit(cache=True, parallel=True)
def _leaf_traces(is_leaf, first, count, positions, masses, com, boxes):
    """T = sum m |x - com|^2 of every leaf from its particles."""
    for node in prange(is_leaf.shape[0]):
        if not is_leaf[node]:
            continue
        total = 0.0
        for k in range(first[node], first[node] + count[node]):
            dx = positions[k, 0] - com[node, 0]
            dy = positions[k, 1] - com[node, 1]
            dz = positions[k, 2] - com[node, 2]
            total += masses[k] * (dx * dx + dy * dy + dz * dz)
        boxes[node, BOX_TRACE] = total


@njit(cache=True)
def _internal_traces(is_leaf, next_node, mass, com, boxes):
    """T of internal nodes from their children (parallel axes), bottom-up."""
    n_nodes = is_leaf.shape[0]
    for node in range(n_nodes - 1, -1, -1):
        if is_leaf[node]:
            continue
        end = next_node[node]
        if end < 0:
            end = n_nodes
        total = 0.0
        child = node + 1
        while child != end:
            dx = com[child, 0] - com[node, 0]
            dy = com[child, 1] - com[node, 1]
            dz = com[child, 2] - com[node, 2]
            total += boxes[child, BOX_TRACE] + mass[child] * (dx * dx + dy * dy + dz * dz)
            child = next_node[child]
            if child < 0:
                child = n_nodes
        boxes[node, BOX_TRACE] = total


@njit(cache=True, parallel=True)
def _box_geometry(box_min, box_max, boxes):
    for node in prange(box_min.shape[0]):
        for d in range(3):
            boxes[node, BOX_CENTER + d] = 0.5 * (box_min[node, d] + box_max[node, d])
            boxes[node, BOX_HALF + d] = 0.5 * (box_max[node, d] - box_min[node, d])
        boxes[node, BOX_RECORD - 1] = 0.0


def node_boxes(tree):
    """Per node: the tight particle box (centre, half sides) for the cut, and the trace T of
    the second moment for the truncated multipoles, as one (n_nodes, 8) record."""
    boxes = np.empty((tree.mass.shape[0], BOX_RECORD))
    _box_geometry(tree.box_min, tree.box_max, boxes)
    _leaf_traces(tree.is_leaf, tree.first, tree.count, tree.positions, tree.masses, tree.com,
                 boxes)
    _internal_traces(tree.is_leaf, tree.next_node, tree.mass, tree.com, boxes)
    return boxes
