"""The particle-mesh half of TreePM: the long-range periodic field of all particles.

Purpose
-------
DESIGN §2.2: in a periodic box the potential of a point mass is split in Fourier space
(Springel 2005, §2.3, eqs. 20-22),

    phi_k = phi_k^long + phi_k^short,   phi_k^long = phi_k exp(-k^2 r_s^2),

with phi_k = -4 pi G rho_k / k^2. The long-range part is computed here, on a mesh; the
short-range part, -G m erfc(r / 2 r_s) / r, by the tree walk
(:mod:`galsph.gravity.shortrange`). The whole mesh step sits behind one function,
:func:`mesh_gravity` (deposit -> transform -> gradient -> interpolate), so that a
distributed FFT can replace it.

Steps
-----
1. **Deposit** (cloud in cell, CIC; Hockney & Eastwood 1988, §5-3): mesh points at
   ``x_c = c L / N_mesh``; each particle's mass goes to the 8 surrounding points with the
   trilinear weights; rho = mass / cell volume. Particles are counted into x-slabs first,
   so each parallel task writes only its own slab: no races and a result that does not
   depend on the thread count.
2. **Transform**: ``scipy.fft.rfftn`` (real to half-complex, ``workers`` threads).
3. **Green's function**: ``phi_k = -4 pi G exp(-k^2 r_s^2) / k^2 rho_k / W(k)^2``, phi_0 = 0
   (the mean density subtracted, as in the Ewald reference :mod:`galsph.references.ewald`),
   where ``W(k) = prod_d sinc^2(k_d Delta / 2)`` is the CIC window: dividing by it twice
   undoes the smoothing of the assignment and of the interpolation (GADGET-2's and SWIFT's
   deconvolution).
4. **Gradient**: spectral, ``a_k = -i k phi_k`` (three inverse transforms), with the
   Nyquist planes' derivative set to zero so that the operator is odd in real space and the
   mesh conserves momentum to round-off. GADGET/SWIFT's 4-point finite difference
   (``gradient="finite_difference"``, ``a = -[2/3 (phi_{+1} - phi_{-1}) - 1/12 (phi_{+2} -
   phi_{-2})] / Delta``) has the transfer function ``1 - (k Delta)^4 / 30 + ...``: ~3 % of
   the force lost at k Delta = 1, where exp(-k^2 r_s^2) still keeps 21 % of the field at
   a_smooth = 1.25. Against Ewald (``scripts/bench_periodic.py``, clustered box, N = 2e4,
   64^3): RMS 1.65e-3 spectral, 2.1e-3 finite difference with the interlaced mesh; without
   interlacing the two are alike (3.9e-3, 4.1e-3), the aliasing dominating.
5. **Interpolate** the potential and the three force components back to the targets with
   the same CIC weights (same kernel both ways: no self-force).

**Interlacing** (Hockney & Eastwood 1988, §7-8), on by default (``Gravity:
mesh_interlacing``): the CIC errors of a_smooth = 1.25 are mostly aliasing (the mesh forces
of one point mass err by 1.1e-2 RMS at 2-4 r_s; measured), which is what keeps the plain
GADGET-2/SWIFT mesh at RMS 3.9e-3 on the clustered test, above the 3e-3 target. A second
mesh displaced by half a cell along the diagonal, delta = (Delta / 2)(1, 1, 1), gets its own
deposit; in Fourier space ``rho_k = [rho_k^A + exp(i k . delta) rho_k^B] / 2`` cancels the
aliases of odd order; the potential goes back to both meshes (``phi_k^B = exp(-i k . delta)
phi_k``) and the two interpolations are averaged. Measured: the point-mass errors fall ~4.5x
(1.1e-2 -> 2.4e-3 at 2-4 r_s) and the clustered test to RMS 1.65e-3 (the rest: the cut, the
tree), for twice the mesh work (0.032 s instead of 0.012 s of a 0.15 s TreePM step at
N = 2e4, 64^3). Both meshes use the same kernels both ways, so the scheme still conserves
momentum.

The result is the long-range field of *all* particles, each target's own long-range
potential included (:mod:`galsph.gravity.treepm` adds back what the split takes from it).

References
----------
Hockney & Eastwood (1988), Computer Simulation Using Particles (CIC §5-3, interlacing §7-8);
Springel (2005), MNRAS 364, 1105, §2.3; Schaller et al. (2024), MNRAS 530, 2378 (SWIFT).

Parameters read: none here; ``Gravity: mesh_side_length, a_smooth, mesh_interlacing`` reach it
through :mod:`galsph.gravity.treepm`.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import scipy.fft
from numba import njit, prange

MESH_GRADIENTS = ("spectral", "finite_difference")


@njit(cache=True)
def _slab_order(positions, n_mesh, inv_cell):
    """Particle indices sorted by their x-slab (counting sort) and each slab's start."""
    n = positions.shape[0]
    slab = np.empty(n, dtype=np.int64)
    start = np.zeros(n_mesh + 1, dtype=np.int64)
    for p in range(n):
        i = min(int(positions[p, 0] * inv_cell), n_mesh - 1)
        slab[p] = i
        start[i + 1] += 1
    for i in range(n_mesh):
        start[i + 1] += start[i]
    fill = start[:-1].copy()
    order = np.empty(n, dtype=np.int64)
    for p in range(n):
        order[fill[slab[p]]] = p
        fill[slab[p]] += 1
    return order, start


