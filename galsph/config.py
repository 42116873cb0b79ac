"""Run-time parameters: every key, its default, its unit and its meaning, in one place.

Parameter files are YAML with SWIFT-like sections (DESIGN §3.1). A run's parameters are resolved
from layers, later ones winning: these defaults, the IC file's ``/Parameters``, the ``-p`` YAML
file, then ``-P Section:key:value`` overrides. Unknown sections or keys are an error naming them.
The resolved tree is a plain ``{section: {key: value}}`` dict; it is written to
``OUTDIR/used_parameters.yml`` and into every snapshot's ``/Parameters`` as ``Section:key``
attributes (SWIFT's layout).

Lengths, times and masses are in internal units (:mod:`galsph.units`) unless stated.
"""

from __future__ import annotations

import copy

import yaml

from galsph.units import KPC_IN_CM, KM_S_IN_CM_S, MSUN_IN_G

# section -> key -> (default, unit, description). ``None`` default: "derived" (see description).
PARAMETERS = {
    "InternalUnitSystem": {
        "UnitLength_in_cgs": (KPC_IN_CM, "cm", "internal length unit (default 1 kpc)"),
        "UnitMass_in_cgs": (1e10 * MSUN_IN_G, "g", "internal mass unit (default 1e10 Msun)"),
        "UnitVelocity_in_cgs": (KM_S_IN_CM_S, "cm/s", "internal velocity unit (default 1 km/s)"),
    },
    "PhysicalConstants": {
        "G": (None, "internal", "gravitational constant; default: astropy's G in internal units"),
    },
    "TimeIntegration": {
        "time_begin": (0.0, "time", "start time of the run"),
        "time_end": (1.0, "time", "end time of the run"),
        "dt_min": (1e-12, "time", "smallest allowed step (comoving runs: of ln a); a smaller "
                                  "one stops the run"),
        "dt_max": (1e-2, "time", "largest allowed step (rounded down to a power-of-two bin; "
                                 "comoving runs: a step of ln a, SWIFT's and GADGET's meaning)"),
        "eta": (0.025, "-", "gravity step accuracy: dt = sqrt(2 eta eps / |a|) (GADGET-2)"),
        "max_bins": (40, "-", "depth of the integer timeline: smallest step = segment / 2**max_bins"),
        "max_dt_RMS_factor": (0.25, "-", "comoving runs: no step of ln a lets the rms "
                                         "displacement of a particle type exceed this times "
                                         "the smaller of its mean spacing and r_s (SWIFT's "
                                         "name, GADGET-2's MaxRMSDisplacementFac)"),
        "limiter": (1, "0/1", "time-step limiter and wake-up for gas (Saitoh & Makino 2009): "
                              "no bin more than 2 levels above a neighbour's"),
    },
    "Snapshots": {
        "basename": ("snapshot", "-", "snapshot file names: OUTDIR/<basename>_NNNN.hdf5"),
        "time_first": (0.0, "time", "time of the first snapshot"),
        "scale_factor_first": (None, "-", "comoving runs: a of the first snapshot (default "
                                          "Cosmology:a_begin)"),
        "delta_time": (None, "time", "time between snapshots (comoving runs: the ratio of "
                                     "successive scale factors, as SWIFT); default: one at "
                                     "the start and the end"),
        "output_list_on": (0, "-", "1: snapshots at the times of Snapshots:output_list "
                                   "instead of time_first / delta_time (SWIFT)"),
        "output_list": (None, "-", "text file: a header line '# Time', '# Scale Factor' or "
                                   "'# Redshift' (the last two in comoving runs), then one "
                                   "value per line (SWIFT's format)"),
    },
    "Statistics": {
        "scale_factor_first": (None, "-", "comoving runs: a of the first row (default "
                                          "Cosmology:a_begin)"),
        "delta_time": (None, "time", "time between statistics rows (comoving runs: a ratio "
                                     "of scale factors); default: Snapshots:delta_time"),
        "energy_error_alarm": (None, "-", "stop the run when |dE/E0| exceeds this at a "
                                          "statistics time; default: no alarm"),
    },
    "Physics": {
        "gravity": (None, "-", "off, isolated or periodic; default: periodic when "
                               "InitialConditions:periodic is set, else isolated"),
        "hydro": (None, "-", "off, density_entropy or pressure_entropy; default: the SPH "
                             "scheme (SPH:scheme) when the IC holds gas, else off"),
        "cosmology": (None, "-", "off or comoving; default: off"),
    },
    # SWIFT's names and meanings (doc/RTD ParameterFiles, "Cosmology"); the background is built
    # by galsph.cosmology. Keys left at None are taken from a GADGET-format IC header
    # (galsph.io.cosmo_ic.cosmology_from_header) or are an error when comoving integration is on.
    "Cosmology": {
        "h": (None, "-", "reduced Hubble constant, H0 = 100 h km/s/Mpc; default: the IC "
                         "header's HubbleParam"),
        "a_begin": (None, "-", "scale factor at the start of the run; default: the IC "
                               "header's Time"),
        "a_end": (1.0, "-", "scale factor at the end of the run"),
        "Omega_cdm": (None, "-", "cold dark matter density parameter today; default: the IC "
                                 "header's Omega0 - OmegaBaryon"),
        "Omega_b": (None, "-", "baryon density parameter today; default: the IC header's "
                               "OmegaBaryon (0 when it has none)"),
        "Omega_lambda": (None, "-", "dark-energy density parameter today; default: the IC "
                                    "header's OmegaLambda"),
        "Omega_r": (0.0, "-", "radiation density parameter today (the a^-4 term of H(a))"),
        "w_0": (-1.0, "-", "dark-energy equation of state w, constant in time (-1: a "
                           "cosmological constant)"),
    },
    "InitialConditions": {
        "periodic": (0, "0/1", "periodic box of size BoxSize from the IC header"),
        # SWIFT's meaning (src/single_io.c, src/units.c; galsph.io.cosmo_ic says where)
        "cleanup_h_factors": (0, "0/1", "the IC is in GADGET's h-units (lengths in "
                                        "UnitLength/h, masses in UnitMass/h, ...): multiply "
                                        "every field by its power of h (lengths, masses and "
                                        "BoxSize / h, densities * h^2) with Cosmology:h"),
        "cleanup_velocity_factors": (0, "0/1", "the IC velocities are GADGET's sqrt(a) dx/dt "
                                               "(peculiar velocity / sqrt(a)): multiply them "
                                               "by sqrt(a_begin) to get peculiar velocities"),
    },
    "Gravity": {
        "opening": ("geometric", "-", "opening criterion: geometric (l/d < theta) or relative "
                                      "(G M l^2 / d^4 < alpha |a_old|, GADGET-2)"),
        # Defaults measured on a 1e4 Plummer sphere against direct summation (tests/test_gravity.py,
        # galsph's group walk + quadrupole): theta 0.6 -> RMS |da|/|a| ~5.7e-4, 99th pct ~2.0e-3;
        # alpha 0.005 (with exact |a_old|) -> RMS ~3.1e-4, 99th pct ~7.8e-4. Geometric stays the
        # default: over whole runs (galsph accuracy plummer / evrard, energies by direct
        # summation) neither criterion conserves energy better at every N (Plummer, geometric
        # means over five IC seeds: 1e4 theta 0.6 4.4e-6, alpha 0.005 3.9e-6; 3e3 8.3e-6 and
        # 8.7e-6; Evrard: alpha 8-21 % worse at three of four N), and a one-off relative call
        # needs a geometric pass first, so it costs more.
        "theta": (0.6, "-", "geometric opening angle"),
        "alpha": (0.005, "-", "relative criterion force tolerance (GADGET's ErrTolForceAcc)"),
        "softening_gas": (None, "length", "Plummer-equivalent softening of gas; "
                                          "default: the IC's per-particle value"),
        "softening_dm": (None, "length", "Plummer-equivalent softening of dark matter; "
                                         "default: the IC's per-particle value"),
        "leaf_size": (8, "-", "largest number of particles in a tree leaf"),
        # Lazy tree rebuild (SWIFT's names and meaning; GADGET-2's TreeDomainUpdateFrequency):
        # between rebuilds the tree keeps its topology and is refitted to the drifted
        # particles (exact moments, cells grown to hold their particles). SWIFT's default
        # rebuild_frequency is 0.01; galsph's 0.05 is measured in docs/performance.md (a
        # rebuild is a sort here, ~4x a refit). rebuild_active_fraction: SWIFT's default
        # 1.01 never rebuilds for a full step; galsph's 1 does, so that the energies of
        # statistics.txt (measured at the synchronisation points, where everyone is
        # active) always come from a fresh tree: a tree potential's bias depends on the
        # tree (Plummer 2e3: a never-rebuilt tree moved the measured |dE/E0| from 2.3e-7 to
        # 2.1e-5 while direct summation saw 3.3e-6 and 0.9e-6).
        "rebuild_frequency": (0.05, "-", "rebuild the tree once the particle updates since "
                                         "the last rebuild reach this fraction of N "
                                         "(otherwise refit it); 0: every step"),
        "rebuild_active_fraction": (1.0, "-", "also rebuild on a step whose active fraction "
                                              "is at least this (> 1: never)"),
        # TreePM (periodic boxes; SWIFT's names and its a_smooth / r_cut_max defaults; SWIFT
        # has no default mesh size, it must be given there). Measured against Ewald
        # (scripts/bench_periodic.py, clustered box of 2e4 particles): 64^3 interlaced gives
        # RMS |da|/|a| 1.65e-3, 99th pct 5.7e-3 (GADGET-2/SWIFT's mesh: 3.9e-3, 1.05e-2);
        # 32^3 or 128^3 change little, r_cut_max 6 gives 1.0e-3.
        "mesh_side_length": (64, "-", "TreePM: mesh points per side of the periodic box (even; "
                                      "more than 2 a_smooth r_cut_max)"),
        "a_smooth": (1.25, "-", "TreePM: split scale r_s = a_smooth L / mesh_side_length, in "
                                "mesh cells"),
        "r_cut_max": (4.5, "-", "TreePM: the tree's short-range sum stops at r_cut_max r_s"),
        "mesh_interlacing": (1, "0/1", "TreePM: add a second mesh shifted by half a cell "
                                       "(cancels most CIC aliasing: ~3.5x smaller mesh force "
                                       "errors for twice the mesh work); 0 is the mesh of "
                                       "GADGET-2 and SWIFT"),
        # Comoving runs (DESIGN §2.5): SWIFT's names and meaning; SWIFT has no defaults (they
        # are compulsory with --cosmology), nor has galsph: None is an error in a comoving run
        "comoving_DM_softening": (None, "length", "comoving runs: Plummer-equivalent comoving "
                                                  "softening of dark matter; the one used is "
                                                  "min(this, max_physical_DM_softening / a)"),
        "max_physical_DM_softening": (None, "length", "comoving runs: largest physical "
                                                      "Plummer-equivalent softening of dark "
                                                      "matter"),
        "comoving_baryon_softening": (None, "length", "comoving runs: Plummer-equivalent "
                                                      "comoving softening of gas; the one "
                                                      "used is min(this, "
                                                      "max_physical_baryon_softening / a)"),
        "max_physical_baryon_softening": (None, "length", "comoving runs: largest physical "
                                                          "Plummer-equivalent softening of "
                                                          "gas"),
    },
    "SPH": {
        "kernel": ("cubic_spline", "-", "SPH kernel name (see galsph.sph.kernels.KERNELS)"),
        "conduction": ("off", "-", "artificial conduction of u: off, price2008 (Price 2008: "
                                   "signal speed sqrt(|P_i - P_j| / rho_ij), fixed "
                                   "coefficient diffusion_alpha) or sphenix (Borrow et al. "
                                   "2022: per-particle alpha_D raised by the Laplacian of u, "
                                   "switched off in shocks; needs viscosity_switch "
                                   "cullen_dehnen)"),
        "diffusion_alpha": (None, "-", "price2008: the conduction coefficient (default 1, "
                                       "Price 2008's); sphenix: every particle's starting "
                                       "alpha_D (default 0, SWIFT's). SWIFT's name"),
        "diffusion_beta": (1.0, "-", "sphenix: rate beta_D at which the Laplacian of u raises "
                                     "alpha_D (SWIFT's name and default)"),
        "diffusion_alpha_max": (1.0, "-", "sphenix: largest alpha_D (SWIFT's name and "
                                          "default)"),
        "diffusion_alpha_min": (0.0, "-", "sphenix: smallest alpha_D (SWIFT's name and "
                                          "default)"),
        "scheme": (None, "-", "density_entropy (Springel & Hernquist 2002) or pressure_entropy "
                              "(Hopkins 2013); default: the scheme Physics:hydro names, else "
                              "density_entropy. When set it wins over Physics:hydro, which "
                              "then only switches hydro on or off"),
        "neighbours": (None, "-", "neighbour number of the kernel mass; default per kernel"),
        # dt = 2 C H / v_sig is GADGET-2's (CourantFac) and SWIFT's (CFL_condition) form, so a
        # ported value means the same here; 0.075 is 0.15 H / v_sig, the step the accuracy
        # sweeps chose (galsph accuracy sod / sedov / evrard, docs/accuracy.md)
        "CFL_condition": (0.075, "-", "Courant factor C of the hydro step dt = 2 C H / "
                                      "v_sig,max, H the kernel support radius (GADGET-2 "
                                      "CourantFac, SWIFT CFL_condition: the same meaning); "
                                      "0.075 is the step 0.15 H / v_sig,max that the accuracy "
                                      "sweeps chose"),
        "viscosity_alpha": (0.8, "-", "artificial viscosity alpha (GADGET-2 signal velocity); "
                                      "with the cullen_dehnen switch: every particle's "
                                      "starting alpha"),
        "viscosity_switch": ("balsara", "-", "balsara (fixed alpha times the Balsara factor, "
                                             "GADGET-2) or cullen_dehnen (per-particle alpha "
                                             "raised by the shock indicator -d(div v)/dt, "
                                             "times the Balsara factor)"),
        "viscosity_alpha_max": (2.0, "-", "cullen_dehnen: largest alpha"),
        "viscosity_alpha_min": (0.0, "-", "cullen_dehnen: smallest alpha"),
        "viscosity_length": (0.25, "-", "cullen_dehnen: alpha decays on h / (length v), "
                                          "v = max(2 c, 3 h |div v|)"),
        "h_tolerance": (1e-4, "-", "relative tolerance of the smoothing-length solve"),
        "h_min": (0.0, "length", "smallest smoothing length (support radius); a particle "
                                 "that wants less is held there, grad-h term 1 (SWIFT)"),
        "h_max": (None, "length", "largest smoothing length (support radius); a particle "
                                  "that wants more is held there, grad-h term 1 (SWIFT); "
                                  "default: no limit"),
        "gamma": (5.0 / 3.0, "-", "adiabatic index"),
        "initial_temperature": (0.0, "K", "if > 0: every gas particle's temperature at the "
                                          "start, replacing the IC's InternalEnergy (SWIFT's "
                                          "meaning; 0: the IC's)"),
        "minimal_temperature": (0.0, "K", "temperature floor of the gas: the entropy is raised "
                                          "to it where it falls below (SWIFT's meaning; 0: no "
                                          "floor)"),
        "H_mass_fraction": (0.76, "-", "hydrogen mass fraction X of the temperature <-> "
                                       "energy conversion (SWIFT's name)"),
        "H_ionization_temperature": (1e4, "K", "above it the gas is fully ionised (mu = 4 / (8 "
                                               "- 5 (1 - X))), below neutral (mu = 4 / (1 + 3 "
                                               "X)); SWIFT's name and rule"),
    },
    # Not read by the run: the linear theory a box started from (written by galsph ic cosmo,
    # copied into every snapshot), for galsph plot power / massfunction (galsph.references.
    # linear_power). GADGET-4's N-GenIC names them Sigma8, PrimordialIndex, PowerSpectrumFile
    "LinearPower": {
        "sigma8": (None, "-", "rms linear overdensity today in 8 Mpc/h spheres (None: a "
                              "table's own amplitude)"),
        "n_s": (None, "-", "primordial spectral index"),
        "transfer": ("eisenstein98", "-", "eisenstein98 (colossus's Eisenstein & Hu 1998 with "
                                          "baryon wiggles) or the path of a CAMB-style table "
                                          "of k [h/Mpc], P(k) [(Mpc/h)^3] at z = 0"),
        "T_CMB": (2.7255, "K", "CMB temperature today (Eisenstein & Hu fit; the gas "
                               "temperature of galsph ic cosmo)"),
    },
    "Restarts": {
        "enable": (0, "0/1", "write restart files"),
        "delta_minutes": (30.0, "min", "wall-clock minutes between restart files"),
    },
}


