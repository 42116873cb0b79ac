"""Cosmological box: Gaussian initial conditions from a linear power spectrum, by first- or
second-order Lagrangian perturbation theory (what MUSIC, monofonIC and N-GenIC make).

The scene of DESIGN §4 "cosmological box": ``galsph ic cosmo`` writes a GADGET-format IC of dark
matter (and, with ``--gas``, gas) in a periodic comoving box, with the recommended run in
``/Parameters``, so that ``galsph run`` takes it to z = 0.

Cosmology
---------
``--cosmology`` names one of astropy's realisations (``Planck18`` default, ``Planck15``,
``Planck13``, ``WMAP9`` ... ``WMAP1``; or ``EdS``, :data:`REALISATIONS`); the run gets h,
Omega_b and Omega_cdm = Om0 - Ob0 of it, flat (Omega_lambda = 1 - Omega_m) and without
radiation or neutrinos (``Omega_r`` = 0, SWIFT's default; at z = 49 radiation would change H
by ~1.5 %; IC and run both leave it out, so they agree). sigma_8, n_s and T_CMB come from the
realisation's ``meta`` unless given (``--sigma8``, ``--n-s``). The background D(a), f(a) are
galsph's (:class:`galsph.cosmology.Cosmology`), the run's own: one source for IC and run.

Linear power
------------
P(k) today (k in h/Mpc, P in (Mpc/h)^3) from :class:`galsph.references.linear_power.LinearPower`:
colossus's Eisenstein & Hu (1998) transfer function with baryon wiggles, normalised to sigma_8;
or ``--power FILE``, a CAMB-style table (its own amplitude, or rescaled to ``--sigma8``).

The Gaussian field
------------------
On the n^3 mesh of the particle lattice (spacing d = L / n), as N-GenIC and MUSIC do: white
noise w_x ~ N(0, 1) in real space (``numpy.random.default_rng(seed)``), its FFT (Hermitian by
construction), scaled to delta_k = w_k / n^(3/2) sqrt(P(k) / V) (continuum convention delta(x) =
sum_k delta_k e^{ikx}, <|delta_k|^2> = P / V), every mode outside the Nyquist sphere |k| < pi n /
L and the k = 0 mode set to zero (so every Nyquist plane is empty and the displacements are
real). ``delta`` is the linear density today (D = 1).

LPT (Scoccimarro 1998; Bouchet et al. 1995)
-------------------------------------------
x = q - D1 grad phi1 + D2 grad phi2, with laplacian(phi1) = delta and laplacian(phi2) =
sum_{i>j} (phi1_ii phi1_jj - phi1_ij^2), D1 = D(a_start) and D2 = -3/7 D1^2 Omega_m(a)^(-1/143);
peculiar velocity v = a H (-f1 D1 grad phi1 + f2 D2 grad phi2), f1 = f(a) of the growth
equation, f2 = 2 Omega_m(a)^(6/11). All derivatives are spectral on the mesh; the second-order
source is formed in real space on the mesh (its products alias above k_Ny/2, as in 2LPTic and
MUSIC). ``--lpt 1`` keeps only the first-order terms (Zel'dovich 1970).

Particles
---------
Dark matter on the lattice q = (i + 1/2) d (IDs 1..n^3, the order of
:func:`galsph.scenes.boxes.lattice`). With ``--gas``, the gas sits on the interleaved lattice q =
i d (IDs n^3 + 1 .. 2 n^3), displaced by the same field evaluated there (exactly, by a phase
shift of its Fourier modes): two particles never share a position, each species samples the
same field, and the masses are Omega_cdm / Omega_m and Omega_b / Omega_m of the mean mass per
lattice cell (DM only: all of it). ``--glass FILE``: the Lagrangian points are a periodic glass
(an HDF5 file with ``/Header/BoxSize`` and ``PartType1`` or ``PartType0`` ``Coordinates``;
tiled t^3 times when its count m^3 divides n^3 as (n/m)^3), displaced by the fields made on a
mesh twice as fine (the same modes, :func:`upsampled`; 2LPT's source then aliases less) and
interpolated there with cubic splines (``scipy.ndimage.map_coordinates``, periodic); the gas
uses the glass shifted by (d/2, d/2, d/2).

Gas temperature: T = T_CMB (1 + z) above z = 150 (Compton-coupled), adiabatic below, T =
T_CMB 151 ((1 + z) / 151)^2 (45 K at z = 49), unless ``--temperature``; neutral primordial gas
(mu = 4 / (1 + 3 X), X = 0.76), physical ``InternalEnergy``.

File and run
------------
GADGET convention (:mod:`galsph.scenes.boxes`) in GADGET's default units (kpc, 1e10 Msun,
km/s; :data:`UNITS`): lengths in kpc/h, masses in 1e10 Msun/h, velocities sqrt(a) dx/dt,
header cosmology, cleanup flags in ``/Parameters``. The recommended run: to a_end = 1;
``Gravity: mesh_side_length 2 n``, relative opening, softening 1/30 of the mean spacing
comoving with a largest physical value of that times 1 / (1 + 2.8) (EAGLE's ratio of its
comoving and largest physical softenings: physical below z = 2.8);
``TimeIntegration: dt_max`` 0.01 of ln a (SWIFT's cosmological examples); snapshots from a_begin
to a_end in equal ratios of a near :data:`SNAPSHOT_RATIO`; statistics every 1 %; the
``LinearPower`` section (sigma8, n_s, transfer, T_CMB) for the analysis. The largest
displacement in units of d is printed, with a warning above 0.3 (start later or earlier).
"""