@njit(cache=True, inline="always")
def _cic_cell(x, inv_cell, n_mesh):
    """Lower mesh index along one axis and the weight of the upper one."""
    s = x * inv_cell
    i = min(int(s), n_mesh - 1)
    return i, s - i


@njit(cache=True, parallel=True)
def _deposit(positions, masses, order, start, n_mesh, inv_cell):
    """CIC density (mass / cell volume) on the N^3 mesh; task i writes only slab i."""
    rho = np.zeros((n_mesh, n_mesh, n_mesh))
    volume_inv = inv_cell ** 3
    for slab in prange(n_mesh):
        i = np.int64(slab)  # the prange index may be unsigned; mixed with int64: float64
        # particles of slab i put (1 - dx) here, those of slab i - 1 put dx
        for side in range(2):
            source = i if side == 0 else (i - 1) % n_mesh
            for q in range(start[source], start[source + 1]):
                p = order[q]
                _, dx = _cic_cell(positions[p, 0], inv_cell, n_mesh)
                wx = 1.0 - dx if side == 0 else dx
                j, dy = _cic_cell(positions[p, 1], inv_cell, n_mesh)
                k, dz = _cic_cell(positions[p, 2], inv_cell, n_mesh)
                j1 = (j + 1) % n_mesh
                k1 = (k + 1) % n_mesh
                w = masses[p] * volume_inv * wx
                rho[i, j, k] += w * (1.0 - dy) * (1.0 - dz)
                rho[i, j, k1] += w * (1.0 - dy) * dz
                rho[i, j1, k] += w * dy * (1.0 - dz)
                rho[i, j1, k1] += w * dy * dz
    return rho


@njit(cache=True, parallel=True)
def _finite_difference(phi, inv_cell):
    """-grad phi by the 4-point stencil along each axis (GADGET-2, SWIFT)."""
    n = phi.shape[0]
    ax = np.empty_like(phi)
    ay = np.empty_like(phi)
    az = np.empty_like(phi)
    c1 = 2.0 / 3.0 * inv_cell
    c2 = 1.0 / 12.0 * inv_cell
    for plane in prange(n):
        i = np.int64(plane)
        ip1, im1, ip2, im2 = (i + 1) % n, (i - 1) % n, (i + 2) % n, (i - 2) % n
        for j in range(n):
            jp1, jm1, jp2, jm2 = (j + 1) % n, (j - 1) % n, (j + 2) % n, (j - 2) % n
            for k in range(n):
                kp1, km1, kp2, km2 = (k + 1) % n, (k - 1) % n, (k + 2) % n, (k - 2) % n
                ax[i, j, k] = -(c1 * (phi[ip1, j, k] - phi[im1, j, k])
                                - c2 * (phi[ip2, j, k] - phi[im2, j, k]))
                ay[i, j, k] = -(c1 * (phi[i, jp1, k] - phi[i, jm1, k])
                                - c2 * (phi[i, jp2, k] - phi[i, jm2, k]))
                az[i, j, k] = -(c1 * (phi[i, j, kp1] - phi[i, j, km1])
                                - c2 * (phi[i, j, kp2] - phi[i, j, km2]))
    return ax, ay, az


