"""Direct O(N^2) summation of softened gravity: the reference for tests and small N.

Purpose
-------
Exact (to round-off) accelerations and potentials from every pair, with the same pair
functions as the tree (:mod:`galsph.gravity.softening`), parallel over targets.

References
----------
Springel (2005), MNRAS 364, 1105, eq. 4 (softened pair potential).

Parameters read: none.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from galsph.gravity.softening import (SPLINE_SUPPORT_FACTOR, softened_force_and_potential,
                                      softened_potential)


@njit(cache=True, parallel=True)
def _direct_kernel(positions, masses, support, targets, G):
    """Accelerations and potentials at particles ``targets`` from all other particles."""
    n = positions.shape[0]
    n_targets = targets.shape[0]
    acc = np.zeros((n_targets, 3))
    pot = np.zeros(n_targets)
    for t in prange(n_targets):
        i = targets[t]
        xi = positions[i, 0]
        yi = positions[i, 1]
        zi = positions[i, 2]
        hi = support[i]
        ax = 0.0
        ay = 0.0
        az = 0.0
        phi = 0.0
        for j in range(n):
            if j == i:
                continue
            dx = xi - positions[j, 0]
            dy = yi - positions[j, 1]
            dz = zi - positions[j, 2]
            r = np.sqrt(dx * dx + dy * dy + dz * dz)
            h = max(hi, support[j])
            f, p = softened_force_and_potential(r, h)
            mf = masses[j] * f
            ax -= mf * dx
            ay -= mf * dy
            az -= mf * dz
            phi += masses[j] * p
        acc[t, 0] = G * ax
        acc[t, 1] = G * ay
        acc[t, 2] = G * az
        pot[t] = G * phi
    return acc, pot


def direct_gravity(positions, masses, softening, G, targets=None):
    """Softened accelerations and potentials by direct summation over all pairs.

    Parameters
    ----------
    positions : (N, 3) array_like of float
    masses : (N,) array_like of float
    softening : float or (N,) array_like of float
        Plummer-equivalent softening epsilon (spline support 2.8 epsilon).
    G : float
        Gravitational constant.
    targets : (M,) array_like of int, optional
        Indices of the particles that receive forces (default: all).

    Returns
    -------
    acc : (M, 3) ndarray
        Accelerations of the targets.
    pot : (M,) ndarray
        Potentials of the targets (self-interaction excluded).
    """
    positions = np.ascontiguousarray(positions, dtype=np.float64)
    n = positions.shape[0]
    masses = np.ascontiguousarray(np.broadcast_to(np.asarray(masses, dtype=np.float64), (n,)))
    support = SPLINE_SUPPORT_FACTOR * np.ascontiguousarray(
        np.broadcast_to(np.asarray(softening, dtype=np.float64), (n,)))
    if targets is None:
        targets = np.arange(n, dtype=np.int64)
    targets = np.ascontiguousarray(targets, dtype=np.int64)
    return _direct_kernel(positions, masses, support, targets, float(G))


@njit(cache=True, inline="always", error_model="numpy")
def _pairs_after(positions, masses, support, i):
    """m_i sum over j > i of m_j phi(r_ij, max(h_i, h_j)) (per unit G)."""
    xi = positions[i, 0]
    yi = positions[i, 1]
    zi = positions[i, 2]
    hi = support[i]
    inner = 0.0
    for j in range(i + 1, positions.shape[0]):
        dx = xi - positions[j, 0]
        dy = yi - positions[j, 1]
        dz = zi - positions[j, 2]
        r = np.sqrt(dx * dx + dy * dy + dz * dz)
        inner += masses[j] * softened_potential(r, max(hi, support[j]))
    return masses[i] * inner


@njit(cache=True, parallel=True, error_model="numpy")
def _pair_energy_kernel(positions, masses, support):
    """Sum over pairs i < j of m_i m_j phi(r_ij, max(h_i, h_j)) (per unit G).

    Row ``r`` takes the pairs of particle ``r`` and of particle ``n - 1 - r`` with the particles
    after them: ``n - 1`` pairs per row, so the rows are equal work for the parallel loop.
    """
    n = positions.shape[0]
    total = 0.0
    for row in prange((n + 1) // 2):
        partial = _pairs_after(positions, masses, support, row)
        if n - 1 - row != row:
            partial += _pairs_after(positions, masses, support, n - 1 - row)
        total += partial
    return total


def potential_energy(positions, masses, softening, G):
    """Total softened potential energy W = sum over pairs of G m_i m_j phi(r_ij) by direct
    summation (each pair once, no self-energy): the exact reference for energy budgets, which
    a tree's potentials only approximate (their error enters W at the 1e-5 level at the
    default opening angle, as large as the integration's own energy error).

    Parameters as :func:`direct_gravity`; returns a float.
    """
    positions = np.ascontiguousarray(positions, dtype=np.float64)
    n = positions.shape[0]
    masses = np.ascontiguousarray(np.broadcast_to(np.asarray(masses, dtype=np.float64), (n,)))
    support = SPLINE_SUPPORT_FACTOR * np.ascontiguousarray(
        np.broadcast_to(np.asarray(softening, dtype=np.float64), (n,)))
    return float(G) * float(_pair_energy_kernel(positions, masses, support))