from __future__ import annotations

import warnings

import h5py
import numpy as np
import scipy.fft
from scipy.ndimage import map_coordinates

from galsph.particles import DARK_MATTER, GAS
from galsph.scenes import SceneIC, options_from_args
from galsph.scenes.boxes import (GAMMA, box_ic, box_parameter_layer, lattice,
                                 mean_comoving_density)
from galsph.units import (MPC_IN_CM, UnitSystem, mean_molecular_weight,
                          specific_energy_of_temperature)

UNITS = UnitSystem()
"""kpc, 1e10 Msun, km/s: GADGET's default, which yt and pynbody assume for a cosmological
GADGET snapshot (kpc/h and 1e10 Msun/h in the file), so both open the box with no arguments."""

NAME = "cosmo"
DESCRIPTION = ("cosmological box: 2LPT (or Zel'dovich) Gaussian ICs of dark matter (and gas) "
               "from an Eisenstein & Hu or CAMB linear power spectrum, Planck18 by default")
PHYSICS = {"gravity": "periodic", "hydro": "density_entropy", "cosmology": "comoving"}
DARK_MATTER_PHYSICS = {**PHYSICS, "hydro": "off"}

REALISATIONS = ("Planck18", "Planck15", "Planck13", "WMAP9", "WMAP7", "WMAP5", "WMAP3",
                "WMAP1", "EdS")
"""astropy's realisations, and ``EdS``: Einstein-de Sitter (Omega_m = 1, no dark energy)
with Planck18's h, Omega_b / Omega_m, sigma_8, n_s and T_CMB (for growth checks: D = a)."""
DEFAULT_N_SIDE = 32
DEFAULT_BOX = 50.0
"""Mpc/h."""
DEFAULT_Z_START = 49.0
SOFTENING_PER_SPACING = 1.0 / 30.0
PHYSICAL_SOFTENING_REDSHIFT = 2.8
"""Below this redshift the softening is fixed in physical units (EAGLE's ratio)."""
DT_MAX = 0.01
SNAPSHOT_RATIO = 1.13
"""About this ratio of a between snapshots (exactly the ratio that lands on a_end): 33 from z =
49 to 0, a movie of structure forming."""
STATISTICS_RATIO = 1.01
DECOUPLING_REDSHIFT = 150.0
HYDROGEN_FRACTION = 0.76
NEUTRAL_MU = 4.0 / (1.0 + 3.0 * HYDROGEN_FRACTION)
DISPLACEMENT_WARNING = 0.3
"""Largest displacement, in lattice spacings, above which the IC warns."""
NEIGHBOURS = 48
GLASS_MESH_FACTOR = 2
"""With a glass, the displacement fields are made on a mesh this many times finer (the same
modes) before they are interpolated to the particles."""


