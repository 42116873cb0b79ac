"""Halos of a periodic box: friends-of-friends groups with a spherical-overdensity pass.

Friends of friends (Davis et al. 1985)
--------------------------------------
Dark-matter particles closer than b times the mean dark-matter spacing (b = 0.2) are linked,
with periodic distances: the pairs come from ``scipy.spatial.cKDTree(boxsize=L).query_pairs``
and the groups are the connected components of that graph
(``scipy.sparse.csgraph.connected_components``). Gas particles join the group of their nearest
dark-matter particle when it lies within the linking length (GADGET-4's and SUBFIND's rule:
only the primary type links). Groups with fewer than ``min_members`` (20) dark-matter particles
are dropped.

Per group: the dark-matter and gas counts and masses, total mass, gas fraction, centre of mass
(members unwrapped around the group's first particle), mass-weighted peculiar velocity, and
the centre of the spherical-overdensity pass: the member with the lowest ``Potential``
(GADGET-4's FoF/SO centre; the centre of mass when the file has no potential).

Spherical overdensity
---------------------
Around that centre, every particle of the box (dark matter and gas) is counted outward in
comoving radius r; R_200c is the first radius at which the enclosed mean density falls below
200 rho_crit(z) (physical: M(<r) / (4/3 pi (a r)^3) = 200 * 3 H(z)^2 / (8 pi G)), and M_200c the
mass inside it. The search radius starts at twice the R_200c of the FoF mass and doubles when
the crossing is not inside it.

Units: masses in Msun/h, positions and radii in comoving Mpc/h, velocities (peculiar) in km/s,
so that the mass function compares with colossus's (:mod:`galsph.references.linear_power`).
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from galsph.units import MPC_IN_CM, MSUN_IN_G

LINKING_LENGTH = 0.2
MIN_MEMBERS = 20
OVERDENSITY = 200.0


def friends_of_friends(positions, box_size: float, linking_length: float) -> np.ndarray:
    """Group label of every point (0 .. n_groups - 1, singletons included), periodic."""
    points = np.mod(np.asarray(positions, dtype=np.float64), box_size)
    points[points >= box_size] = 0.0
    tree = cKDTree(points, boxsize=box_size)
    pairs = tree.query_pairs(linking_length, output_type="ndarray")
    n = len(points)
    graph = coo_matrix((np.ones(len(pairs), dtype=np.int8), (pairs[:, 0], pairs[:, 1])),
                       shape=(n, n))
    return connected_components(graph, directed=False)[1]


def _unwrapped(points, reference, box_size):
    difference = points - reference
    return reference + difference - box_size * np.round(difference / box_size)


def find_halos(path, b: float = LINKING_LENGTH, min_members: int = MIN_MEMBERS) -> dict:
    """The halo catalogue of a comoving snapshot (module docstring).

    Returns
    -------
    dict
        Per-halo arrays (sorted by decreasing FoF mass): ``n_dm``, ``n_gas``, ``mass``,
        ``mass_gas``, ``gas_fraction``, ``center_of_mass`` (n, 3), ``velocity`` (n, 3),
        ``center`` (n, 3), ``m200c``, ``r200c``; and ``a``, ``redshift``, ``box_size``,
        ``linking_length`` (Mpc/h), ``particle_mass_dm`` (Msun/h), ``parameters``.
    """
    from galsph.io.comoving_snapshot import read_comoving_snapshot

    snap = read_comoving_snapshot(path)
    units, h, a = snap.units, snap.h, snap.a
    mpc_h = MPC_IN_CM / units.length_cgs / h
    msun_h = MSUN_IN_G / units.mass_cgs / h
    box = snap.box_size / mpc_h
    dm = snap.dark_matter
    if dm is None:
        raise ValueError(f"{path}: friends of friends links dark matter; the file has none")
    x_dm = np.mod(dm["Coordinates"] / mpc_h, box)
    m_dm = dm["Masses"] / msun_h
    spacing = box / len(x_dm) ** (1.0 / 3.0)
    linking = b * spacing
    labels = friends_of_friends(x_dm, box, linking)
    counts = np.bincount(labels)
    kept = np.flatnonzero(counts >= int(min_members))
    kept = kept[np.argsort(-np.bincount(labels, m_dm)[kept], kind="stable")]
    halo_of_group = np.full(len(counts), -1)
    halo_of_group[kept] = np.arange(len(kept))
    halo_dm = halo_of_group[labels]

    pieces = [(x_dm, m_dm, dm["Velocities"], dm.get("Potential"), halo_dm, False)]
    gas = snap.gas
    if gas is not None:
        x_gas = np.mod(gas["Coordinates"] / mpc_h, box)
        distance, nearest = cKDTree(x_dm, boxsize=box).query(x_gas, k=1,
                                                              distance_upper_bound=linking)
        halo_gas = np.full(len(x_gas), -1)
        found = np.isfinite(distance)
        halo_gas[found] = halo_dm[nearest[found]]
        pieces.append((x_gas, gas["Masses"] / msun_h, gas["Velocities"], gas.get("Potential"),
                       halo_gas, True))

    n_halo = len(kept)
    catalogue = {name: np.zeros(n_halo) for name in ("n_dm", "n_gas", "mass", "mass_gas")}
    center_of_mass = np.zeros((n_halo, 3))
    momentum = np.zeros((n_halo, 3))
    reference = np.zeros((n_halo, 3))
    first = np.unique(halo_dm, return_index=True)
    for halo, index in zip(*first):
        if halo >= 0:
            reference[halo] = x_dm[index]
    center = np.zeros((n_halo, 3))
    lowest = np.full(n_halo, np.inf)
    all_x, all_m = [], []
    for x, m, v, potential, halo, is_gas in pieces:
        all_x.append(x)
        all_m.append(m)
        member = halo >= 0
        hm = halo[member]
        xm = _unwrapped(x[member], reference[hm], box)
        catalogue["n_gas" if is_gas else "n_dm"] += np.bincount(hm, minlength=n_halo)
        mass = np.bincount(hm, m[member], n_halo)
        catalogue["mass"] += mass
        if is_gas:
            catalogue["mass_gas"] += mass
        for c in range(3):
            center_of_mass[:, c] += np.bincount(hm, m[member] * xm[:, c], n_halo)
            momentum[:, c] += np.bincount(hm, m[member] * v[member, c], n_halo)
        if potential is not None:
            # the deepest member of each halo: sort by potential, the first of each halo wins
            order = np.argsort(potential[member], kind="stable")
            halos_sorted = hm[order]
            unique, first_index = np.unique(halos_sorted, return_index=True)
            best = order[first_index]
            deeper = potential[member][best] < lowest[unique]
            lowest[unique[deeper]] = potential[member][best][deeper]
            center[unique[deeper]] = x[member][best][deeper]
    with np.errstate(invalid="ignore", divide="ignore"):
        center_of_mass /= catalogue["mass"][:, None]
        velocity = momentum / catalogue["mass"][:, None] * (units.velocity_cgs / 1e5)
    center_of_mass = np.mod(center_of_mass, box)
    no_potential = ~np.isfinite(lowest)
    center[no_potential] = center_of_mass[no_potential]

    # spherical overdensity around each centre, all particles
    x_all, m_all = np.concatenate(all_x), np.concatenate(all_m)
    tree = cKDTree(x_all, boxsize=box)
    rho_threshold = OVERDENSITY * critical_density(snap) * a ** 3  # comoving Msun h^2 / Mpc^3
    m200, r200 = np.zeros(n_halo), np.zeros(n_halo)
    for halo in range(n_halo):
        radius = 2.0 * (3.0 * catalogue["mass"][halo] / (4.0 * np.pi * rho_threshold)) ** (1 / 3)
        while True:
            radius = min(radius, 0.5 * box)
            near = tree.query_ball_point(center[halo], radius)
            d = np.linalg.norm(_unwrapped(x_all[near], center[halo], box) - center[halo], axis=1)
            order = np.argsort(d)
            r, enclosed = d[order], np.cumsum(m_all[near][order])
            r_safe = np.maximum(r, 1e-12 * spacing)
            inside = enclosed / (4.0 / 3.0 * np.pi * r_safe ** 3) >= rho_threshold
            below = np.flatnonzero(~inside[1:]) + 1 if len(r) > 1 else np.array([], int)
            if len(below) or radius >= 0.5 * box:
                break
            radius *= 2.0
        if not len(below):
            continue
        # the first particle beyond which the enclosed density stays below the threshold
        last = below[0] - 1
        m200[halo] = enclosed[last]
        r200[halo] = (3.0 * enclosed[last] / (4.0 * np.pi * rho_threshold)) ** (1.0 / 3.0)
    return {**catalogue, "gas_fraction": catalogue["mass_gas"] / catalogue["mass"],
            "center_of_mass": center_of_mass, "velocity": velocity, "center": center,
            "m200c": m200, "r200c": r200, "a": a, "redshift": snap.redshift, "box_size": box,
            "linking_length": linking, "b": float(b), "min_members": int(min_members),
            "particle_mass_dm": float(np.mean(m_dm)),
            "parameters": snap.parameters}


def critical_density(snap) -> float:
    """rho_crit(z) = 3 H(z)^2 / (8 pi G), physical, in (Msun/h) / (Mpc/h)^3, from astropy's
    background of the snapshot's cosmology."""
    import astropy.units as u

    from galsph.cosmology import Cosmology

    c = snap.parameters["Cosmology"]
    background = Cosmology(c["h"], c["Omega_cdm"], c["Omega_b"], c["Omega_lambda"],
                           a_begin=min(snap.a, c["a_begin"]) * 0.999, a_end=max(snap.a, 1.0),
                           Omega_r=c.get("Omega_r") or 0.0, w_0=c.get("w_0") or -1.0,
                           table_size=16).background
    rho = background.critical_density(1.0 / snap.a - 1.0).to_value(u.Msun / u.Mpc ** 3)
    return float(rho) / snap.h ** 2


