"""TreePM gravity in a periodic cube: the tree's short range plus the mesh's long range.

Purpose
-------
DESIGN §2.2 (Springel 2005, §2.3; SWIFT's mesh gravity): the periodic potential of every
particle is split with a Gaussian of scale ``r_s = a_smooth L / N_mesh`` into a long-range
part, computed on the mesh (:func:`galsph.gravity.mesh.mesh_gravity`), and a short-range
part, -G m erfc(r / 2 r_s) / r, summed by the octree walk with minimum images and a cut at
``r_cut = r_cut_max r_s`` (:func:`galsph.gravity.tree.tree_gravity` with ``box_size``).

The potential follows the Ewald reference's convention (:mod:`galsph.references.ewald`, the
mean density subtracted; the particle's own images and background included, its own
singular term not), which takes two constants beside the two sums:

- the mesh gives each target its own long-range potential, -G m erf(r / 2 r_s) / r at
  r -> 0 = -G m / (sqrt(pi) r_s), that belongs to the excluded singular term: + G m_i /
  (sqrt(pi) r_s) takes it back out;
- the mesh's k = 0 mode is zero, but the short-range kernel has a mean: its Fourier
  transform at k -> 0 is -4 pi G r_s^2 per unit mass, so the short-range sum has the box
  mean -4 pi G r_s^2 M / L^3 that the Ewald convention does not: + 4 pi G r_s^2 M / L^3
  (measured: the mesh's far-field potential of a point mass sits 4 pi r_s^2 G m / L^3 below
  Ewald minus the short range).

Neither changes a force; both make the energy 1/2 sum m phi the one of the Ewald sum.

The mesh is recomputed on every call (every force computation of a run); GADGET-2 and SWIFT
keep it for a long-range step instead.

Parameters read (passed in): ``Gravity: mesh_side_length, a_smooth, r_cut_max, opening,
theta, alpha``.
"""

from __future__ import annotations

import math

import numpy as np

from galsph.config import PARAMETERS, ParameterError
from galsph.gravity.mesh import mesh_gravity
from galsph.gravity.tree import _inverse_permutation, tree_gravity


def mesh_scales(box_size, mesh_side_length, a_smooth, r_cut_max):
    """``(r_s, r_cut)`` from SWIFT's parameters, checked as SWIFT checks them.

    Raises
    ------
    ParameterError
        Odd or too small a mesh (the cut must stay below half the box:
        2 a_smooth r_cut_max < N_mesh), non-positive a_smooth or r_cut_max.
    """
    n_mesh = int(mesh_side_length)
    if n_mesh != mesh_side_length or n_mesh < 2 or n_mesh % 2:
        raise ParameterError(f"Gravity:mesh_side_length must be an even integer >= 2, got "
                             f"{mesh_side_length!r}")
    if not a_smooth > 0:
        raise ParameterError(f"Gravity:a_smooth must be > 0, got {a_smooth!r}")
    if not r_cut_max > 0:
        raise ParameterError(f"Gravity:r_cut_max must be > 0, got {r_cut_max!r}")
    if not 2.0 * a_smooth * r_cut_max < n_mesh:
        raise ParameterError(f"Gravity:mesh_side_length = {n_mesh} is too small for a_smooth = "
                             f"{a_smooth} and r_cut_max = {r_cut_max}: the cut r_cut_max r_s "
                             f"must stay below half the box, i.e. more than "
                             f"{int(2 * a_smooth * r_cut_max)} mesh cells per side")
    r_s = a_smooth * box_size / n_mesh
    return r_s, r_cut_max * r_s


def treepm_gravity(tree, active, G, box_size, mesh_side_length, a_smooth, r_cut_max,
                   mesh_interlacing=True, opening=None, theta=None, alpha=None, acc_old=None,
                   workers=1, float32_sums=True):
    """Periodic accelerations and potentials of the active particles (TreePM).

    Parameters
    ----------
    tree : galsph.tree.Tree
        Octree over all particles, positions in [0, L).
    active : (M,) array_like of int
        Sorted indices of the particles that receive forces.
    G : float
    box_size : float
        Side L of the periodic cube.
    mesh_side_length, a_smooth, r_cut_max
        SWIFT's names: mesh points per side, r_s = a_smooth L / N_mesh, r_cut = r_cut_max r_s.
    mesh_interlacing : bool, optional
        The interlaced second mesh (:mod:`galsph.gravity.mesh`; False: GADGET-2's mesh).
    opening, theta, alpha, acc_old
        As :func:`galsph.gravity.tree.tree_gravity`; ``acc_old`` is the last total |a|.
        Without it (or where it is not positive) the relative criterion takes |a| from a
        geometric TreePM pass first (the same mesh).
    workers : int, optional
        Threads of the FFT.
    float32_sums : bool, optional
        The short-range walk's list sums in float32 where they can be (default;
        :func:`galsph.gravity.tree.tree_gravity`); False: float64.

    Returns
    -------
    acc : (M, 3) ndarray
    pot : (M,) ndarray
        The Ewald convention (module docstring).
    counts : dict
        The tree walk's counts (:func:`galsph.gravity.tree.tree_gravity`).
    """
    if opening is None:
        opening = PARAMETERS["Gravity"]["opening"][0]
    box_size = float(box_size)
    r_s, r_cut = mesh_scales(box_size, mesh_side_length, a_smooth, r_cut_max)
    active = np.ascontiguousarray(active, dtype=np.int64)
    slots = _inverse_permutation(tree.order)[active]
    acc_mesh, pot_mesh = mesh_gravity(tree.positions, tree.masses, box_size,
                                      int(mesh_side_length), r_s, G, workers=workers,
                                      targets=slots, interlace=bool(mesh_interlacing))
    pot_mesh += G * (tree.masses[slots] / (math.sqrt(math.pi) * r_s)
                     + 4.0 * math.pi * r_s ** 2 * tree.masses.sum() / box_size ** 3)
    short = {"box_size": box_size, "r_s": r_s, "r_cut": r_cut,
             "float32_sums": bool(float32_sums)}
    first_counts = {}
    if opening == "relative" and (acc_old is None or not np.all(np.asarray(acc_old) > 0)):
        acc_first, _, first_counts = tree_gravity(tree, active, G, opening="geometric",
                                                  theta=theta, **short)
        acc_first += acc_mesh
        acc_old = np.sqrt(np.einsum("ij,ij->i", acc_first, acc_first))
    acc, pot, counts = tree_gravity(tree, active, G, opening=opening, theta=theta, alpha=alpha,
                                    acc_old=acc_old, **short)
    for name, value in first_counts.items():
        counts[name] += value
    return acc + acc_mesh, pot + pot_mesh, counts
