"""SPH force pass: pressure + viscous accelerations, entropy rates and signal velocities.

Purpose
-------
For every active gas particle i (DESIGN §2.3, density-entropy SPH with grad-h terms), summed
over all gas j with ``0 < r_ij < max(h_i, h_j)`` (Springel 2005, §3):

- equation of motion (Springel 2005, eqs. 7 and 9; Springel & Hernquist 2002, eq. 12)::

      dv_i/dt = - sum_j m_j [ f_i P_i / rho_i^2 grad_i W_ij(h_i)
                              + f_j P_j / rho_j^2 grad_i W_ij(h_j) + Pi_ij grad_i Wbar_ij ],

  ``grad_i Wbar_ij = (grad_i W_ij(h_i) + grad_i W_ij(h_j)) / 2``,
  ``grad_i W_ij(h) = (r_ij / r) dW/dr``, r_ij = x_i - x_j (minimum image when periodic);
- signal-velocity artificial viscosity (Springel 2005, eq. 14; Monaghan 1997), for approaching
  pairs (``w_ij = v_ij . r_ij / r < 0``, v_ij = v_i - v_j), zero otherwise::

      Pi_ij = -(alpha / 2) v_sig w_ij / rhobar_ij * (F_i + F_j) / 2,
      v_sig = c_i + c_j - 3 w_ij,   rhobar_ij = (rho_i + rho_j) / 2,

  with the Balsara (1995) factors F (:func:`balsara_factor`);
- entropy rate (Springel 2005, eq. 10):
  ``dA_i/dt = (1/2) (gamma - 1) / rho_i^(gamma - 1) sum_j m_j Pi_ij v_ij . grad_i Wbar_ij``
  (>= 0: A changes only through viscosity);
- largest signal velocity over the neighbours, ``max_j (c_i + c_j - 3 min(w_ij, 0))``
  (GADGET-2), for the Courant step ``dt_i = C h_i / v_sig,max``; 0 for a particle without
  neighbours.

The pair terms are antisymmetric, so momentum is conserved to round-off (all particles
active), and without viscosity ``sum_i m_i v_i . a_i + sum_i m_i du_i/dt = 0`` with
``du_i/dt = (P_i / rho_i^2) f_i sum_j m_j v_ij . grad_i W_ij(h_i)`` holds exactly.

Pressure-entropy SPH (Hopkins 2013; ``weights``)
-----------------------------------------------
With the entropy weights a_j = A_j^(1/gamma), the weighted sum y_i = sum_j m_j a_j W_ij(h_i)
(P_i = y_i^gamma, rho_bar_i = y_i / a_i) and h set by the fixed kernel mass of the *mass*
density (SWIFT's choice; Hopkins 2013 fixes the neighbour number instead), the thermal energy
U = sum_i m_i a_i y_i^(gamma - 1) / (gamma - 1) differentiated with the h constraint gives

    dv_i/dt = - sum_j m_j [ K_i (a_j - g_i) grad_i W_ij(h_i) + K_j (a_i - g_j) grad_i W_ij(h_j)
                            + Pi_ij grad_i Wbar_ij ],
    K_i = P_i / (rho_bar_i^2 a_i) = a_i y_i^(gamma - 2),
    g_i = (h_i / (3 rho_i)) f_i d y_i / d h_i,

(f_i the grad-h factor of the mass density; Hopkins 2013 eq. 22 with his number-density
constraint has g_i / (m_j a_j) where this has g_i / a_j). ``pressure`` is then P_i,
``grad_h`` is unused, and the caller passes ``weighted_density`` rho_bar, ``weights`` a and
``weight_correction`` g. Without viscosity ``sum_i m_i v_i . a_i + sum_i m_i du_i/dt = 0``
with ``du_i/dt = K_i sum_j m_j (a_j - g_i) v_ij . grad_i W_ij(h_i)`` (u_i = A_i rho_bar_i^(gamma
- 1) / (gamma - 1)) holds exactly, as above. The viscosity is the same, with the mass
densities; its entropy rate uses rho_bar_i (u_i's density): the sum above times (rho_i /
rho_bar_i)^(gamma - 1).

Comoving runs (DESIGN §2.5; Springel 2005 §4, GADGET-2 ``hydra.c``, SWIFT's Gadget-2 scheme)
------------------------------------------------------------------------------------------
The same sums in primed variables: comoving x', rho' = a^3 rho, P' = A rho'^gamma, c' =
sqrt(gamma P' / rho') = a^(3 (gamma - 1) / 2) c, and the velocity variable p = a^2 dx'/dt. The
approach speed is the physical one, Hubble flow included, in units of c'::

    w_ij = mu (p_ij . r'_ij + a^2 H r'^2) / r',   mu = a^((3 gamma - 5) / 2)

(``hubble_a2`` = a^2 H, ``mu_factor`` = mu), so v_sig' = c'_i + c'_j - 3 w_ij = a^(3 (gamma -
1) / 2) v_sig. The result is then the comoving acceleration a'_hydro (the physical one is
a^(2 - 3 gamma) a'_hydro; the leapfrog kicks p with it times int dt / a^(3 (gamma - 1))), and the
entropy sum over ``mu a^2`` is the physical dA/dt (the caller divides; A' = A). Newtonian runs
pass 0 and 1: the formulas above.

Artificial conduction (Price 2008; ``conduction_alpha`` > 0)
----------------------------------------------------------
A diffusion of u across contact discontinuities, where SPH's entropy jump otherwise stays
sharp while the density is smoothed (Price 2008 eq. 28, with the signal speed of his eq. 30):

    du_i/dt = sum_j m_j alpha_c v_u (u_i - u_j) / rhobar_ij dWbar_ij/dr,
    v_u = sqrt(|P_i - P_j| / rhobar_ij),   rhobar_ij = (rho_i + rho_j) / 2,

antisymmetric, so sum_i m_i du_i/dt = 0 exactly (all active), and zero in pressure
equilibrium: it acts where a pressure difference remains, not on a contact at rest. It enters
dA_i/dt through (gamma - 1) / rho_i^(gamma - 1) (u's density: rho_bar in pressure-entropy SPH).

SPHENIX's conduction (Borrow et al. 2022; ``diffusion_alphas`` given)
---------------------------------------------------------------------
The same diffusion with a per-particle coefficient alpha_D (evolved by the caller,
:mod:`galsph.sph.conduction`) and SWIFT's SPHENIX pair form::

    du_i/dt = sum_j m_j v_D (u_i - u_j) (f_i dW_ij(h_i)/dr / rho_i + f_j dW_ij(h_j)/dr / rho_j),
    v_D = (alpha_ij / 2) (v_u + |w_ij|),   alpha_ij = (P_i alpha_D,i + P_j alpha_D,j) / (P_i + P_j),

with v_u as above and w_ij the approach speed of the viscosity (so gas falling together under
gravity also mixes, where no pressure difference is left). Antisymmetric as well. The same
pass gives the switch's inputs: the Laplacian of u (Brookshaw 1985's estimate, as SWIFT
computes it in its gradient loop)::

    lap u_i = 2 sum_j m_j (u_i - u_j) / rho_j dW_ij(h_i)/dr / r_ij,

and the largest viscosity alpha over the neighbours (its shock limiter).

References
----------
Borrow et al. (2022), MNRAS 511, 2367 (SPHENIX); Brookshaw (1985), Proc. ASA 6, 207;
Price (2008), J. Comp. Phys. 227, 10040 (artificial conduction);
Springel & Hernquist (2002), MNRAS 333, 649; Springel (2005), MNRAS 364, 1105, §3, eqs. 7-14;
Hopkins (2013), MNRAS 428, 2840, eqs. 19-22;
Monaghan (1997), J. Comp. Phys. 136, 298 (signal velocity); Balsara (1995), J. Comp. Phys.
121, 357.

Parameters read (passed in by the caller)
-----------------------------------------
``SPH: kernel, viscosity_alpha`` and the adiabatic index gamma.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit, prange

from galsph.sph.kernels import FASTMATH, kernel_dw_dr_row, kernel_row
from galsph.sph.neighbours import (SPH_GROUP_SIZE, compact, gather_group, gather_into,
                                   group_box, prepare_walk, separation, tree_order_field,
                                   validate_common)

#: Rows of the per-group candidate record (structure of arrays); entropy weight a and
#: correction g only in pressure-entropy SPH, u and P only with artificial conduction, the
#: diffusion alpha, viscosity alpha and grad-h factor only with SPHENIX's conduction.
(_X, _Y, _Z, _VX, _VY, _VZ, _M, _H, _PTERM, _RHO, _C, _BALSARA, _A, _G, _U, _P, _AD, _AV,
 _F) = range(19)
_ROWS = 19
_DENSITY_ENTROPY_ROWS = 12


class HydroResult(NamedTuple):
    """Results of :func:`compute_hydro_forces`, over the active particles (in their order).

    Attributes
    ----------
    acceleration : (M, 3) float64
        Hydrodynamic acceleration dv/dt.
    entropy_rate : (M,) float64
        dA/dt of the entropic function A = P / rho^gamma.
    max_signal_velocity : (M,) float64
        max_j v_sig,ij over the neighbours (0 if none).
    pair_count : int
        Number of (i, j) interactions summed.
    energy_laplacian : (M,) float64 or None
        SPHENIX conduction only: the SPH estimate of the Laplacian of u (module docstring).
    neighbour_viscosity_max : (M,) float64 or None
        SPHENIX conduction only: the largest viscosity alpha over the neighbours.
    """

    acceleration: np.ndarray
    entropy_rate: np.ndarray
    max_signal_velocity: np.ndarray
    pair_count: int
    energy_laplacian: np.ndarray = None
    neighbour_viscosity_max: np.ndarray = None


def balsara_factor(div_v, curl_v, sound_speed, smoothing_length):
    """Balsara (1995) viscosity limiter ``|div v| / (|div v| + |curl v| + 1e-4 c / h)``.

    Parameters
    ----------
    div_v, curl_v, sound_speed, smoothing_length : array_like of float
        Per particle (``curl_v`` the curl magnitude, ``smoothing_length`` the support h).

    Returns
    -------
    ndarray
        F in [0, 1] (Springel 2005, §3; DESIGN §2.3).
    """
    abs_div = np.abs(np.asarray(div_v, dtype=np.float64))
    return abs_div / (abs_div + np.abs(curl_v) + 1e-4 * np.asarray(sound_speed)
                      / np.asarray(smoothing_length))


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def signal_velocity(c_i, c_j, w_ij):
    """``v_sig = c_i + c_j - 3 min(w_ij, 0)`` (Springel 2005, eq. 13-14; Monaghan 1997)."""
    return c_i + c_j - 3.0 * min(w_ij, 0.0)


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def viscosity_pi(alpha, v_sig, w_ij, rho_i, rho_j, balsara_i, balsara_j):
    """``Pi_ij = -(alpha/2) v_sig w_ij / rhobar_ij * (F_i + F_j)/2`` if w_ij < 0, else 0
    (Springel 2005, eq. 14; Balsara 1995)."""
    if w_ij >= 0.0:
        return 0.0
    return -alpha * v_sig * w_ij * (balsara_i + balsara_j) / (2.0 * (rho_i + rho_j))


#: Rows of the per-pair work record of :func:`_pair_terms`.
_W_DX, _W_DY, _W_DZ, _W_RADIAL, _W_HEAT, _W_DWBAR, _W_VSIG, _W_COND, _W_LAP = range(9)
_WORK_ROWS = 9


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def _neighbour_flags(xi, yi, zi, h_i, cand, n_c, box_size, half, keep):
    """``keep[c]`` True for the candidates with ``0 < r_ij < max(h_i, h_j)``.

    One branch-free pass over the group's candidate list (it vectorises); :func:`compact`
    turns the flags into the target's neighbour list."""
    lx, ly, lz = box_size[0], box_size[1], box_size[2]
    hx, hy, hz = half[0], half[1], half[2]
    for c in range(n_c):
        _, _, _, r2 = separation(xi, yi, zi, cand[_X, c], cand[_Y, c], cand[_Z, c], lx, ly, lz,
                                 hx, hy, hz)
        h_ij = max(h_i, cand[_H, c])
        keep[c] = (r2 < h_ij * h_ij) & (r2 != 0.0)


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def _pair_terms(row, alpha, xi, yi, zi, vxi, vyi, vzi, h_i, pterm_i, rho_i, c_i, balsara_i,
                pairs, n, box_size, half, hubble_a2, mu_factor, work, weights, a_i, g_i,
                conduction, alpha_c, u_i, p_i, sphenix, alpha_d_i, f_i):
    """Per neighbour pair (Springel 2005, eqs. 7-14; module docstring): the separation, the
    radial factor of the acceleration, the viscous heating factor m_j Pi_ij w_ij, the mean
    kernel gradient and the signal velocity, into ``work`` (one independent pass over the
    neighbour list ``pairs``, the neighbours' candidate rows in list order; it
    vectorises). :func:`_target_sums` adds them up in list order. ``weights`` None: density-
    entropy SPH (``pterm`` = f P / rho^2); an array: pressure-entropy SPH (``pterm`` = K, rows
    ``_A``, ``_G`` and ``a_i``, ``g_i``; module docstring), decided when numba compiles; so is
    ``conduction`` (None: off; an array: Price 2008's conduction with coefficient ``alpha_c``,
    rows ``_U``, ``_P`` and the target's ``u_i``, ``p_i``) and ``sphenix`` (None: the fixed
    coefficient; an array: SPHENIX's form with the pair's alpha_D from rows ``_AD``, ``_F``
    and the target's ``alpha_d_i``, ``f_i``, and the Laplacian of u into ``_W_LAP``)."""
    # the box as scalars: array loads in the loop would each need a run-time alias check
    # against the stores, and LLVM gives up vectorising beyond a few
    lx, ly, lz = box_size[0], box_size[1], box_size[2]
    hx, hy, hz = half[0], half[1], half[2]
    for c in range(n):
        dx, dy, dz, r2 = separation(xi, yi, zi, pairs[_X, c], pairs[_Y, c], pairs[_Z, c], lx,
                                    ly, lz, hx, hy, hz)
        r = np.sqrt(r2)
        inv_r = 1.0 / r
        dw_i = kernel_dw_dr_row(row, r, h_i)
        dw_j = kernel_dw_dr_row(row, r, pairs[_H, c])
        dw_bar = 0.5 * (dw_i + dw_j)
        dvx = vxi - pairs[_VX, c]
        dvy = vyi - pairs[_VY, c]
        dvz = vzi - pairs[_VZ, c]
        # the approach speed (comoving: the physical v.r with the Hubble flow, in units of
        # the comoving sound speed; Newtonian: hubble_a2 = 0, mu_factor = 1)
        w_ij = mu_factor * (dvx * dx + dvy * dy + dvz * dz + hubble_a2 * r2) * inv_r
        v_sig = signal_velocity(c_i, pairs[_C, c], w_ij)
        pi_ij = viscosity_pi(alpha, v_sig, w_ij, rho_i, pairs[_RHO, c], balsara_i,
                             pairs[_BALSARA, c])
        m_j = pairs[_M, c]
        work[_W_DX, c] = dx
        work[_W_DY, c] = dy
        work[_W_DZ, c] = dz
        if weights is None:
            pressure_part = pterm_i * dw_i + pairs[_PTERM, c] * dw_j
        else:
            pressure_part = (pterm_i * (pairs[_A, c] - g_i) * dw_i
                             + pairs[_PTERM, c] * (a_i - pairs[_G, c]) * dw_j)
        work[_W_RADIAL, c] = m_j * (pressure_part + pi_ij * dw_bar) * inv_r
        work[_W_HEAT, c] = m_j * pi_ij * w_ij
        work[_W_DWBAR, c] = dw_bar
        work[_W_VSIG, c] = v_sig
        if conduction is not None:
            inv_rho_ij = 2.0 / (rho_i + pairs[_RHO, c])
            v_u = np.sqrt(abs(p_i - pairs[_P, c]) * inv_rho_ij)
            du = u_i - pairs[_U, c]
            if sphenix is None:
                # Price (2008): du_i/dt = sum_j m_j alpha_c v_u (u_i - u_j) / rhobar_ij
                # dWbar/dr, v_u = sqrt(|P_i - P_j| / rhobar_ij)
                work[_W_COND, c] = m_j * alpha_c * v_u * du * inv_rho_ij * dw_bar
            else:
                # SPHENIX (module docstring): the pressure-weighted alpha_D of the pair, the
                # signal speed with the approach speed, the grad-h-weighted kernel gradients
                p_j = pairs[_P, c]
                p_sum = p_i + p_j
                # the plain mean where both are cold (P = 0: no weight to take)
                alpha_ij = ((p_i * alpha_d_i + p_j * pairs[_AD, c]) / p_sum if p_sum > 0.0
                            else 0.5 * (alpha_d_i + pairs[_AD, c]))
                v_d = 0.5 * alpha_ij * (v_u + abs(w_ij))
                work[_W_COND, c] = m_j * v_d * du * (f_i * dw_i / rho_i
                                                     + pairs[_F, c] * dw_j / pairs[_RHO, c])
                work[_W_LAP, c] = 2.0 * m_j * du / pairs[_RHO, c] * dw_i * inv_r


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def _target_sums(row, alpha, xi, yi, zi, vxi, vyi, vzi, h_i, pterm_i, rho_i, c_i, balsara_i,
                 cand, n_c, box_size, half, hubble_a2, mu_factor, keep, neighbours, pairs,
                 work, weights, a_i, g_i, conduction, alpha_c, u_i, p_i, sphenix, alpha_d_i,
                 f_i):
    """Acceleration, viscous entropy sum, max signal velocity, pair count, conductive du/dt
    (0 without conduction), and with SPHENIX's conduction the Laplacian of u and the largest
    viscosity alpha over the neighbours (0 otherwise) of one target.

    Passes over the group's candidates: flags (:func:`_neighbour_flags`), the neighbour
    list (:func:`compact`), the neighbours' candidate rows copied in list order, the pair terms
    (:func:`_pair_terms`); then the sums, in candidate order."""
    _neighbour_flags(xi, yi, zi, h_i, cand, n_c, box_size, half, keep)
    n = compact(keep, n_c, neighbours)
    # row by row (a gather per row): measured 3x faster than record by record
    for q in range(_DENSITY_ENTROPY_ROWS):
        for e in range(n):
            pairs[q, e] = cand[q, neighbours[e]]
    if weights is not None:
        for q in (_A, _G):
            for e in range(n):
                pairs[q, e] = cand[q, neighbours[e]]
    if conduction is not None:
        for q in (_U, _P):
            for e in range(n):
                pairs[q, e] = cand[q, neighbours[e]]
    if sphenix is not None:
        for q in (_AD, _AV, _F):
            for e in range(n):
                pairs[q, e] = cand[q, neighbours[e]]
    _pair_terms(row, alpha, xi, yi, zi, vxi, vyi, vzi, h_i, pterm_i, rho_i, c_i, balsara_i,
                pairs, n, box_size, half, hubble_a2, mu_factor, work, weights, a_i, g_i,
                conduction, alpha_c, u_i, p_i, sphenix, alpha_d_i, f_i)
    ax = 0.0
    ay = 0.0
    az = 0.0
    heating = 0.0
    v_sig_max = 0.0
    for e in range(n):
        radial = work[_W_RADIAL, e]
        ax -= radial * work[_W_DX, e]
        ay -= radial * work[_W_DY, e]
        az -= radial * work[_W_DZ, e]
        heating += work[_W_HEAT, e] * work[_W_DWBAR, e]
        v_sig_max = max(v_sig_max, work[_W_VSIG, e])
    conductive = 0.0
    if conduction is not None:
        for e in range(n):
            conductive += work[_W_COND, e]
    laplacian = 0.0
    alpha_v_max = 0.0
    if sphenix is not None:
        for e in range(n):
            laplacian += work[_W_LAP, e]
            alpha_v_max = max(alpha_v_max, pairs[_AV, e])
    return ax, ay, az, heating, v_sig_max, n, conductive, laplacian, alpha_v_max


