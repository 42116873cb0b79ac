"""Power spectra of periodic boxes: P(k) of dark matter, gas and all matter from a snapshot.

Estimator
---------
Each species is deposited on an N^3 mesh with cloud-in-cell (:func:`galsph.gravity.mesh.
cic_density`), interlaced (a second deposit shifted by half a cell in each direction, its
transform multiplied by the phase of the shift and averaged with the first: the odd aliases
cancel; Sefusatti et al. 2016), turned into delta = rho / rho_bar - 1, transformed with
``scipy.fft`` (delta_k = FFT(delta) / N^3, the continuum convention <|delta_k|^2> = P / V) and
deconvolved by the CIC window W(k) = prod_i sinc^2(k_i Delta / 2):

    P(k) = V |delta_k|^2 / W(k)^2,

averaged in shells of width k_f = 2 pi / L centred on integer multiples of k_f, up to the
mesh's Nyquist wave number. Each shell reports its mean k, mean P, the number of modes (both
k and -k counted, so ``modes / 2`` independent ones: the relative cosmic-variance error of P is
sqrt(2 / modes)) and the shot noise V sum m^2 / (sum m)^2 (V / N for equal masses), which is
*not* subtracted: a plot marks it. The mesh defaults to twice the particles per side
(:data:`MESH_PER_PARTICLE`).

Units: k in h/Mpc and P in (Mpc/h)^3 (comoving), as the linear theory of
:mod:`galsph.references.linear_power`.
"""

from __future__ import annotations

import numpy as np
import scipy.fft

from galsph.gravity.mesh import cic_density
from galsph.units import MPC_IN_CM

MESH_PER_PARTICLE = 2


def _transform(positions, masses, box_size, n_mesh):
    """Interlaced, CIC-deconvolved rfftn of delta (continuum normalisation)."""
    cell = box_size / n_mesh
    mean = np.sum(masses) / box_size ** 3
    first = scipy.fft.rfftn(cic_density(positions, masses, box_size, n_mesh) / mean - 1.0)
    second = scipy.fft.rfftn(cic_density(np.asarray(positions) + 0.5 * cell, masses, box_size,
                                         n_mesh) / mean - 1.0)
    k = 2.0 * np.pi * np.fft.fftfreq(n_mesh, d=cell)
    kz = 2.0 * np.pi * np.fft.rfftfreq(n_mesh, d=cell)
    kx, ky, kz = k[:, None, None], k[None, :, None], kz[None, None, :]
    phase = np.exp(0.5j * cell * (kx + ky + kz))
    window = (np.sinc(kx * cell / (2 * np.pi)) * np.sinc(ky * cell / (2 * np.pi))
              * np.sinc(kz * cell / (2 * np.pi))) ** 2
    delta_k = 0.5 * (first + phase * second) / n_mesh ** 3 / window
    return delta_k, np.sqrt(kx ** 2 + ky ** 2 + kz ** 2)


def power_spectrum(positions, masses, box_size: float, n_mesh: int) -> dict:
    """Shell-averaged P(k) of the particles (module docstring), in the units of ``box_size``.

    Returns
    -------
    dict
        ``k``, ``power``, ``modes`` (per shell, shells with modes only), ``shot_noise``,
        ``k_fundamental``, ``k_nyquist``.
    """
    positions = np.asarray(positions, dtype=np.float64)
    masses = np.broadcast_to(np.asarray(masses, dtype=np.float64), (len(positions),))
    delta_k, k = _transform(positions, masses, box_size, n_mesh)
    k_f = 2.0 * np.pi / box_size
    # rfftn keeps kz >= 0: the planes 0 < kz < Nyquist stand for two modes each (k and -k)
    weight = np.full(k.shape, 2.0)
    weight[..., 0] = 1.0
    if n_mesh % 2 == 0:
        weight[..., -1] = 1.0
    shell = np.rint(k / k_f).astype(np.int64).ravel()
    n_shells = n_mesh // 2 + 1
    keep = (shell >= 1) & (shell < n_shells)
    w = weight.ravel()[keep]
    shell = shell[keep]
    modes = np.bincount(shell, w, n_shells)
    power = box_size ** 3 * np.abs(delta_k.ravel()[keep]) ** 2
    sum_power = np.bincount(shell, w * power, n_shells)
    sum_k = np.bincount(shell, w * k.ravel()[keep], n_shells)
    filled = modes > 0
    return {"k": sum_k[filled] / modes[filled], "power": sum_power[filled] / modes[filled],
            "modes": modes[filled], "shot_noise": box_size ** 3 * np.sum(masses ** 2)
            / np.sum(masses) ** 2, "k_fundamental": k_f, "k_nyquist": np.pi * n_mesh / box_size}


def snapshot_power(path, n_mesh: int | None = None) -> dict:
    """P(k) of a comoving snapshot's dark matter, gas and all matter, k in h/Mpc, P in
    (Mpc/h)^3: ``{"a", "redshift", "box_size" (Mpc/h), "n_mesh", "dark_matter", "gas",
    "matter"}``, each species a :func:`power_spectrum` dict or None."""
    from galsph.io.comoving_snapshot import read_comoving_snapshot

    snap = read_comoving_snapshot(path)
    mpc_h = MPC_IN_CM / snap.units.length_cgs / snap.h  # internal length of 1 Mpc/h
    box = snap.box_size / mpc_h
    species = {"dark_matter": snap.dark_matter, "gas": snap.gas}
    counts = [len(fields["Coordinates"]) for fields in species.values() if fields is not None]
    if n_mesh is None:
        side = int(round(max(counts) ** (1.0 / 3.0)))
        n_mesh = MESH_PER_PARTICLE * side
    result = {"a": snap.a, "redshift": snap.redshift, "box_size": box, "n_mesh": int(n_mesh),
              "parameters": snap.parameters}
    every = []
    for name, fields in species.items():
        if fields is None:
            result[name] = None
            continue
        x = fields["Coordinates"] / mpc_h
        every.append((x, fields["Masses"]))
        result[name] = power_spectrum(x, fields["Masses"], box, n_mesh)
    result["matter"] = power_spectrum(np.concatenate([x for x, _ in every]),
                                      np.concatenate([m for _, m in every]), box, n_mesh) \
        if len(every) > 1 else result["dark_matter"] or result["gas"]
    return result


def write_power_table(result: dict, path) -> None:
    """The table of ``galsph power``: one row per shell, columns k and P (and modes) of each
    species present, a ``#`` header with a, z, the box, mesh and shot noises."""
    names = [name for name in ("matter", "dark_matter", "gas") if result[name] is not None]
    k = result["matter"]["k"]
    columns, header = [k], ["k[h/Mpc]"]
    for name in names:
        spectrum = result[name]
        if len(spectrum["k"]) != len(k):
            raise ValueError("species spectra on different shells")
        columns.append(spectrum["power"])
        header.append(f"P_{name}[(Mpc/h)^3]")
    columns.append(result["matter"]["modes"])
    header.append("modes")
    noise = ", ".join(f"{name} {result[name]['shot_noise']:.6g}" for name in names)
    text = (f"galsph power: a = {result['a']:.6g}, z = {result['redshift']:.6g}, box "
            f"{result['box_size']:.6g} Mpc/h, CIC mesh {result['n_mesh']}^3 interlaced and "
            f"deconvolved, shot noise (Mpc/h)^3 (not subtracted): {noise}\n"
            + " ".join(header))
    np.savetxt(path, np.column_stack(columns), header=text)


__all__ = ["power_spectrum", "snapshot_power", "write_power_table"]