def realisation(name: str) -> dict:
    """h, Omega_cdm, Omega_b, Omega_lambda (flat), sigma8, n_s, T_CMB of an astropy
    realisation."""
    from astropy.cosmology import realizations

    if name not in REALISATIONS:
        raise ValueError(f"{NAME}: --cosmology must be one of {', '.join(REALISATIONS)}, got "
                         f"{name!r}")
    model = getattr(realizations, "Planck18" if name == "EdS" else name)
    Omega_m, Omega_b = float(model.Om0), float(model.Ob0)
    if name == "EdS":
        Omega_m, Omega_b = 1.0, Omega_b / Omega_m
    return {"h": float(model.h), "Omega_cdm": Omega_m - Omega_b, "Omega_b": Omega_b,
            "Omega_lambda": 1.0 - Omega_m, "sigma8": float(model.meta["sigma8"]),
            "n_s": float(model.meta["n"]), "T_CMB": float(model.Tcmb0.value)}


def wave_numbers(n: int, box_size: float):
    """kx, ky, kz of the full n^3 FFT mesh (broadcastable), in 1 / units of ``box_size``."""
    k = 2.0 * np.pi * np.fft.fftfreq(n, d=box_size / n)
    return k[:, None, None], k[None, :, None], k[None, None, :]


def gaussian_field(n: int, box_size: float, power, seed: int) -> np.ndarray:
    """delta_k (n, n, n complex) of a Gaussian field with spectrum ``power(k)`` today (module
    docstring): box in Mpc/h, ``power`` of k in h/Mpc in (Mpc/h)^3."""
    rng = np.random.default_rng(seed)
    noise_k = scipy.fft.fftn(rng.standard_normal((n, n, n)))
    kx, ky, kz = wave_numbers(n, box_size)
    k = np.sqrt(kx ** 2 + ky ** 2 + kz ** 2)
    k_nyquist = np.pi * n / box_size
    inside = (k > 0) & (k < k_nyquist * (1.0 - 1e-12))
    amplitude = np.zeros_like(k)
    amplitude[inside] = np.sqrt(power(k[inside]) / box_size ** 3)
    return noise_k * amplitude / n ** 1.5


def _inverse(field_k, phase):
    return scipy.fft.ifftn(field_k * phase).real * field_k.shape[0] ** 3


def lpt_fields(delta_k, box_size: float, shift: float, second_order: bool):
    """The displacement fields of ``delta_k`` on the mesh points (j + shift) d: psi1 = -grad
    phi1 and psi2 = grad phi2 (module docstring), each (n, n, n, 3) real, for D = 1
    (psi2 None unless ``second_order``)."""
    n = delta_k.shape[0]
    kx, ky, kz = wave_numbers(n, box_size)
    k2 = kx ** 2 + ky ** 2 + kz ** 2
    k2[0, 0, 0] = 1.0
    phase = np.exp(1j * (kx + ky + kz) * shift * box_size / n) if shift else 1.0
    phi1_k = -delta_k / k2
    ks = (kx, ky, kz)
    # real-space field = sum_k f_k e^{ikx}: numpy's ifftn has 1/n^3, hence the n^3 in _inverse
    psi1 = np.stack([_inverse(-1j * k * phi1_k, phase) for k in ks], axis=-1)
    if not second_order:
        return psi1, None
    second = {}
    for i in range(3):
        for j in range(i, 3):
            second[i, j] = _inverse(-ks[i] * ks[j] * phi1_k, phase)
    source = (second[0, 0] * second[1, 1] + second[0, 0] * second[2, 2]
              + second[1, 1] * second[2, 2] - second[0, 1] ** 2 - second[0, 2] ** 2
              - second[1, 2] ** 2)
    source_k = scipy.fft.fftn(source) / n ** 3
    source_k[0, 0, 0] = 0.0
    phi2_k = -source_k / k2
    psi2 = np.stack([_inverse(1j * k * phi2_k, 1.0) for k in ks], axis=-1)
    return psi1, psi2