@njit(cache=True, parallel=True)
def _force_groups(positions, velocities, masses, h_tree, pterm_tree, rho_tree, c_tree,
                  balsara_tree, particle_reach, reach, box_min, box_max, next_node, is_leaf,
                  first, count, slot, group_first, group_count, kernel_id, alpha, gamma,
                  box_size, hubble_a2, mu_factor, n_chunks, weights, conduction, alpha_c,
                  sphenix, acc_out, dadt_out, vsig_out, lap_out, alpha_v_out):
    """One candidate gather per group of targets, then the pair sums of each target.
    ``weights``: None (density-entropy SPH) or the (2, N) tree-order rows a, g of
    pressure-entropy SPH; ``conduction``: None or the (2, N) tree-order rows u, P of
    artificial conduction; ``sphenix``: None or the (3, N) tree-order rows alpha_D, alpha_V, f
    of SPHENIX's conduction (:func:`_pair_terms`), which fill ``lap_out`` and
    ``alpha_v_out``."""
    n_groups = group_first.shape[0]
    half = 0.5 * box_size
    pair_counts = np.zeros(n_chunks, dtype=np.int64)
    for chunk in prange(n_chunks):
        index = np.empty(2048, dtype=np.int64)
        flags = np.empty(2048, dtype=np.bool_)
        cand = np.empty((_ROWS, index.shape[0]))
        keep = np.empty(index.shape[0], dtype=np.bool_)
        neighbours = np.empty(index.shape[0], dtype=np.int64)
        pairs = np.empty((_ROWS, index.shape[0]))
        work = np.empty((_WORK_ROWS, index.shape[0]))
        row = kernel_row(kernel_id)
        lo = np.empty(3)
        hi = np.empty(3)
        n_pairs_chunk = 0
        for g in range(chunk * n_groups // n_chunks, (chunk + 1) * n_groups // n_chunks):
            start = group_first[g]
            stop = start + group_count[g]
            radius = group_box(positions, h_tree, slot, start, stop, lo, hi)
            n_c, index, flags = gather_group(
                box_min, box_max, next_node, is_leaf, first, count, reach, positions,
                particle_reach, lo, hi, radius, box_size, index, flags)
            if cand.shape[1] < index.shape[0]:
                cand = np.empty((_ROWS, index.shape[0]))
                keep = np.empty(index.shape[0], dtype=np.bool_)
                neighbours = np.empty(index.shape[0], dtype=np.int64)
                pairs = np.empty((_ROWS, index.shape[0]))
                work = np.empty((_WORK_ROWS, index.shape[0]))
            # row by row (a gather per row; measured faster than candidate by candidate)
            for d in range(3):
                for c in range(n_c):
                    cand[_X + d, c] = positions[index[c], d]
                for c in range(n_c):
                    cand[_VX + d, c] = velocities[index[c], d]
            gather_into(cand[_M], masses, index, n_c)
            gather_into(cand[_H], h_tree, index, n_c)
            gather_into(cand[_PTERM], pterm_tree, index, n_c)
            gather_into(cand[_RHO], rho_tree, index, n_c)
            gather_into(cand[_C], c_tree, index, n_c)
            gather_into(cand[_BALSARA], balsara_tree, index, n_c)
            a_i = 0.0
            g_i = 0.0
            u_i = 0.0
            p_i = 0.0
            if weights is not None:
                gather_into(cand[_A], weights[0], index, n_c)
                gather_into(cand[_G], weights[1], index, n_c)
            if conduction is not None:
                gather_into(cand[_U], conduction[0], index, n_c)
                gather_into(cand[_P], conduction[1], index, n_c)
            alpha_d_i = 0.0
            f_i = 0.0
            if sphenix is not None:
                gather_into(cand[_AD], sphenix[0], index, n_c)
                gather_into(cand[_AV], sphenix[1], index, n_c)
                gather_into(cand[_F], sphenix[2], index, n_c)
            for k in range(start, stop):
                s = slot[k]
                if s < 0:
                    continue
                if weights is not None:
                    a_i = weights[0, k]
                    g_i = weights[1, k]
                if conduction is not None:
                    u_i = conduction[0, k]
                    p_i = conduction[1, k]
                if sphenix is not None:
                    alpha_d_i = sphenix[0, k]
                    f_i = sphenix[2, k]
                rho_i = rho_tree[k]
                (ax, ay, az, heating, v_sig_max, n_pairs, conductive, laplacian,
                 alpha_v_max) = _target_sums(
                    row, alpha, positions[k, 0], positions[k, 1], positions[k, 2],
                    velocities[k, 0], velocities[k, 1], velocities[k, 2], h_tree[k],
                    pterm_tree[k], rho_i, c_tree[k], balsara_tree[k], cand, n_c, box_size,
                    half, hubble_a2, mu_factor, keep, neighbours, pairs, work, weights, a_i,
                    g_i, conduction, alpha_c, u_i, p_i, sphenix, alpha_d_i, f_i)
                acc_out[s, 0] = ax
                acc_out[s, 1] = ay
                acc_out[s, 2] = az
                dadt_out[s] = 0.5 * (gamma - 1.0) / rho_i ** (gamma - 1.0) * heating
                if conduction is not None:
                    dadt_out[s] += (gamma - 1.0) / rho_i ** (gamma - 1.0) * conductive
                vsig_out[s] = v_sig_max
                if sphenix is not None:
                    lap_out[s] = laplacian
                    alpha_v_out[s] = alpha_v_max
                n_pairs_chunk += n_pairs
        pair_counts[chunk] = n_pairs_chunk
    return pair_counts.sum()


def compute_hydro_forces(tree, positions, velocities, masses, smoothing_length, density,
                         grad_h, pressure, sound_speed, balsara, active, n_gas, kernel_id,
                         viscosity_alpha, gamma, box_size=None, hubble_a2=0.0, mu_factor=1.0,
                         group_size=SPH_GROUP_SIZE, check_tree=True, weighted_density=None,
                         weights=None, weight_correction=None, conduction_alpha=0.0,
                         internal_energy=None, diffusion_alphas=None,
                         viscosity_alphas=None) -> HydroResult:
    """Hydrodynamic accelerations, entropy rates and signal velocities of the active gas.

    Parameters
    ----------
    tree : galsph.tree.Tree
        Octree over all particles, built on ``positions`` (wrapped into [0, L) if periodic).
    positions, velocities : (N, 3) array_like of float
        All particles, original order (gas first: indices < n_gas).
    masses : (N,) array_like of float
    smoothing_length, density, grad_h, pressure, sound_speed, balsara : (n_gas,) array_like
        Current h (support radius), rho, f, P, c and Balsara factor F of *all* gas.
    active : (M,) array_like of int
        Sorted gas indices (< n_gas) that receive forces.
    n_gas : int
    kernel_id : int
        :attr:`galsph.sph.kernels.Kernel.id`.
    viscosity_alpha : float
        alpha of the artificial viscosity (0 switches it off).
    gamma : float
        Adiabatic index.
    box_size : None or float or (3,) array_like, optional
        Periodic box lengths (None: open boundaries).
    hubble_a2, mu_factor : float, optional
        Comoving runs (primed variables, velocities p = a^2 dx'/dt): a^2 H and the mu factor
        a^((3 gamma - 5) / 2) of the approach speed ``w_ij = mu (p_ij . r'_ij + a^2 H r'^2) /
        r'`` (GADGET-2 ``hydra.c``; module docstring). The defaults 0 and 1 are the Newtonian
        w_ij.
    group_size : int, optional
        Largest number of tree particles sharing one neighbour walk (speed only).
    check_tree : bool, optional
        Check that ``tree`` was built (or refitted) over ``positions`` (an O(N) pass; the
        integrator, whose tree is, passes False).
    weighted_density, weights, weight_correction : (n_gas,) array_like, optional
        Pressure-entropy SPH (all three or none; module docstring): rho_bar, the entropy
        weights a = A^(1/gamma) and g of all gas; ``pressure`` is then P = y^gamma and
        ``grad_h`` is unused.
    conduction_alpha : float, optional
        Coefficient of Price (2008)'s artificial conduction (0: off; module docstring).
    internal_energy : (n_gas,) array_like, optional
        u of all gas (needed with conduction; the scheme's u, A rho^(gamma - 1) / (gamma - 1)
        with the scheme's density).
    diffusion_alphas, viscosity_alphas : (n_gas,) array_like, optional
        SPHENIX's conduction (both or neither; module docstring): every gas particle's
        conduction coefficient alpha_D and viscosity alpha; ``conduction_alpha`` is then
        unused, and the result carries the Laplacian of u and the largest neighbour alpha.

    Returns
    -------
    HydroResult
    """
    active, box, tree_velocities, tree_masses = validate_common(
        tree, positions, velocities, masses, active, n_gas, kernel_id, box_size, check_tree)
    n_gas = int(n_gas)
    fields = {}
    weighted = [weighted_density, weights, weight_correction]
    if any(value is None for value in weighted) and not all(value is None for value in weighted):
        raise ValueError("pressure-entropy SPH needs weighted_density, weights and "
                         "weight_correction together")
    named = [("smoothing_length", smoothing_length), ("density", density),
             ("grad_h", grad_h), ("pressure", pressure), ("sound_speed", sound_speed),
             ("balsara", balsara)]
    if weights is not None:
        named += [("weighted_density", weighted_density), ("weights", weights),
                  ("weight_correction", weight_correction)]
    conduction_alpha = float(conduction_alpha)
    if not conduction_alpha >= 0:
        raise ValueError(f"conduction_alpha must be >= 0, got {conduction_alpha}")
    sphenix = diffusion_alphas is not None
    if sphenix != (viscosity_alphas is not None):
        raise ValueError("SPHENIX conduction needs diffusion_alphas and viscosity_alphas "
                         "together")
    conducting = conduction_alpha > 0 or sphenix
    if conducting:
        if internal_energy is None:
            raise ValueError("artificial conduction needs internal_energy")
        named.append(("internal_energy", internal_energy))
    if sphenix:
        named += [("diffusion_alphas", diffusion_alphas),
                  ("viscosity_alphas", viscosity_alphas)]
    for name, values in named:
        values = np.ascontiguousarray(values, dtype=np.float64)
        if values.shape != (n_gas,):
            raise ValueError(f"{name} must have shape ({n_gas},), got {values.shape}")
        fields[name] = values
    for name in ("smoothing_length", "density") + (() if weights is None
                                                   else ("weighted_density", "weights")):
        bad = ~(fields[name] > 0) | ~np.isfinite(fields[name])
        if bad.any():
            i = int(np.argmax(bad))
            raise ValueError(f"{name} must be finite and > 0; gas particle {i} has "
                             f"{fields[name][i]}")
    m = active.shape[0]
    acceleration = np.zeros((m, 3))
    entropy_rate = np.zeros(m)
    max_signal_velocity = np.zeros(m)
    # SPHENIX's outputs (empty arrays for numba otherwise; the result carries None then)
    laplacian = np.zeros(m if sphenix else 0)
    alpha_v_max = np.zeros(m if sphenix else 0)
    switch_inputs = (laplacian, alpha_v_max) if sphenix else (None, None)
    if m == 0:
        return HydroResult(acceleration, entropy_rate, max_signal_velocity, 0, *switch_inputs)
    order = tree.order
    h = fields["smoothing_length"]
    weight_rows = None
    if weights is None:
        pterm = fields["grad_h"] * fields["pressure"] / fields["density"] ** 2
    else:
        pterm = fields["pressure"] / (fields["weighted_density"] ** 2 * fields["weights"])
        weight_rows = np.stack([tree_order_field(order, n_gas, fields["weights"], 0.0),
                                tree_order_field(order, n_gas, fields["weight_correction"],
                                                 0.0)])
    conduction_rows = None
    if conducting:
        conduction_rows = np.stack([
            tree_order_field(order, n_gas, fields["internal_energy"], 0.0),
            tree_order_field(order, n_gas, fields["pressure"], 0.0)])
    sphenix_rows = None
    if sphenix:
        sphenix_rows = np.stack([
            tree_order_field(order, n_gas, fields["diffusion_alphas"], 0.0),
            tree_order_field(order, n_gas, fields["viscosity_alphas"], 0.0),
            tree_order_field(order, n_gas, fields["grad_h"], 0.0)])
    h_tree = tree_order_field(order, n_gas, h, -1.0)
    walk = prepare_walk(tree, active, h_tree, group_size)
    pair_count = _force_groups(
        tree.positions, tree_velocities, tree_masses, h_tree,
        tree_order_field(order, n_gas, pterm, 0.0),
        tree_order_field(order, n_gas, fields["density"], 1.0),
        tree_order_field(order, n_gas, fields["sound_speed"], 0.0),
        tree_order_field(order, n_gas, fields["balsara"], 0.0),
        h_tree, walk.reach, tree.box_min, tree.box_max, tree.next_node, tree.is_leaf,
        tree.first, tree.count, walk.slot, walk.group_first, walk.group_count, int(kernel_id),
        float(viscosity_alpha), float(gamma), box, float(hubble_a2), float(mu_factor),
        walk.n_chunks, weight_rows, conduction_rows, conduction_alpha, sphenix_rows,
        acceleration, entropy_rate, max_signal_velocity, laplacian, alpha_v_max)
    if weights is not None:
        # the entropy rate of u_i = A_i rho_bar_i^(gamma - 1) / (gamma - 1) (module docstring)
        entropy_rate *= (fields["density"][active] / fields["weighted_density"][active]) \
            ** (gamma - 1.0)
    return HydroResult(acceleration, entropy_rate, max_signal_velocity, int(pair_count),
                       *switch_inputs)