class ParameterError(ValueError):
    """A parameter file or override names an unknown key or holds a bad value."""


def default_parameters() -> dict:
    """The default parameter tree ``{section: {key: value}}``."""
    return {section: {key: spec[0] for key, spec in keys.items()}
            for section, keys in PARAMETERS.items()}


#: Keys whose default is None ("derived") but whose values are words, not numbers.
TEXT_SECTIONS = ("Physics",)
#: Single keys of other sections whose default is None and whose values are text (file names,
#: scheme names).
TEXT_KEYS = (("Snapshots", "output_list"), ("SPH", "scheme"))


def _coerce(section, key, value, source):
    default = PARAMETERS[section][key][0]
    if value is None:
        return None
    try:
        text = section in TEXT_SECTIONS or isinstance(default, str) or (section, key) in TEXT_KEYS
        if text and isinstance(value, bool):
            # YAML 1.1 reads a bare off/on as a boolean: Physics:gravity:off and
            # SPH:conduction:off mean "off"
            return "on" if value else "off"
        if text:
            return str(value)
        if isinstance(default, bool) or isinstance(default, int):
            return int(value)
        return float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{source}: {section}:{key} = {value!r} is not a "
                             f"{type(default).__name__}") from None


def merge_parameters(base: dict, layer: dict, source: str) -> dict:
    """Return ``base`` updated by ``layer``; unknown sections or keys raise, naming ``source``."""
    merged = copy.deepcopy(base)
    for section, keys in (layer or {}).items():
        if section not in PARAMETERS:
            raise ParameterError(f"{source}: unknown parameter section {section!r}; known: "
                                 f"{', '.join(PARAMETERS)}")
        if not isinstance(keys, dict):
            raise ParameterError(f"{source}: section {section!r} must be a mapping of keys")
        for key, value in keys.items():
            if key not in PARAMETERS[section]:
                raise ParameterError(f"{source}: unknown parameter {section}:{key}; known in "
                                     f"{section}: {', '.join(PARAMETERS[section])}")
            merged[section][key] = _coerce(section, key, value, source)
    return merged


