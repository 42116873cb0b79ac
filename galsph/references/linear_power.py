"""Linear theory of a cosmological box: the matter power spectrum P(k) today and halo mass
functions, from ``colossus`` (Diemer 2018) with the box's own cosmology.

Purpose
-------
The cosmological IC generator (:mod:`galsph.scenes.cosmo`) draws its Gaussian field from
:meth:`LinearPower.power`, and the analysis (``galsph plot power``, ``galsph plot
massfunction``) draws the same linear P(k) D(a)^2 and the Tinker et al. (2008) and Press &
Schechter (1974) mass functions beside the measured ones. All three read one object, built from
the ``Cosmology`` and ``LinearPower`` sections that the IC writes into ``/Parameters`` and the
run copies into every snapshot, so a snapshot alone says which linear theory it started from.

What is colossus's and what is ours
-----------------------------------
- The transfer function (Eisenstein & Hu 1998, with baryon wiggles; colossus's
  ``eisenstein98``), the sigma_8 normalisation and the mass functions are colossus's. Colossus is
  told the box's flat model without relativistic species (``relspecies=False``: galsph's
  background has Omega_r = 0 unless ``Cosmology:Omega_r`` says otherwise), so its growth factor,
  used inside its mass functions, is the one galsph integrates to 1e-4.
- A tabulated P(k) (``LinearPower: transfer`` a file path) is read as CAMB writes
  ``*_matterpower.dat``: two columns, k in h/Mpc and P in (Mpc/h)^3, ``#`` comments; it is
  interpolated in log-log (cubic), and taken as the linear spectrum at z = 0. Its own amplitude
  is kept unless ``LinearPower: sigma8`` is given, which rescales it (colossus normalises it).
- Linear growth to another epoch is galsph's :meth:`galsph.cosmology.Cosmology.growth_factor`,
  the run's own D(a) (one source for ICs, runs and plots).

Units: k in h/Mpc, P in (Mpc/h)^3, masses in Msun/h, number densities in (h/Mpc)^3 (comoving),
as in colossus, CAMB, MUSIC and monofonIC.

References
----------
Diemer (2018), ApJS 239, 35 (colossus); Eisenstein & Hu (1998), ApJ 496, 605; Tinker et al.
(2008), ApJ 688, 709; Press & Schechter (1974), ApJ 187, 425.

Parameters read: ``Cosmology: h, Omega_cdm, Omega_b, Omega_lambda`` and ``LinearPower:
sigma8, n_s, transfer, T_CMB`` (see :mod:`galsph.config`).
"""

from __future__ import annotations

import itertools
import tempfile
from pathlib import Path

import numpy as np

TRANSFER_MODELS = ("eisenstein98",)
"""Transfer functions by name (colossus's); any other value of ``transfer`` is a file path."""
MASS_FUNCTIONS = ("tinker08", "press74")
_names = itertools.count()


def read_power_table(path):
    """k (h/Mpc) and P (Mpc/h)^3 of a CAMB-style two-column table; errors name the file."""
    path = Path(path)
    try:
        table = np.loadtxt(path, comments="#", ndmin=2)
    except (OSError, ValueError) as error:
        raise ValueError(f"{path}: not a readable P(k) table (two columns, k in h/Mpc and P in "
                         f"(Mpc/h)^3): {error}") from None
    if table.shape[1] < 2 or len(table) < 4:
        raise ValueError(f"{path}: a P(k) table needs two columns and at least 4 rows, got "
                         f"shape {table.shape}")
    k, power = table[:, 0], table[:, 1]
    bad = np.flatnonzero(~((k > 0) & (power > 0) & np.isfinite(k) & np.isfinite(power)))
    if len(bad):
        raise ValueError(f"{path}: row {bad[0] + 1} has k = {k[bad[0]]!r}, P = "
                         f"{power[bad[0]]!r}; both must be positive")
    if np.any(np.diff(k) <= 0):
        raise ValueError(f"{path}: k must increase down the table")
    return k, power