@njit(cache=True, parallel=True)
def _interpolate(positions, targets, inv_cell, phi, ax, ay, az, G):
    """CIC interpolation of the potential and force meshes to ``positions[targets]``."""
    n_mesh = phi.shape[0]
    n_t = targets.shape[0]
    acc = np.empty((n_t, 3))
    pot = np.empty(n_t)
    for t in prange(n_t):
        p = targets[t]
        i, dx = _cic_cell(positions[p, 0], inv_cell, n_mesh)
        j, dy = _cic_cell(positions[p, 1], inv_cell, n_mesh)
        k, dz = _cic_cell(positions[p, 2], inv_cell, n_mesh)
        s_phi = 0.0
        s_x = 0.0
        s_y = 0.0
        s_z = 0.0
        for a in range(2):
            wa = dx if a else 1.0 - dx
            ia = (i + a) % n_mesh
            for b in range(2):
                wb = wa * (dy if b else 1.0 - dy)
                jb = (j + b) % n_mesh
                for c in range(2):
                    w = wb * (dz if c else 1.0 - dz)
                    kc = (k + c) % n_mesh
                    s_phi += w * phi[ia, jb, kc]
                    s_x += w * ax[ia, jb, kc]
                    s_y += w * ay[ia, jb, kc]
                    s_z += w * az[ia, jb, kc]
        pot[t] = G * s_phi
        acc[t, 0] = G * s_x
        acc[t, 1] = G * s_y
        acc[t, 2] = G * s_z
    return acc, pot