def parse_override(text: str) -> dict:
    """Turn ``Section:key:value`` (the ``-P`` option) into a one-key layer."""
    parts = text.split(":", 2)
    if len(parts) != 3 or not all(parts[:2]):
        raise ParameterError(f"-P {text!r}: expected Section:key:value")
    section, key, value = parts
    return {section: {key: yaml.safe_load(value)}}


def read_parameter_file(path) -> dict:
    """Read a YAML parameter file into a layer (not yet validated)."""
    with open(path) as handle:
        layer = yaml.safe_load(handle) or {}
    if not isinstance(layer, dict):
        raise ParameterError(f"{path}: a parameter file is a mapping of sections")
    return layer


def resolve_parameters(*layers) -> dict:
    """Merge ``(layer, source)`` pairs over the defaults, in order."""
    parameters = default_parameters()
    for layer, source in layers:
        parameters = merge_parameters(parameters, layer, source)
    return parameters


def flatten_parameters(parameters: dict) -> dict:
    """``{"Section:key": value}``, the layout of a snapshot's ``/Parameters`` attributes."""
    return {f"{section}:{key}": value for section, keys in parameters.items()
            for key, value in keys.items()}


def unflatten_parameters(flat: dict) -> dict:
    """Inverse of :func:`flatten_parameters`; values that are strings are parsed as YAML."""
    tree = {}
    for name, value in flat.items():
        section, _, key = name.partition(":")
        if isinstance(value, bytes):
            value = value.decode()
        if isinstance(value, str):
            value = yaml.safe_load(value)
        tree.setdefault(section, {})[key] = value
    return tree