def second_order_growth(cosmology, a: float):
    """D2 / D1^2 = -3/7 Omega_m(a)^(-1/143) and f2 = 2 Omega_m(a)^(6/11) (Bouchet et al.
    1995)."""
    Omega_m_a = float(cosmology.background.Om(1.0 / a - 1.0))
    return -3.0 / 7.0 * Omega_m_a ** (-1.0 / 143.0), 2.0 * Omega_m_a ** (6.0 / 11.0)


def read_glass(path, n: int, box_size: float) -> np.ndarray:
    """Lagrangian points from a periodic glass file, tiled to n^3 points in ``box_size``."""
    with h5py.File(path, "r") as handle:
        group = next((handle[name] for name in ("PartType1", "PartType0") if name in handle),
                     None)
        if group is None or "Coordinates" not in group:
            raise ValueError(f"{path}: a glass needs PartType1/Coordinates (or PartType0)")
        points = np.asarray(group["Coordinates"], dtype=np.float64)
        glass_box = np.atleast_1d(handle["Header"].attrs["BoxSize"]).astype(np.float64)[0]
    count = len(points)
    side = int(round(count ** (1.0 / 3.0)))
    if side ** 3 != count or n % side:
        raise ValueError(f"{path}: the glass has {count} particles; it must be m^3 with m "
                         f"dividing --n-side {n}")
    tiles = n // side
    offsets = np.stack(np.meshgrid(*[np.arange(tiles)] * 3, indexing="ij"),
                       axis=-1).reshape(-1, 1, 3)
    unit = np.mod(points / glass_box, 1.0)
    return ((unit[None, :, :] + offsets) * (box_size / tiles)).reshape(-1, 3)


def upsampled(delta_k, factor: int = 2) -> np.ndarray:
    """The same band-limited field on a mesh ``factor`` times finer (its modes copied, the new
    ones zero): exact, so that interpolating it at off-mesh points errs far less."""
    n = delta_k.shape[0]
    m = np.fft.fftfreq(n, d=1.0 / n).astype(int) % (factor * n)
    fine = np.zeros((factor * n,) * 3, dtype=complex)
    fine[np.ix_(m, m, m)] = delta_k
    return fine


def _at_points(field, points, box_size):
    """A periodic mesh field (n, n, n, 3), mesh points j d, at ``points``, cubic splines."""
    n = field.shape[0]
    coords = (points * (n / box_size)).T
    return np.column_stack([map_coordinates(field[..., c], coords, order=3, mode="grid-wrap")
                            for c in range(3)])


def gas_temperature(redshift: float, T_CMB: float) -> float:
    """T_CMB (1 + z) above the decoupling redshift, adiabatic (1 + z)^2 below."""
    one_plus_z = 1.0 + redshift
    decoupled = 1.0 + DECOUPLING_REDSHIFT
    if one_plus_z >= decoupled:
        return T_CMB * one_plus_z
    return T_CMB * decoupled * (one_plus_z / decoupled) ** 2


