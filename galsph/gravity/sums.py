"""The sums over a tree walk's interaction list: softened particles and multipole nodes, in
float64 and in float32.

Purpose
-------
:mod:`galsph.gravity.tree` builds, per group of targets, a list of particles (rows x, y, z,
m, h) and of nodes (rows com x, y, z, M and the traceless quadrupole); this module sums such a
list for one target. Multipoles: monopole plus traceless quadrupole about the centre of mass,

    phi(r) = -G M / r - G (r . Q . r) / (2 r^5),
    a(r)   = -G M r / r^3 + G Q . r / r^5 - (5/2) G (r . Q . r) r / r^7,

r the vector from the node's centre of mass to the target (e.g. Hernquist 1987, ApJS 64, 715);
particle pairs are softened with :mod:`galsph.gravity.softening` (Springel 2005, eq. 4).

The float32 sums (:func:`_particle_sum32`, :func:`_node_sum32`) take a list rescaled by
:func:`_scaled_particles` / :func:`_scaled_nodes` (relative to the group's centre, in units of
a length L and a mass) and sum 8 entries per AVX2 instruction instead of 4; they restate the
float64 sums' formulas (numba promotes float32 times a literal to float64, so one generic
source would not stay float32, and the float64 path keeps its bits), and tests tie each to
its original (``tests/test_gravity.py``). Lists float32 cannot hold safely take the float64
sums (:data:`FLOAT32_RANGE`, :data:`FLOAT32_SOFTENED`). The float32 particle sum also serves
TreePM's short range (:mod:`galsph.gravity.shortrange`): given the float32 erfc table, it
truncates each pair.

Parameters read: none.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from galsph.gravity.softening import softened_force_factor, softened_potential


@njit(cache=True, fastmath=True, error_model="numpy")
def _particle_sum(xi, yi, zi, hi, pbuf, n_p):
    """Softened sum over the particle part of an interaction list (per unit G).

    Rows of ``pbuf``: x, y, z, m, h. Returns (ax, ay, az, phi). A pair at r = 0 with zero
    softening (the target itself) is skipped."""
    ax = 0.0
    ay = 0.0
    az = 0.0
    phi = 0.0
    px = pbuf[0]
    py = pbuf[1]
    pz = pbuf[2]
    pm = pbuf[3]
    ph = pbuf[4]
    for j in range(n_p):
        dx = xi - px[j]
        dy = yi - py[j]
        dz = zi - pz[j]
        r2 = dx * dx + dy * dy + dz * dz
        h = max(hi, ph[j])
        if r2 == 0.0 and h == 0.0:
            # the target itself (or a coincident particle) without softening: no force, no
            # potential, guarded here so no 1/0 reaches the fast-math sums
            continue
        r = np.sqrt(r2)
        m = pm[j]
        mf = m * softened_force_factor(r, h)
        ax -= mf * dx
        ay -= mf * dy
        az -= mf * dz
        phi += m * softened_potential(r, h)
    return ax, ay, az, phi


@njit(cache=True, fastmath=True, error_model="numpy")
def _scaled_particles(pbuf, n_p, gcx, gcy, gcz, half_diagonal, h_group, mass, pbuf32):
    """The particle list in float32 for :func:`_particle_sum32`: relative to the group's
    centre, in units of L = the group's half diagonal plus the largest support (so every
    entry and target lies within L of the centre) and of ``mass``. Returns L, or 0 when some
    support of the list (which holds the group's own particles) is below
    L / :data:`FLOAT32_SOFTENED` (the caller sums in float64)."""
    if n_p == 0:
        return 0.0
    h_min = pbuf[4, 0]
    h_max = h_group
    for j in range(n_p):
        h_min = min(h_min, pbuf[4, j])
        h_max = max(h_max, pbuf[4, j])
    length = half_diagonal + h_max
    if not (mass > 0.0 and h_min * FLOAT32_SOFTENED >= length):
        return 0.0
    inv_l = 1.0 / length
    _scale_row(pbuf[0], pbuf32[0], n_p, gcx, inv_l)
    _scale_row(pbuf[1], pbuf32[1], n_p, gcy, inv_l)
    _scale_row(pbuf[2], pbuf32[2], n_p, gcz, inv_l)
    _scale_row(pbuf[3], pbuf32[3], n_p, 0.0, 1.0 / mass)
    _scale_row(pbuf[4], pbuf32[4], n_p, 0.0, inv_l)
    return length


@njit(cache=True, fastmath=True, error_model="numpy")
def spline32(u):
    """The softened pair's force factor and potential in float32, per unit h^-3 and h^-1, at
    u = r / h (float32): ``softening.py``'s spline pieces in Horner form and the Newtonian
    1 / u^3, -1 / u beyond u = 1, all evaluated (each finite for every u) and the one u selects
    kept, so the loops calling it vectorise (a plain function: LLVM inlines it)."""
    one = np.float32(1.0)
    half = np.float32(0.5)
    u2 = u * u
    f_in = np.float32(10.666666666666667) + u2 * (np.float32(32.0) * u - np.float32(38.4))
    p_in = np.float32(-2.8) + u2 * (np.float32(5.333333333333333)
                                    + u2 * (np.float32(6.4) * u - np.float32(9.6)))
    v = max(u, half)
    inv_v = one / v
    f_out = (np.float32(21.333333333333333)
             + v * (np.float32(-48.0) + v * (np.float32(38.4)
                                             - np.float32(10.666666666666667) * v))
             - np.float32(0.066666666666666667) * inv_v * inv_v * inv_v)
    p_out = (np.float32(-3.2) + np.float32(0.066666666666666667) * inv_v
             + v * v * (np.float32(10.666666666666667)
                        + v * (np.float32(-16.0) + v * (np.float32(9.6)
                                                        - np.float32(2.1333333333333333) * v))))
    inv_u = one / max(u, one)
    f = f_in if u < half else (f_out if u < one else inv_u * inv_u * inv_u)
    p = p_in if u < half else (p_out if u < one else -inv_u)
    return f, p


#: Steps per unit u of TreePM's truncation table (:func:`galsph.gravity.shortrange.
#: truncation_table`; defined here, where the float32 lookup needs it, and imported there).
TABLE_STEPS_PER_UNIT = 1024


@njit(cache=True, fastmath=True, error_model="numpy")
def truncation_functions32(table32, u):
    """:func:`galsph.gravity.shortrange.truncation_functions` in float32 (``table32``: its
    table as float32; ``u`` a float32)."""
    x = min(u * np.float32(TABLE_STEPS_PER_UNIT), np.float32(table32.shape[0] - 2))
    k = int(x)
    f = x - np.float32(k)
    return (table32[k, 0] + f * (table32[k + 1, 0] - table32[k, 0]),
            table32[k, 1] + f * (table32[k + 1, 1] - table32[k, 1]))


@njit(cache=True, fastmath=True, error_model="numpy")
def _particle_sum32(xi, yi, zi, hi, mi, pbuf32, n_p, inv_two_rs=1.0, cut2=0.0, table32=None):
    """:func:`_particle_sum` in float32 and without branches (every pair evaluates the
    spline's two pieces and the Newtonian form and keeps the one its u = r / h selects, so
    the loop vectorises), on the list of :func:`_scaled_particles` at the scaled target;
    returns float32 sums in those units. Pairs at r = 0 (the target itself, of scaled mass
    ``mi``, and any coincident particle) are summed apart and only used when there is more
    than one (the target's own m_i phi(0, h_i) then removed from that sum): removed from the
    total, the self term (often larger than the rest) would leave float32's rounding of it
    (measured 5e-6 of a pair's potential).

    With ``table32`` (TreePM's short range, :mod:`galsph.gravity.shortrange`; None is pruned
    when numba compiles): each pair's force times erfc(u) + (2u / sqrt(pi)) exp(-u^2) and its
    potential times erfc(u), u = r * ``inv_two_rs``, 0 beyond r^2 = ``cut2`` (units of the
    scaled list; erfc(0) = 1, so the self-term treatment holds)."""
    x = np.float32(xi)
    y = np.float32(yi)
    z = np.float32(zi)
    h_i = np.float32(hi)
    ax = np.float32(0.0)
    ay = np.float32(0.0)
    az = np.float32(0.0)
    phi = np.float32(0.0)
    px = pbuf32[0]
    py = pbuf32[1]
    pz = pbuf32[2]
    pm = pbuf32[3]
    ph = pbuf32[4]
    one = np.float32(1.0)
    zero = np.float32(0.0)
    inv_2rs = np.float32(inv_two_rs)
    cut = np.float32(cut2)
    coincident = np.float32(0.0)
    n_apart = np.float32(0.0)
    for j in range(n_p):
        dx = x - px[j]
        dy = y - py[j]
        dz = z - pz[j]
        r2 = dx * dx + dy * dy + dz * dz
        r = np.sqrt(r2)
        h = max(h_i, ph[j])
        inv_h = one / h
        f, p = spline32(r * inv_h)
        if table32 is not None:
            # zero beyond the cut, by a factor (a conditional here stops the loop vectorising)
            inside = np.float32(r2 <= cut)
            c, s = truncation_functions32(table32, r * inv_2rs)
            c = c * inside
            f = f * (c + s * inside)
            p = p * c
        inv_h2 = inv_h * inv_h
        mf = pm[j] * f * inv_h2 * inv_h
        ax -= mf * dx
        ay -= mf * dy
        az -= mf * dz
        weight = pm[j] * inv_h
        apart = r2 == zero
        phi += (zero if apart else weight) * p
        coincident += weight if apart else zero
        n_apart += one if apart else zero
    if n_apart > np.float32(1.5):
        # particles coincident with the target: phi(0, h) = -2.8 / h (softening.py) each,
        # the target's own mi / h_i removed (to float32 rounding: rare, so not worth more)
        phi += np.float32(-2.8) * (coincident - np.float32(mi) * (one / h_i))
    return ax, ay, az, phi


@njit(cache=True, fastmath=True, error_model="numpy")
def _node_sum(xi, yi, zi, nbuf, n_n):
    """Monopole + quadrupole sum over the node part of an interaction list (per unit G).

    Rows of ``nbuf``: com x, y, z, M, Qxx, Qyy, Qzz, Qxy, Qxz, Qyz (module docstring
    equations). Returns (ax, ay, az, phi)."""
    ax = 0.0
    ay = 0.0
    az = 0.0
    phi = 0.0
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
    for j in range(n_n):
        rx = xi - cx[j]
        ry = yi - cy[j]
        rz = zi - cz[j]
        inv_r2 = 1.0 / (rx * rx + ry * ry + rz * rz)
        inv_r = np.sqrt(inv_r2)
        inv_r3 = inv_r * inv_r2
        inv_r5 = inv_r3 * inv_r2
        qrx = qxx[j] * rx + qxy[j] * ry + qxz[j] * rz
        qry = qxy[j] * rx + qyy[j] * ry + qyz[j] * rz
        qrz = qxz[j] * rx + qyz[j] * ry + qzz[j] * rz
        rqr = rx * qrx + ry * qry + rz * qrz
        radial = -cm[j] * inv_r3 - 2.5 * rqr * inv_r5 * inv_r2
        ax += radial * rx + qrx * inv_r5
        ay += radial * ry + qry * inv_r5
        az += radial * rz + qrz * inv_r5
        phi -= cm[j] * inv_r + 0.5 * rqr * inv_r5
    return ax, ay, az, phi


#: Largest ratio of a list's farthest node distance (from the group's centre) to its nearest
#: (from the group's box) for which the float32 node sum is used: with the scale L their
#: geometric mean, every r / L of the sum lies in [1e-5, 1e5], so the powers up to r^-7 it
#: forms stay far inside float32's range (1.2e-38 .. 3.4e38); wider lists (a tiny group deep
#: in a huge system, or zero softening) take the float64 sum.
FLOAT32_RANGE = 1e10
#: The float32 particle sum is used when every support of the list and of the group is at
#: least L / FLOAT32_SOFTENED (L the near region's size): a pair is then never closer than
#: ~1e-2 L unless it is softened, where the force is smooth in r, so float32 positions
#: (relative error 6e-8 of L) move a pair's force by at most ~1e-5 of the largest
#: softened force; unsoftened or barely softened close encounters take the float64 sum.
FLOAT32_SOFTENED = 100.0


@njit(cache=True, fastmath=True, error_model="numpy")
def _scaled_nodes(nbuf, n_n, gcx, gcy, gcz, d2_min, r2_max, mass, nbuf32):
    """The node list in float32 for :func:`_node_sum32`: relative to the group's centre, in
    units of L (length; the geometric mean of the list's nearest distance to the group's box,
    ``sqrt(d2_min)``, and a bound on its farthest from the centre, ``sqrt(r2_max)``) and of
    ``mass``. Returns L, or 0 when those distances span more than :data:`FLOAT32_RANGE` (the
    caller sums in float64)."""
    if n_n == 0:
        return 0.0
    if not (d2_min > 0.0 and r2_max < FLOAT32_RANGE * FLOAT32_RANGE * d2_min and mass > 0.0):
        return 0.0
    length = np.sqrt(np.sqrt(d2_min * r2_max))
    inv_l = 1.0 / length
    inv_m = 1.0 / mass
    # one loop per row (vectorised); row 3 holds the quadrupole rows' floor until the end
    _scale_row(nbuf[0], nbuf32[0], n_n, gcx, inv_l)
    _scale_row(nbuf[1], nbuf32[1], n_n, gcy, inv_l)
    _scale_row(nbuf[2], nbuf32[2], n_n, gcz, inv_l)
    floor = nbuf32[3]
    for j in range(n_n):
        x = nbuf32[0, j]
        y = nbuf32[1, j]
        z = nbuf32[2, j]
        floor[j] = np.float32(1e-7 * inv_m * nbuf[3, j]) * (x * x + y * y + z * z)
    # Quadrupole components below 1e-7 of m r^2 (r from the group's centre, within a factor
    # FLOAT32_RANGE of the distance to every target) change the node's force by less than
    # float32 resolves: set to 0, so that round-off residues (1e-40 and less) do not become
    # denormal floats, which cost x86 ~100 cycles per operation (measured: 2x slower sums).
    for c in range(4, 10):
        _scale_row_floor(nbuf[c], nbuf32[c], floor, n_n, inv_m * inv_l * inv_l)
    _scale_row(nbuf[3], nbuf32[3], n_n, 0.0, inv_m)
    return length


@njit(cache=True, fastmath=True, error_model="numpy")
def _scale_row(source, out, n, shift, factor):
    """``out[:n] = float32((source[:n] - shift) * factor)``."""
    for j in range(n):
        out[j] = np.float32((source[j] - shift) * factor)


@njit(cache=True, fastmath=True, error_model="numpy")
def _scale_row_floor(source, out, floor, n, factor):
    """``out[:n] = float32(source[:n] * factor)``, 0 where its magnitude is below ``floor``."""
    zero = np.float32(0.0)
    for j in range(n):
        q = np.float32(source[j] * factor)
        out[j] = q if abs(q) >= floor[j] else zero


@njit(cache=True, fastmath=True, error_model="numpy")
def _node_sum32(xi, yi, zi, nbuf32, n_n):
    """:func:`_node_sum` in float32 (8 nodes per AVX2 instruction instead of 4), on the list
    of :func:`_scaled_nodes` at the scaled target (xi, yi, zi); returns float32 sums in those
    units. The quadrupole's r^-7 is formed as (r.Q.r / r^2) / r^5 so no partial product
    leaves the range that :data:`FLOAT32_RANGE` guarantees."""
    one = np.float32(1.0)
    half = np.float32(0.5)
    two_and_half = np.float32(2.5)
    x = np.float32(xi)
    y = np.float32(yi)
    z = np.float32(zi)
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
    for j in range(n_n):
        rx = x - cx[j]
        ry = y - cy[j]
        rz = z - cz[j]
        inv_r2 = one / (rx * rx + ry * ry + rz * rz)
        inv_r = np.sqrt(inv_r2)
        inv_r3 = inv_r * inv_r2
        inv_r5 = inv_r3 * inv_r2
        qrx = qxx[j] * rx + qxy[j] * ry + qxz[j] * rz
        qry = qxy[j] * rx + qyy[j] * ry + qyz[j] * rz
        qrz = qxz[j] * rx + qyz[j] * ry + qzz[j] * rz
        rqr = rx * qrx + ry * qry + rz * qrz
        radial = -cm[j] * inv_r3 - two_and_half * (rqr * inv_r2) * inv_r5
        ax += radial * rx + qrx * inv_r5
        ay += radial * ry + qry * inv_r5
        az += radial * rz + qrz * inv_r5
        phi -= cm[j] * inv_r + half * rqr * inv_r5
    return ax, ay, az, phi


@njit(cache=True, inline="always")
def unscaled(ax, ay, az, phi, mass, inv_length):
    """A float32 sum's (ax, ay, az, phi), in the units of :func:`_scaled_particles` /
    :func:`_scaled_nodes` (``mass``, ``1 / inv_length``), back in float64 per unit G."""
    force_unit = mass * inv_length * inv_length
    return (force_unit * np.float64(ax), force_unit * np.float64(ay),
            force_unit * np.float64(az), mass * inv_length * np.float64(phi))