def write_parameter_file(parameters: dict, path) -> None:
    """Write a parameter tree as YAML, each key preceded by its unit and description."""
    lines = []
    for section, keys in parameters.items():
        lines.append(f"{section}:")
        for key, value in keys.items():
            spec = PARAMETERS.get(section, {}).get(key)
            comment = f"  # [{spec[1]}] {spec[2]}" if spec else ""
            lines.append(f"  {key}: {yaml.safe_dump(value, default_flow_style=True).strip()}"
                         .replace("\n...", "") + comment)
    with open(path, "w") as handle:
        handle.write("\n".join(lines) + "\n")


def describe_parameters(markdown: bool = False) -> str:
    """Every parameter with its default, unit and meaning (``galsph parameters``); with
    ``markdown``, the text of ``docs/parameters.md`` (``galsph parameters --markdown``)."""
    out = []
    if markdown:
        out += ["# Run parameters", "",
                "Generated from `galsph/config.py` by `galsph parameters --markdown > "
                "docs/parameters.md`; a test checks that it is up to date. A default of "
                "`None` means \"derived\" (the description says from what). Lengths, times "
                "and masses are in internal units unless stated.", ""]
    for section, keys in PARAMETERS.items():
        if markdown:
            out += [f"## {section}", "", "| key | default | unit | meaning |",
                    "|---|---|---|---|"]
            out += [f"| `{key}` | `{default!r}` | {unit} | {text} |"
                    for key, (default, unit, text) in keys.items()]
            out.append("")
            continue
        out.append(f"{section}:")
        for key, (default, unit, text) in keys.items():
            out.append(f"  {key:<26} default {default!r:<22} [{unit}] {text}")
    return "\n".join(out).rstrip("\n") + ("\n" if markdown else "")