def add_arguments(parser) -> None:
    """Add the scene's options to an argparse parser."""
    parser.add_argument("-n", "--n-side", type=int, default=DEFAULT_N_SIDE,
                        help=f"particles per side per species (default {DEFAULT_N_SIDE})")
    parser.add_argument("--box-size", type=float, default=DEFAULT_BOX,
                        help=f"comoving box side in Mpc/h (default {DEFAULT_BOX:g})")
    parser.add_argument("--z-start", type=float, default=DEFAULT_Z_START,
                        help=f"starting redshift (default {DEFAULT_Z_START:g})")
    parser.add_argument("--gas", action="store_true", help="gas and dark matter (default: "
                                                           "dark matter only)")
    parser.add_argument("--lpt", type=int, choices=(1, 2), default=2,
                        help="order of Lagrangian perturbation theory (default 2)")
    parser.add_argument("--seed", type=int, default=1, help="random seed (default 1)")
    parser.add_argument("--cosmology", default="Planck18", choices=REALISATIONS,
                        help="astropy realisation (default Planck18)")
    parser.add_argument("--sigma8", type=float, default=None,
                        help="sigma_8 today (default: the realisation's; with --power: the "
                             "table's own amplitude)")
    parser.add_argument("--n-s", type=float, default=None,
                        help="spectral index (default: the realisation's)")
    parser.add_argument("--power", default=None, metavar="FILE",
                        help="linear P(k) at z = 0 as CAMB writes it (k [h/Mpc], P "
                             "[(Mpc/h)^3]); default Eisenstein & Hu 1998 (colossus)")
    parser.add_argument("--glass", default=None, metavar="FILE",
                        help="periodic glass as the unperturbed positions (default lattice)")
    parser.add_argument("--temperature", type=float, default=None,
                        help="initial gas temperature in K (default: from the CMB coupling)")
    parser.add_argument("--a-end", type=float, default=1.0,
                        help="last scale factor of the recommended run (default 1)")


def recommended_parameters(cosmology, n_side: int, spacing: float, gas: bool,
                           linear: dict) -> dict:
    """The parameter layer of the box (module docstring); ``spacing`` h-free."""
    softening = SOFTENING_PER_SPACING * spacing
    physical = softening / (1.0 + PHYSICAL_SOFTENING_REDSHIFT)
    # from a_begin to a_end in equal ratios of about SNAPSHOT_RATIO
    count = int(np.ceil(np.log(cosmology.a_end / cosmology.a_begin) / np.log(SNAPSHOT_RATIO)))
    ratio = (cosmology.a_end / cosmology.a_begin) ** (1.0 / max(count, 1))
    sections = {"LinearPower": dict(linear)}
    if gas:
        sections["SPH"] = {"gamma": GAMMA}
    layer = box_parameter_layer(cosmology, "gadget", 2 * n_side, softening,
                                softening if gas else None, PHYSICS if gas
                                else DARK_MATTER_PHYSICS, DT_MAX, cosmology.a_begin, ratio,
                                STATISTICS_RATIO, **sections)
    for kind in ("DM", "baryon") if gas else ("DM",):
        layer["Gravity"][f"max_physical_{kind}_softening"] = physical
    return layer