class LinearPower:
    """Linear P(k) at z = 0 and mass functions of one flat or curved LCDM model.

    Parameters
    ----------
    h, Omega_cdm, Omega_b, Omega_lambda : float
        The box's cosmology (its ``Cosmology`` section).
    sigma8 : float or None
        rms of the linear density in spheres of 8 Mpc/h today; None only with a table (its
        own amplitude is kept).
    n_s : float
        Primordial spectral index (used with ``eisenstein98``).
    transfer : str
        ``eisenstein98`` or the path of a CAMB-style table (module docstring).
    T_CMB : float
        CMB temperature today in K (enters the Eisenstein & Hu fit).
    """

    def __init__(self, h, Omega_cdm, Omega_b, Omega_lambda, sigma8=None, n_s=0.9665,
                 transfer="eisenstein98", T_CMB=2.7255):
        from colossus.cosmology import cosmology as colossus_cosmology

        self.h, self.Omega_cdm, self.Omega_b = float(h), float(Omega_cdm), float(Omega_b)
        self.Omega_lambda, self.n_s, self.T_CMB = float(Omega_lambda), float(n_s), float(T_CMB)
        self.transfer = str(transfer)
        Omega_m = self.Omega_cdm + self.Omega_b
        flat = abs(1.0 - Omega_m - self.Omega_lambda) < 1e-12
        table = None
        if self.transfer not in TRANSFER_MODELS:
            table = read_power_table(self.transfer)
        elif sigma8 is None:
            raise ValueError("LinearPower: sigma8 is needed with the eisenstein98 transfer "
                             "function")
        params = {"flat": flat, "H0": 100.0 * self.h, "Om0": Omega_m, "Ob0": self.Omega_b,
                  "sigma8": 1.0 if sigma8 is None else float(sigma8), "ns": self.n_s,
                  "relspecies": False, "Tcmb0": self.T_CMB}
        if not flat:
            params["Ode0"] = self.Omega_lambda

        def build(persistence=""):
            # a unique name: colossus keeps its tables in memory under the cosmology's name
            return colossus_cosmology.setCosmology(f"galsph-{next(_names)}", params=params,
                                                   persistence=persistence)

        self.colossus = build()
        self.ps_args = {"model": "eisenstein98"}
        self.k_range = (1e-5, 1e4)
        if table is not None:
            self.k_range = (float(table[0][0]), float(table[0][-1]))
            # colossus reads tables as log10 k, log10 P; a private copy in that form
            self._table_file = tempfile.NamedTemporaryFile("w", suffix=".txt", delete=False)
            np.savetxt(self._table_file, np.log10(np.column_stack(table)))
            self._table_file.close()
            params_persistence = "r"

            def table_args():
                return {"model": f"table-{next(_names)}", "path": self._table_file.name}

            self.colossus = build(params_persistence)
            self.ps_args = table_args()
            if sigma8 is None:
                # keep the table's amplitude: colossus scales any spectrum by norm = sigma8^2 /
                # sigma8_table^2, so the table's own sigma8 is 1 / sqrt(norm) at sigma8 = 1
                args = dict(self.ps_args)
                norm = self.colossus.matterPowerSpectrumNorm(args.pop("model"), **args)
                params["sigma8"] = 1.0 / float(np.sqrt(norm))
                self.colossus = build(params_persistence)
                self.ps_args = table_args()
        self.sigma8 = float(self.colossus.sigma8)

    @classmethod
    def from_parameters(cls, parameters: dict) -> "LinearPower":
        """From a parameter tree (a snapshot's or IC's ``/Parameters``); an error names a
        missing key."""
        cosmo, linear = parameters.get("Cosmology", {}), parameters.get("LinearPower", {})
        needed = {"Cosmology": ("h", "Omega_cdm", "Omega_b", "Omega_lambda"),
                  "LinearPower": ("n_s", "transfer", "T_CMB")}
        for section, keys in needed.items():
            values = cosmo if section == "Cosmology" else linear
            missing = [key for key in keys if values.get(key) is None]
            if missing:
                raise ValueError(f"no linear theory: {section}:{', '.join(missing)} not in the "
                                 f"parameters (an IC from galsph ic cosmo states them)")
        return cls(cosmo["h"], cosmo["Omega_cdm"], cosmo["Omega_b"], cosmo["Omega_lambda"],
                   sigma8=linear.get("sigma8"), n_s=linear["n_s"],
                   transfer=linear["transfer"], T_CMB=linear["T_CMB"])

    def power(self, k):
        """Linear P(k) at z = 0, (Mpc/h)^3, of k in h/Mpc (0 at k = 0)."""
        k = np.asarray(k, dtype=np.float64)
        result = np.zeros_like(k)
        positive = k > 0
        inside = np.clip(k[positive], self.k_range[0], self.k_range[1])
        # colossus's matterPowerSpectrum multiplies by its D(z = 0)^2, 1 - 6e-5 (its fit of D);
        # the z = 0 spectrum is its normalised spectrum, so that factor is divided out
        d0 = float(self.colossus.growthFactor(0.0))
        result[positive] = self.colossus.matterPowerSpectrum(inside, 0.0, **self.ps_args) / d0**2
        return result

    def sigma(self, radius):
        """rms linear overdensity today in top-hat spheres of ``radius`` Mpc/h."""
        return self.colossus.sigma(radius, 0.0, ps_args=self.ps_args)

    def mass_function(self, mass, redshift, model="tinker08", mdef="200c"):
        """dn / dln M in (h/Mpc)^3 of halo masses ``mass`` (Msun/h) at ``redshift``.

        ``model``: ``tinker08`` (any spherical-overdensity ``mdef``, e.g. ``200c``, ``200m``)
        or ``press74`` (``mdef`` ignored: its collapse is to a fof-like mass).
        """
        from colossus.cosmology import cosmology as colossus_cosmology
        from colossus.lss import mass_function

        if model not in MASS_FUNCTIONS:
            raise ValueError(f"unknown mass function {model!r}; known: "
                             f"{', '.join(MASS_FUNCTIONS)}")
        colossus_cosmology.setCurrent(self.colossus)
        return mass_function.massFunction(np.asarray(mass, dtype=np.float64), float(redshift),
                                          q_in="M", q_out="dndlnM",
                                          mdef="fof" if model == "press74" else mdef,
                                          model=model, ps_args=self.ps_args)


__all__ = ["LinearPower", "MASS_FUNCTIONS", "TRANSFER_MODELS", "read_power_table"]
