"""SPH density pass: smoothing lengths, densities, grad-h factors and velocity derivatives.

Purpose
-------
For every active gas particle i (DESIGN §2.3, density-entropy SPH):

- density, self contribution included (Springel 2005, eq. 5):
  ``rho_i = sum_j m_j W(r_ij, h_i)``;
- smoothing length (support radius) from the fixed kernel mass (Springel 2005, eq. 6;
  Springel & Hernquist 2002, eq. 7): ``(4 pi / 3) h_i^3 rho_i = N_ngb m_i``, solved by
  Newton-Raphson on ``F(h) = h^3 rho(h) - 3 N_ngb m_i / (4 pi)`` (monotonic in h) with a
  bisection safeguard, until the Newton correction is below ``h_tolerance * h`` (the
  corrected h is returned); the returned density and derivatives are evaluated at exactly
  the returned h;
- grad-h factor (Springel & Hernquist 2002, eq. 8; Springel 2005, eq. 8), **with the
  inverse**: ``f_i = [1 + (h_i / (3 rho_i)) d rho_i / d h_i]^-1``, the derivative taken at
  fixed positions, ``d W / d h = -(3 w(q) + q w'(q)) / h^4``. f = 1 for a uniform medium (a
  lattice gives f within a few 1e-3 of 1); f > 1 where the density falls with h;
- velocity divergence and curl magnitude (Price 2012, eqs. 38-39 with the grad-h factor
  Omega_i = 1 / f_i; the GADGET-2 estimate times f_i):
  ``div v_i = -(f_i / rho_i) sum_j m_j v_ij . grad_i W_ij(h_i)``,
  ``|curl v_i| = (f_i / rho_i) |sum_j m_j v_ij x grad_i W_ij(h_i)|``, v_ij = v_i - v_j, so
  that ``d rho_i / dt = -rho_i div v_i`` exactly.

Pressure-entropy SPH (Hopkins 2013, eqs. 19-22; ``weights``): the same pass also gives, at
the same h and over the same list, the entropy-weighted sum and its h derivative

    y_i = sum_j m_j a_j W(r_ij, h_i),   a_j = A_j^(1/gamma),   d y_i / d h_i,

so that the pressure is P_i = y_i^gamma and the weighted density rho_bar_i = y_i / a_i
(:mod:`galsph.sph.stage`). h is still set by the mass density (fixed kernel mass, as SWIFT's
pressure-entropy scheme), so the grad-h factor f_i above stays the one of the h solve.

Only gas particles (index < n_gas) are neighbours; dark matter in the tree is ignored.
``n_neighbours`` counts gas within r < h_i, the particle itself included.

A particle whose h reaches ``h_max`` or ``h_min`` (``SPH: h_min, h_max``) with the
kernel-mass condition still unmet is held there, with f = 1 (its h no longer follows its
density; SWIFT ignores the changing-kernel term at h_max the same way). One that needs more
than :data:`MAX_ITERATIONS` evaluations, or (periodic) whose h reaches half the shortest box
side (minimum image no longer holds), gets ``converged = False`` (its values are those at the
last h evaluated; the caller decides what to do). The grad-h factor is guarded: a particle
with no neighbour but itself gets f = 1 (its 1 + (h/3rho) d rho/dh is exactly 0), and the
divisor is at least :data:`GRAD_H_DENOMINATOR_MIN`.

References
----------
Springel & Hernquist (2002), MNRAS 333, 649, eqs. 7-8; Springel (2005), MNRAS 364, 1105,
§3, eqs. 5-8; Price (2012), J. Comp. Phys. 231, 759, §2-3.

Parameters read (passed in by the caller)
-----------------------------------------
``SPH: kernel, neighbours, h_tolerance`` (kernel id, N_ngb, relative tolerance in h).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit, prange

from galsph.sph.kernels import FASTMATH, kernel_dw_dr_row, kernel_eval, kernel_row
from galsph.sph.neighbours import (SPH_GROUP_SIZE, compact, gather_group, group_box,
                                   prepare_walk, separation, tree_order_field,
                                   validate_common)

#: Most kernel-sum evaluations per particle before it is reported unconverged.
MAX_ITERATIONS = 100
#: Smallest 1 + (h / 3 rho) d rho / dh the grad-h factor divides by (so f <= 10). It tends to 0
#: for a particle whose density is all self-contribution (rho ~ h^-3); in the Evrard IC
#: (N = 5000, 32 neighbours) f is within [0.997, 1.30], a divisor above 0.77, so the guard
#: acts only on particles with almost no neighbours, where the grad-h expansion fails anyway.
GRAD_H_DENOMINATOR_MIN = 0.1
#: Search radius of a re-gathered candidate list, in units of the largest h it must cover.
REGATHER_FACTOR = 1.1
#: Relative slack on the squared search radius of a target's distance list. An entry with
#: r / h < 1 in floating point can have r^2 >= h^2 by a few ulp; for h equal to the group's
#: search radius it must still be in the list, or the h found would depend on the group (a
#: group with a larger radius keeps it). The candidate gather's own slack
#: (:data:`galsph.sph.neighbours.CANDIDATE_SLACK`) is larger, so such entries are gathered.
LIST_SLACK = 1.0 + 1e-12


class DensityResult(NamedTuple):
    """Results of :func:`compute_density`, arrays over the active particles (in their order).

    Attributes
    ----------
    smoothing_length : (M,) float64
        Kernel support radius h_i.
    density : (M,) float64
    grad_h : (M,) float64
        f_i = [1 + (h_i / (3 rho_i)) d rho_i / d h_i]^-1 (Springel 2005, eq. 8).
    div_v : (M,) float64
        Velocity divergence (positive for expansion).
    curl_v : (M,) float64
        Magnitude of the velocity curl.
    n_neighbours : (M,) int64
        Gas particles with r_ij < h_i, self included.
    converged : (M,) bool
        False where h hit the iteration limit (True where it is held at h_min / h_max).
    weighted : (M,) float64
        With ``weights`` a_j: y_i = sum_j m_j a_j W(r_ij, h_i) (0 without).
    weighted_dh : (M,) float64
        With ``weights``: d y_i / d h_i at fixed positions, 0 where h is held at h_min /
        h_max (h does not move there; 0 without weights).
    """

    smoothing_length: np.ndarray
    density: np.ndarray
    grad_h: np.ndarray
    div_v: np.ndarray
    curl_v: np.ndarray
    n_neighbours: np.ndarray
    converged: np.ndarray
    weighted: np.ndarray
    weighted_dh: np.ndarray


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def density_pair(row, r, h):
    """``W(r, h)`` and ``dW/dh`` at fixed r (Springel 2005, eqs. 5 and 8), for the kernel
    of the :func:`~galsph.sph.kernels.kernel_row` ``row``.

    ``W = w(q) / h^3``, ``dW/dh = -(3 w(q) + q w'(q)) / h^4``, q = r / h."""
    inv_h = 1.0 / h
    q = r * inv_h
    w, dw = kernel_eval(row, q)
    inv_h3 = inv_h * inv_h * inv_h
    return w * inv_h3, -(3.0 * w + q * dw) * inv_h3 * inv_h


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def _kernel_mass_sums(row, h, r_list, m_list, n, q_buf, w_buf, dw_buf):
    """``h^3 rho(h)`` and its derivative ``d(h^3 rho)/dh`` over a target's distance list.

    ``h^3 rho = sum_j m_j w(r_j / h)``; ``d/dh = -sum_j m_j q_j w'(q_j) / h``. The kernel
    values first (one independent pass; it vectorises), then the sums in list order (w = 0
    beyond the support adds exactly nothing)."""
    inv_h = 1.0 / h
    for j in range(n):
        q = r_list[j] * inv_h
        w, dw = kernel_eval(row, q)
        q_buf[j] = q
        w_buf[j] = w
        dw_buf[j] = dw
    mass_sum = 0.0
    slope = 0.0
    for j in range(n):
        mass_sum += m_list[j] * w_buf[j]
        slope -= m_list[j] * q_buf[j] * dw_buf[j]
    return mass_sum, slope * inv_h


@njit(cache=True)
def _solve_smoothing_length(row, r_list, m_list, n, target, h, lo, hi, reach, tol,
                            h_min, h_max, iterations, q_buf, w_buf, dw_buf):
    """Newton-Raphson with bisection safeguard for ``h^3 rho(h) = target`` (module docstring).

    ``[lo, hi]`` brackets the root (``hi = inf`` until an h with F > 0 is seen); the list
    holds every neighbour within ``reach``, so only h <= reach can be evaluated. Returns
    ``(h, lo, hi, status, iterations)``: status 0 converged (the last correction was below
    ``tol * h``; h <= reach), 1 needs a list with reach >= h (h not yet evaluated), 2 failed
    (iteration limit), 3 held at h_min / h_max (the kernel-mass condition unmet there), 4
    converged as 0 but at h > reach (the final sums need a wider list; no further iteration,
    so the h found does not depend on the group's search radius)."""
    while True:
        if iterations >= MAX_ITERATIONS:
            return h, lo, hi, 2, iterations
        iterations += 1
        mass_sum, slope = _kernel_mass_sums(row, h, r_list, m_list, n, q_buf, w_buf, dw_buf)
        residual = mass_sum - target
        if residual == 0.0:
            return h, lo, hi, 0, iterations
        if residual < 0.0:
            lo = h
            if h >= h_max:
                return h, lo, hi, 3, iterations
        else:
            hi = h
            if h <= h_min:
                return h, lo, hi, 3, iterations
        h_new = h - residual / slope if slope > 0.0 else np.nan
        if not (lo < h_new < hi):
            if hi == np.inf:
                h_new = 2.0 * h
            elif lo == 0.0:
                h_new = 0.5 * h
            else:
                h_new = 0.5 * (lo + hi)
        clamped = False
        if h_new > h_max:
            h_new = h_max
            clamped = True
        elif h_new < h_min:
            h_new = h_min
            clamped = True
        h_old = h
        h = h_new
        converged = not clamped and abs(h - h_old) <= tol * h_old
        if h > reach:
            return h, lo, hi, 4 if converged else 1, iterations
        if converged:
            # Converged: the last Newton step is below the tolerance, so h_new is (to second
            # order) closer still; the final sums are evaluated at it (saves one list pass).
            return h, lo, hi, 0, iterations


@njit(cache=True)
def _candidate_buffers(capacity):
    """Per-chunk scratch of :func:`_density_groups` for ``capacity`` candidates: the candidate
    rows (x, y, z, vx, vy, vz, m, and m a of the entropy weights), r^2, the distance list (r,
    m, candidate number), the kernel values of the h iterations and the neighbour records of
    the final sums."""
    return (np.empty((8, capacity)), np.empty(capacity), np.empty(capacity),
            np.empty(capacity), np.empty(capacity, dtype=np.int64), np.empty(capacity),
            np.empty(capacity), np.empty(capacity), np.empty((_PAIR_ROWS, capacity)))


@njit(cache=True, parallel=True)
def _density_groups(positions, velocities, masses, particle_reach, reach, box_min, box_max,
                    next_node, is_leaf, first, count, h_guess, slot, group_first, group_count,
                    kernel_id, n_ngb, tol, h_min, h_max, box_size, n_chunks, max_group,
                    weights, h_out, rho_out, f_out, div_out, curl_out, n_out, converged_out,
                    y_out, dydh_out):
    """One candidate gather per group (re-gathered wider while some h outgrows it); per
    target its distance list (:func:`_distance_list`), h solved on it, then the final sums
    at the converged h over the same list. ``weights`` (tree order; None: the
    density-entropy pass, compiled without the weighted sums) adds y and dy/dh."""
    n_groups = group_first.shape[0]
    norm = 3.0 / (4.0 * np.pi) * n_ngb
    for chunk in prange(n_chunks):
        index = np.empty(1024, dtype=np.int64)
        flags = np.empty(1024, dtype=np.bool_)
        (cand, r2_buf, r_list, m_list, c_list, q_buf, w_buf, dw_buf,
         pairs) = _candidate_buffers(index.shape[0])
        row = kernel_row(kernel_id)
        t_pos = np.empty(max_group, dtype=np.int64)
        t_h = np.empty(max_group)
        t_lo = np.empty(max_group)
        t_hi = np.empty(max_group)
        t_status = np.empty(max_group, dtype=np.int64)
        t_iter = np.empty(max_group, dtype=np.int64)
        lo = np.empty(3)
        hi = np.empty(3)
        for g in range(chunk * n_groups // n_chunks, (chunk + 1) * n_groups // n_chunks):
            start = group_first[g]
            stop = start + group_count[g]
            radius = group_box(positions, h_guess, slot, start, stop, lo, hi)
            n_t = 0
            for k in range(start, stop):
                if slot[k] < 0:
                    continue
                t_pos[n_t] = k
                t_h[n_t] = h_guess[k]
                t_lo[n_t] = 0.0
                t_hi[n_t] = np.inf
                t_status[n_t] = 1
                t_iter[n_t] = 0
                n_t += 1
            while True:
                n_c, index, flags = gather_group(
                    box_min, box_max, next_node, is_leaf, first, count, reach, positions,
                    particle_reach, lo, hi, radius, box_size, index, flags)
                if cand.shape[1] < index.shape[0]:
                    (cand, r2_buf, r_list, m_list, c_list, q_buf, w_buf, dw_buf,
                     pairs) = _candidate_buffers(index.shape[0])
                for d in range(3):  # row by row: a gather per row
                    for c in range(n_c):
                        cand[d, c] = positions[index[c], d]
                    for c in range(n_c):
                        cand[3 + d, c] = velocities[index[c], d]
                for c in range(n_c):
                    cand[6, c] = masses[index[c]]
                if weights is not None:
                    for c in range(n_c):
                        cand[7, c] = masses[index[c]] * weights[index[c]]
                next_radius = 0.0
                radius2 = radius * radius * LIST_SLACK
                for t in range(n_t):
                    if t_status[t] != 1 and t_status[t] != 4:
                        continue
                    k = t_pos[t]
                    xi = positions[k, 0]
                    yi = positions[k, 1]
                    zi = positions[k, 2]
                    n_r = _distance_list(xi, yi, zi, cand, n_c, radius2, box_size, flags,
                                         r2_buf, r_list, m_list, c_list)
                    if t_status[t] == 4:
                        h = t_h[t]  # converged last round, beyond that list's reach
                        status = 0
                        t_status[t] = 0
                    else:
                        h, h_lo, h_hi, status, iterations = _solve_smoothing_length(
                            row, r_list, m_list, n_r, norm * masses[k], t_h[t], t_lo[t],
                            t_hi[t], radius, tol, h_min, h_max, t_iter[t], q_buf, w_buf,
                            dw_buf)
                        t_h[t] = h
                        t_lo[t] = h_lo
                        t_hi[t] = h_hi
                        t_status[t] = status
                        t_iter[t] = iterations
                        if status == 1 or status == 4:
                            next_radius = max(next_radius, REGATHER_FACTOR * h)
                            continue
                    # h settled (h <= radius): the final sums over this target's list
                    s = slot[k]
                    rho, drho_dh, f, div_v, curl_v, n_ngb_found, y, dy_dh = _final_sums(
                        row, h, xi, yi, zi, velocities[k, 0], velocities[k, 1],
                        velocities[k, 2], cand, c_list, r_list, r2_buf, n_r, box_size, pairs,
                        weights is not None)
                    if weights is not None:
                        y_out[s] = y
                        dydh_out[s] = 0.0 if status == 3 else dy_dh
                    if status == 3:
                        f = 1.0  # held at h_min / h_max: h no longer follows rho (SWIFT)
                    h_out[s] = h
                    rho_out[s] = rho
                    f_out[s] = f
                    div_out[s] = div_v
                    curl_out[s] = curl_v
                    n_out[s] = n_ngb_found
                    converged_out[s] = status == 0 or status == 3
                if next_radius == 0.0:
                    break
                radius = next_radius


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def _distance_list(xi, yi, zi, cand, n_c, radius2, box_size, flags, r2_buf, r_list, m_list,
                   c_list):
    """Distances (minimum image), masses and candidate numbers of the candidates with
    ``r^2 < radius2`` (the search radius squared times :data:`LIST_SLACK`), in candidate
    order: a branch-free pass over the candidates (it vectorises), the compaction, the
    list."""
    lx, ly, lz = box_size[0], box_size[1], box_size[2]
    hx, hy, hz = 0.5 * lx, 0.5 * ly, 0.5 * lz
    for c in range(n_c):
        _, _, _, r2 = separation(xi, yi, zi, cand[0, c], cand[1, c], cand[2, c], lx, ly, lz, hx,
                                 hy, hz)
        r2_buf[c] = r2
        flags[c] = r2 < radius2
    n = compact(flags, n_c, c_list)
    for e in range(n):
        r_list[e] = np.sqrt(r2_buf[c_list[e]])
    for e in range(n):
        m_list[e] = cand[6, c_list[e]]
    return n


#: Fast-math flags of the neighbour sums: :data:`~galsph.sph.kernels.FASTMATH` and
#: ``reassoc``, so that LLVM vectorises the sums (partial sums per SIMD lane). That is safe for
#: reproducibility here because the sums run over a target's neighbours alone (r < h, in tree
#: order, :func:`_final_sums`), a list that does not depend on the group or on which other
#: particles are active; the partial sums therefore do not either. Measured on 2 cores, N = 1e5
#: lattice: the density pass 7 % faster than with the terms stored and summed in order.
SUMS_FASTMATH = FASTMATH | {"reassoc"}

#: Rows of the neighbour record of :func:`_final_sums` (candidate rows 0-7, then r).
_P_X, _P_Y, _P_Z, _P_VX, _P_VY, _P_VZ, _P_M, _P_MA, _P_R = range(9)
_PAIR_ROWS = 9


@njit(cache=True, fastmath=SUMS_FASTMATH, error_model="numpy")
def _neighbour_sums(row, h, xi, yi, zi, vxi, vyi, vzi, pairs, n, lx, ly, lz, weighted):
    """The kernel sums of one target over its neighbour records ``pairs`` (rows
    ``_P_*``, n entries): rho, d rho/dh, sum m_j dW/dr v_ij . r_ij / r, the three components
    of sum m_j dW/dr v_ij x r_ij / r, and (``weighted``) y = sum m_j a_j W and dy/dh. One
    fused pass (it vectorises; :data:`SUMS_FASTMATH`); ``grad_i W_ij = (r_ij / r) dW/dr`` is
    0 for the particle itself (r = 0)."""
    hx, hy, hz = 0.5 * lx, 0.5 * ly, 0.5 * lz
    rho = 0.0
    drho_dh = 0.0
    div_sum = 0.0
    curl_x = 0.0
    curl_y = 0.0
    curl_z = 0.0
    y = 0.0
    dy_dh = 0.0
    for e in range(n):
        dx, dy, dz, _ = separation(xi, yi, zi, pairs[_P_X, e], pairs[_P_Y, e], pairs[_P_Z, e],
                                   lx, ly, lz, hx, hy, hz)
        r = pairs[_P_R, e]
        w, dw_dh = density_pair(row, r, h)
        m = pairs[_P_M, e]
        rho += m * w
        drho_dh += m * dw_dh
        g = m * (kernel_dw_dr_row(row, r, h) / r if r > 0.0 else 0.0)
        dvx = vxi - pairs[_P_VX, e]
        dvy = vyi - pairs[_P_VY, e]
        dvz = vzi - pairs[_P_VZ, e]
        div_sum += g * (dvx * dx + dvy * dy + dvz * dz)
        curl_x += g * (dvy * dz - dvz * dy)
        curl_y += g * (dvz * dx - dvx * dz)
        curl_z += g * (dvx * dy - dvy * dx)
        if weighted:
            ma = pairs[_P_MA, e]
            y += ma * w
            dy_dh += ma * dw_dh
    return rho, drho_dh, div_sum, curl_x, curl_y, curl_z, y, dy_dh


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def _final_sums(row, h, xi, yi, zi, vxi, vyi, vzi, cand, c_list, r_list, r2_buf, n_list,
                box_size, pairs, weighted):
    """Density, d rho/dh, grad-h factor, div v, |curl v|, neighbour count and (``weighted``)
    y, dy/dh of one target at its final h, from its distance list (candidate numbers
    ``c_list``, distances ``r_list``, in candidate order; ``r2_buf`` the candidates' r^2).

    The list is first cut to the neighbours, the entries with a kernel term at all (r / h < 1
    or r^2 < h^2: exactly the entries that add something, so the sums are those over the
    whole list); their candidate rows and r are copied in list order (a gather per row,
    measured 3x faster than record by record); then :func:`_neighbour_sums`. ``c_list`` is
    overwritten. Springel 2005, eqs. 5 and 8; Price 2012, eqs. 38-39 (module docstring)."""
    inv_h = 1.0 / h
    h2 = h * h
    n = 0
    n_found = 0
    for e in range(n_list):  # branch-free: every entry is written, n advances by the flag
        c = c_list[e]
        r = r_list[e]
        r2 = r2_buf[c]
        c_list[n] = c
        pairs[_P_R, n] = r
        n_found += r2 < h2
        n += (r * inv_h < 1.0) | (r2 < h2)
    for q in range(_P_MA + 1 if weighted else _P_MA):
        for e in range(n):
            pairs[q, e] = cand[q, c_list[e]]
    rho, drho_dh, div_sum, curl_x, curl_y, curl_z, y, dy_dh = _neighbour_sums(
        row, h, xi, yi, zi, vxi, vyi, vzi, pairs, n, box_size[0], box_size[1], box_size[2],
        weighted)
    if n_found > 1:
        f = 1.0 / max(1.0 + h * drho_dh / (3.0 * rho), GRAD_H_DENOMINATOR_MIN)
    else:
        f = 1.0  # no neighbour but itself: rho = m W(0, h), no grad-h term (SWIFT)
    scale = f / rho
    curl = scale * np.sqrt(curl_x * curl_x + curl_y * curl_y + curl_z * curl_z)
    return rho, drho_dh, f, -scale * div_sum, curl, n_found, y, dy_dh


def compute_density(tree, positions, velocities, masses, smoothing_length, active, n_gas,
                    kernel_id, neighbours, h_tolerance=1e-4, box_size=None, h_min=0.0,
                    h_max=np.inf, group_size=SPH_GROUP_SIZE, check_tree=True,
                    weights=None) -> DensityResult:
    """Smoothing lengths, densities, grad-h factors, div v and |curl v| of the active gas.

    Parameters
    ----------
    tree : galsph.tree.Tree
        Octree over all particles, built on ``positions`` (wrapped into [0, L) if periodic).
    positions, velocities : (N, 3) array_like of float
        All particles, original order (gas first: indices < n_gas).
    masses : (N,) array_like of float
    smoothing_length : (n_gas,) array_like of float
        Initial guesses of h (support radius) for all gas, > 0.
    active : (M,) array_like of int
        Sorted gas indices (< n_gas) to compute.
    n_gas : int
        Number of gas particles.
    kernel_id : int
        :attr:`galsph.sph.kernels.Kernel.id`.
    neighbours : float
        N_ngb of the kernel-mass condition (4 pi / 3) h^3 rho = N_ngb m.
    h_tolerance : float, optional
        Relative tolerance in h (default 1e-4).
    box_size : None or float or (3,) array_like, optional
        Periodic box lengths (None: open boundaries).
    h_min, h_max : float, optional
        Bounds of h (defaults 0 and inf); a particle that wants more (less) is held at the
        bound with f = 1.
    group_size : int, optional
        Largest number of tree particles sharing one neighbour walk (speed only).
    check_tree : bool, optional
        Check that ``tree`` was built (or refitted) over ``positions`` (an O(N) pass; the
        integrator, whose tree is, passes False).
    weights : (n_gas,) array_like of float, optional
        Entropy weights a_j = A_j^(1/gamma) of all gas (pressure-entropy SPH): the result's
        ``weighted`` and ``weighted_dh`` are filled (module docstring).

    Returns
    -------
    DensityResult
    """
    active, box, tree_velocities, tree_masses = validate_common(
        tree, positions, velocities, masses, active, n_gas, kernel_id, box_size, check_tree)
    n_gas = int(n_gas)
    h_guess = np.ascontiguousarray(smoothing_length, dtype=np.float64)
    if h_guess.shape != (n_gas,):
        raise ValueError(f"smoothing_length must have shape ({n_gas},), got {h_guess.shape}")
    bad = ~(np.isfinite(h_guess[active]) & (h_guess[active] > 0))
    if bad.any():
        raise ValueError(f"smoothing_length guess must be finite and > 0; gas particle "
                         f"{active[np.argmax(bad)]} has {h_guess[active[np.argmax(bad)]]}")
    neighbours = float(neighbours)
    h_tolerance = float(h_tolerance)
    h_min = float(h_min)
    h_max = float(h_max)
    if not neighbours > 0 or not h_tolerance > 0 or not 0 <= h_min < h_max:
        raise ValueError(f"need neighbours > 0, h_tolerance > 0 and 0 <= h_min < h_max; got "
                         f"{neighbours}, {h_tolerance}, {h_min}, {h_max}")
    order = tree.order
    m = active.shape[0]
    result = DensityResult(np.zeros(m), np.zeros(m), np.zeros(m), np.zeros(m), np.zeros(m),
                           np.zeros(m, dtype=np.int64), np.zeros(m, dtype=np.bool_),
                           np.zeros(m), np.zeros(m))
    weights_tree = None
    if weights is not None:
        weights = np.ascontiguousarray(weights, dtype=np.float64)
        if weights.shape != (n_gas,):
            raise ValueError(f"weights must have shape ({n_gas},), got {weights.shape}")
        bad = ~(np.isfinite(weights) & (weights > 0))
        if bad.any():
            raise ValueError(f"weights (A^(1/gamma)) must be finite and > 0; gas particle "
                             f"{int(np.argmax(bad))} has {weights[np.argmax(bad)]}")
    if m == 0:
        return result
    particle_reach = tree_order_field(order, n_gas, np.zeros(n_gas), -1.0)
    h_tree = tree_order_field(order, n_gas, np.clip(h_guess, h_min, h_max), 0.0)
    walk = prepare_walk(tree, active, particle_reach, group_size)
    if weights is not None:
        weights_tree = tree_order_field(order, n_gas, weights, 0.0)
    _density_groups(tree.positions, tree_velocities, tree_masses, particle_reach, walk.reach,
                    tree.box_min, tree.box_max, tree.next_node, tree.is_leaf, tree.first,
                    tree.count, h_tree, walk.slot, walk.group_first, walk.group_count,
                    int(kernel_id), neighbours, h_tolerance, h_min, h_max, box, walk.n_chunks,
                    int(walk.group_count.max()), weights_tree, *result)
    # Minimum image counts each neighbour once: only valid for h < L/2 on every axis.
    result.converged[result.smoothing_length >= 0.5 * box.min()] = False
    return result