def write_halo_table(catalogue: dict, path) -> None:
    """The table of ``galsph halos``: one row per halo, a ``#`` header with the units."""
    columns = [np.arange(len(catalogue["mass"])), catalogue["n_dm"], catalogue["n_gas"],
               catalogue["mass"], catalogue["gas_fraction"], catalogue["m200c"],
               catalogue["r200c"], *catalogue["center"].T, *catalogue["center_of_mass"].T,
               *catalogue["velocity"].T]
    names = ("id n_dm n_gas mass_fof[Msun/h] gas_fraction m200c[Msun/h] r200c[Mpc/h] "
             "x y z x_com y_com z_com [Mpc/h comoving] vx vy vz [km/s peculiar]")
    header = (f"galsph halos: a = {catalogue['a']:.6g}, z = {catalogue['redshift']:.6g}, box "
              f"{catalogue['box_size']:.6g} Mpc/h; friends of friends b = {catalogue['b']:.3g} "
              f"of the mean DM spacing (linking length {catalogue['linking_length']:.5g} "
              f"Mpc/h), >= {catalogue['min_members']} DM particles; M200c about the potential "
              f"minimum\n{names}")
    np.savetxt(path, np.column_stack(columns), header=header,
               fmt=["%d", "%d", "%d"] + ["%.6e"] * 13)


__all__ = ["critical_density", "find_halos", "friends_of_friends", "write_halo_table"]