def make_ic(*, n_side: int = DEFAULT_N_SIDE, box_size: float = DEFAULT_BOX,
            z_start: float = DEFAULT_Z_START, gas: bool = False, lpt: int = 2, seed: int = 1,
            cosmology: str = "Planck18", sigma8: float | None = None, n_s: float | None = None,
            power: str | None = None, glass: str | None = None,
            temperature: float | None = None, a_end: float = 1.0) -> SceneIC:
    """The box at z_start (module docstring); options as ``galsph ic cosmo``."""
    from galsph.cosmology import Cosmology
    from galsph.references.linear_power import LinearPower

    n_side = int(n_side)
    if n_side < 4:
        raise ValueError(f"{NAME}: --n-side must be at least 4, got {n_side}")
    for option, value in (("--box-size", box_size), ("--z-start", z_start)):
        if not float(value) > 0:
            raise ValueError(f"{NAME}: {option} must be positive, got {value!r}")
    if int(lpt) not in (1, 2):
        raise ValueError(f"{NAME}: --lpt must be 1 or 2, got {lpt!r}")
    model = realisation(cosmology)
    a_begin = 1.0 / (1.0 + float(z_start))
    background = Cosmology(model["h"], model["Omega_cdm"], model["Omega_b"],
                           model["Omega_lambda"], a_begin, a_end, units=UNITS)
    linear = {"sigma8": model["sigma8"] if sigma8 is None and power is None else sigma8,
              "n_s": model["n_s"] if n_s is None else float(n_s),
              "transfer": "eisenstein98" if power is None else str(power),
              "T_CMB": model["T_CMB"]}
    theory = LinearPower(model["h"], model["Omega_cdm"], model["Omega_b"],
                         model["Omega_lambda"], **linear)
    box_h, h = float(box_size), model["h"]
    delta_k = gaussian_field(n_side, box_h, theory.power, int(seed))

    d1 = float(background.growth_factor(a_begin))
    f1 = float(background.growth_rate(a_begin))
    d2_ratio, f2 = second_order_growth(background, a_begin)
    d2 = d2_ratio * d1 ** 2
    hubble = float(background.hubble(a_begin))  # internal units (1 / time unit)
    h_mpc = MPC_IN_CM / UNITS.length_cgs / h  # internal length of 1 Mpc/h
    spacing_h = box_h / n_side
    species = [(DARK_MATTER, 0.5)] + ([(GAS, 0.0)] if gas else [])
    glass_points = None if glass is None else read_glass(glass, n_side, box_h)

    positions, velocities, types, ids, masses = [], [], [], [], []
    mean_mass = mean_comoving_density(background) * (box_h * h_mpc) ** 3 / n_side ** 3
    largest = 0.0
    for index, (part_type, shift) in enumerate(species):
        if glass is None:
            psi1, psi2 = lpt_fields(delta_k, box_h, shift, lpt == 2)
        else:
            psi1, psi2 = lpt_fields(upsampled(delta_k, GLASS_MESH_FACTOR), box_h, 0.0, lpt == 2)
        if glass_points is None:
            q = lattice(n_side, box_h)[0] + (shift - 0.5) * spacing_h
            psi1 = psi1.reshape(-1, 3)
            psi2 = None if psi2 is None else psi2.reshape(-1, 3)
        else:
            q = np.mod(glass_points + (0.5 - shift) * spacing_h, box_h)
            psi1 = _at_points(psi1, q, box_h)
            psi2 = None if psi2 is None else _at_points(psi2, q, box_h)
        displacement = d1 * psi1 + (0.0 if psi2 is None else d2 * psi2)
        rate = d1 * f1 * psi1 + (0.0 if psi2 is None else d2 * f2 * psi2)
        largest = max(largest, float(np.max(np.linalg.norm(displacement, axis=1))))
        positions.append(np.mod(q + displacement, box_h) * h_mpc)
        velocities.append(a_begin * hubble * rate * h_mpc)
        count = len(q)
        types.append(np.full(count, part_type, np.int8))
        ids.append(np.arange(1, count + 1, dtype=np.uint64) + index * count)
        fraction = (1.0 if not gas else
                    (model["Omega_cdm"] if part_type == DARK_MATTER else model["Omega_b"])
                    / background.Omega_m)
        masses.append(np.full(count, mean_mass * fraction))
    largest /= spacing_h
    print(f"galsph ic {NAME}: largest displacement {largest:.3f} of the mean spacing "
          f"(2LPT: {lpt == 2}), D(a_start) = {d1:.6g}")
    if largest > DISPLACEMENT_WARNING:
        warnings.warn(f"the largest displacement is {largest:.2f} of the mean spacing (> "
                      f"{DISPLACEMENT_WARNING}): start earlier (larger --z-start) for this "
                      f"resolution, or later only if the box is larger")

    spacing = spacing_h * h_mpc
    parameters = recommended_parameters(background, n_side, spacing, gas, linear)
    types = np.concatenate(types)
    n_gas = int(np.count_nonzero(types == GAS))
    gas_fields = {}
    if gas:
        T = gas_temperature(float(z_start), model["T_CMB"]) if temperature is None \
            else float(temperature)
        if not T > 0:
            raise ValueError(f"{NAME}: --temperature must be positive, got {temperature!r}")
        mu = mean_molecular_weight(T, HYDROGEN_FRACTION, 1e4)
        u = specific_energy_of_temperature(T, GAMMA, mu) / UNITS.velocity_cgs ** 2
        support = (3.0 * NEIGHBOURS / (4.0 * np.pi)) ** (1.0 / 3.0) * spacing
        gas_fields = {"internal_energy": np.full(n_gas, float(u)),
                      "smoothing_length": np.full(n_gas, support)}
    return box_ic(background, "gadget", box_h * h_mpc, np.concatenate(positions),
                  np.concatenate(velocities), np.concatenate(masses), types,
                  parameters["Gravity"]["comoving_DM_softening"], parameters,
                  PHYSICS if gas else DARK_MATTER_PHYSICS, ids=np.concatenate(ids),
                  **gas_fields)