@functools.lru_cache(maxsize=4)
def _green_function(n_mesh, box_size, r_s):
    """Per unit G: -4 pi exp(-k^2 r_s^2) / (k^2 W(k)^2) on the rfftn half mesh (0 at k = 0);
    the wave numbers of the full axes and of the half axis, the Nyquist derivative zeroed;
    and exp(i k . delta), delta = (Delta / 2)(1, 1, 1), the phase of the interlaced mesh."""
    cell = box_size / n_mesh
    k_full = 2.0 * math.pi * np.fft.fftfreq(n_mesh, d=cell)
    k_half = 2.0 * math.pi * np.fft.rfftfreq(n_mesh, d=cell)
    kx = k_full[:, None, None]
    ky = k_full[None, :, None]
    kz = k_half[None, None, :]
    k2 = kx ** 2 + ky ** 2 + kz ** 2
    # CIC window per axis: sinc^2(k Delta / 2); np.sinc(x) = sin(pi x) / (pi x)
    window = (np.sinc(kx * cell / (2 * math.pi)) * np.sinc(ky * cell / (2 * math.pi))
              * np.sinc(kz * cell / (2 * math.pi))) ** 2
    k2[0, 0, 0] = 1.0
    green = -4.0 * math.pi * np.exp(-k2 * r_s ** 2) / (k2 * window ** 2)
    green[0, 0, 0] = 0.0
    derivative_full = k_full.copy()
    derivative_half = k_half.copy()
    derivative_full[n_mesh // 2] = 0.0
    derivative_half[-1] = 0.0
    shift_phase = np.exp(0.5j * cell * (kx + ky + kz))
    for array in (green, derivative_full, derivative_half, shift_phase):
        array.setflags(write=False)
    return green, derivative_full, derivative_half, shift_phase


def _density_transform(positions, masses, n_mesh, inv_cell, workers):
    """rfftn of the CIC density of ``positions`` on the mesh."""
    order, start = _slab_order(positions, n_mesh, inv_cell)
    return scipy.fft.rfftn(_deposit(positions, masses, order, start, n_mesh, inv_cell),
                           workers=workers)


def _field_at(positions, targets, phi_k, derivative, n_mesh, inv_cell, G, workers, gradient):
    """Potential and force meshes from phi_k (step 4), interpolated to the targets (step 5)."""
    shape = (n_mesh, n_mesh, n_mesh)
    phi = scipy.fft.irfftn(phi_k, s=shape, workers=workers)
    if gradient == "spectral":
        k_full, k_half = derivative
        forces = [scipy.fft.irfftn(-1j * k * phi_k, s=shape, workers=workers)
                  for k in (k_full[:, None, None], k_full[None, :, None],
                            k_half[None, None, :])]
    else:
        forces = _finite_difference(phi, inv_cell)
    return _interpolate(positions, targets, inv_cell, phi, *forces, G)


def mesh_gravity(positions, masses, box_size, n_mesh, r_s, G, workers=1, targets=None,
                 gradient="spectral", interlace=True):
    """Long-range accelerations and potentials on a periodic mesh (deposit -> FFT ->
    gradient -> interpolate).

    Parameters
    ----------
    positions : (N, 3) ndarray of float64
        Positions wrapped into [0, L) (the caller's job, done once at the border).
    masses : (N,) ndarray of float64
    box_size : float
        Side L of the cubic box.
    n_mesh : int
        Mesh points per side (even, as SWIFT requires).
    r_s : float
        Split scale: the long-range Green's function carries exp(-k^2 r_s^2).
    G : float
    workers : int, optional
        Threads of ``scipy.fft`` (default 1).
    targets : (M,) ndarray of int, optional
        Indices of the particles whose field is wanted (default: all).
    gradient : {"spectral", "finite_difference"}, optional
        How the force meshes are made from the potential (module docstring, step 4).
    interlace : bool, optional
        Add the interlaced mesh (module docstring); False is GADGET-2's and SWIFT's mesh.

    Returns
    -------
    acc : (M, 3) ndarray
    pot : (M,) ndarray
        The long-range field of all particles at the targets (each target's own included),
        mean density subtracted.
    """
    if gradient not in MESH_GRADIENTS:
        raise ValueError(f"unknown mesh gradient {gradient!r}; options: "
                         f"{', '.join(MESH_GRADIENTS)}")
    n_mesh = int(n_mesh)
    if n_mesh < 2 or n_mesh % 2:
        raise ValueError(f"n_mesh must be even and >= 2, got {n_mesh}")
    box_size = float(box_size)
    inv_cell = n_mesh / box_size
    targets = np.arange(positions.shape[0], dtype=np.int64) if targets is None else \
        np.ascontiguousarray(targets, dtype=np.int64)
    green, k_full, k_half, shift_phase = _green_function(n_mesh, box_size, float(r_s))
    field_at = functools.partial(_field_at, targets=targets, derivative=(k_full, k_half),
                                 n_mesh=n_mesh, inv_cell=inv_cell, G=float(G), workers=workers,
                                 gradient=gradient)
    rho_k = _density_transform(positions, masses, n_mesh, inv_cell, workers)
    if not interlace:
        return field_at(positions, phi_k=rho_k * green)
    # the second mesh's points sit at x_c - delta: the particles move by +delta instead
    shifted = (positions + 0.5 / inv_cell) % box_size
    rho_k += shift_phase * _density_transform(shifted, masses, n_mesh, inv_cell, workers)
    phi_k = 0.5 * green * rho_k
    acc, pot = field_at(positions, phi_k=phi_k)
    acc_b, pot_b = field_at(shifted, phi_k=phi_k * shift_phase.conj())
    return 0.5 * (acc + acc_b), 0.5 * (pot + pot_b)


def cic_density(positions, masses, box_size: float, n_mesh: int) -> np.ndarray:
    """The CIC mass density (mass / cell volume) of ``positions`` on the n_mesh^3 mesh of step
    1, mesh points at c L / n_mesh; positions are folded into the box first (for analysis:
    power spectra, :mod:`galsph.analysis.power`)."""
    positions = np.mod(np.asarray(positions, dtype=np.float64), box_size)
    positions[positions >= box_size] = 0.0  # np.mod can round up to L
    inv_cell = n_mesh / box_size
    order, start = _slab_order(positions, n_mesh, inv_cell)
    return _deposit(positions, np.ascontiguousarray(masses, dtype=np.float64), order, start,
                    n_mesh, inv_cell)