def make_ic_from_args(args) -> SceneIC:
    """:func:`make_ic` with the options parsed by :func:`add_arguments`."""
    return make_ic(**options_from_args(make_ic, args))


# --- comparison with a reference run of the same IC ---

HALOS_COMPARED = 10
"""The most massive halos (by M_200c) whose masses :func:`compare` matches by rank."""


def _last_snapshot(outdir):
    from pathlib import Path

    paths = sorted(Path(outdir).glob("snapshot_*.hdf5"))
    if not paths:
        raise ValueError(f"{outdir}: no snapshot_*.hdf5 files")
    return paths[-1]


def compare(outdir, reference) -> dict:
    """Errors of a box run against a ``reference`` run of the same IC (its output directory),
    both at their last snapshot (the ``galsph accuracy box`` measures).

    - ``power_error``: rms over the shells below the particles' Nyquist wave number of
      ln(P / P_ref) of all matter (:func:`galsph.analysis.power.snapshot_power`);
    - ``halo_mass_error``: mean |ln(M_200c / M_200c,ref)| of the :data:`HALOS_COMPARED` most
      massive halos matched by rank (the error of the cumulative mass function along M at fixed
      abundance: the same IC forms the same halos); NaN when either run has none.

    Also ``a`` and ``a_reference`` (they must agree), ``halos`` and ``halos_reference`` (counts
    above 20 particles).
    """
    from galsph.analysis.halos import find_halos
    from galsph.analysis.power import snapshot_power

    run, ref = _last_snapshot(outdir), _last_snapshot(reference)
    spectrum, spectrum_ref = snapshot_power(run), snapshot_power(ref)
    if abs(spectrum["a"] / spectrum_ref["a"] - 1.0) > 1e-6:
        raise ValueError(f"{run} is at a = {spectrum['a']}, the reference {ref} at "
                         f"{spectrum_ref['a']}")
    matter, matter_ref = spectrum["matter"], spectrum_ref["matter"]
    n_side = (spectrum["box_size"] ** 3 / spectrum["dark_matter"]["shot_noise"]) ** (1 / 3)
    below = matter["k"] < np.pi * round(n_side) / spectrum["box_size"]
    power_error = float(np.sqrt(np.mean(np.log(matter["power"][below]
                                                / matter_ref["power"][below]) ** 2)))
    masses = [np.sort(find_halos(path)["m200c"])[::-1] for path in (run, ref)]
    masses = [m[m > 0] for m in masses]
    count = min(HALOS_COMPARED, len(masses[0]), len(masses[1]))
    halo_error = float(np.mean(np.abs(np.log(masses[0][:count] / masses[1][:count])))) \
        if count else float("nan")
    return {"power_error": power_error, "halo_mass_error": halo_error, "a": spectrum["a"],
            "a_reference": spectrum_ref["a"], "halos": len(masses[0]),
            "halos_reference": len(masses[1])}


__all__ = ["DESCRIPTION", "NAME", "PHYSICS", "add_arguments", "compare", "gas_temperature",
           "gaussian_field", "lpt_fields", "make_ic", "make_ic_from_args", "read_glass",
           "realisation", "recommended_parameters", "second_order_growth", "wave_numbers"]
