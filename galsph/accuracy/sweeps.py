"""The sweeps of ``galsph accuracy``: per scene, the resolutions, the knobs varied one at a time
around the default and the error measures; and the list of runs a sweep makes.

:data:`SWEEPS` holds the full and the quick (test-suite) sweep of each scene and
:func:`sweep_for` picks one by name; :func:`default_values` resolves the default of every knob
at a size, and :func:`sweep_points` lists every run: the default, one knob changed at a time,
the default's repeats spread through the runs, and each point on the other IC seeds where
``Sweep.realisations`` asks for them. Why each sweep is as it is: :mod:`galsph.accuracy` and
the comments in :data:`SWEEPS`.

Parameters read: the knobs' defaults, from :func:`galsph.config.default_parameters` under the
parameter layer that each scene's ``make_ic`` writes at the size.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from galsph.config import default_parameters


@dataclass
class Sweep:
    """One scene's sweep.

    Attributes
    ----------
    scene : str
        Scene name (:data:`galsph.scenes.SCENES`).
    size_option : str
        The ``make_ic`` option that sets the resolution (``n_particles`` or ``resolution``).
    sizes : tuple
        Its values; ``default_size`` is the scene's default run.
    knobs : dict
        ``{"Section:key": (lower, higher)}``: varied one at a time around the default.
    knob_sizes : tuple
        The sizes at which the knobs are varied (the largest sizes get only the default).
    metrics : tuple
        Error measures, the first the primary (``error`` in the CSV).
    overrides : tuple
        Parameters every run of the sweep gets (e.g. a shorter end time).
    """

    scene: str
    size_option: str
    sizes: tuple
    default_size: int
    knobs: dict
    knob_sizes: tuple
    metrics: tuple
    overrides: tuple = ()
    force_points: dict = field(default_factory=dict)
    front_per_size: bool = False
    """True where N is the problem (a Plummer sphere of N stars), not a resolution of one
    continuum solution: then each N has its own front."""
    repeats: int = 3
    """Repeats of the default run, its IC moved by
    :data:`~galsph.accuracy.runner.PERTURBATION`, at each of ``knob_sizes``: their scatter
    gives the measured noise of every error and of the wall time
    (:func:`~galsph.accuracy.fronts.measured_noise`)."""
    ic_options: dict = field(default_factory=dict)
    """Further ``make_ic`` options of every run (e.g. ``dark_matter`` for the Zel'dovich wave)."""
    reference: tuple = ()
    """Overrides of a high-accuracy run of the same IC, run once per size, that the scene's
    ``compare(outdir, reference)`` measures every point against (the boxes, which have no exact
    solution); empty: the scene's own reference solution."""
    realisations: tuple = ()
    """IC seeds (``make_ic(seed=...)``) every point is run for, where one realisation of the IC
    does not decide a comparison: the Plummer energy drift of one set of parameters varies by
    up to 2.4 times between seeds, while a 1e-6 move of one IC moves it by 1 %. The point's row
    is its run on the first seed, its time the median and its errors the geometric mean over
    the seeds (:func:`~galsph.accuracy.fronts.pool_realisations`); the other runs are
    ``realisation`` rows, and their scatter is the noise of the point
    (:func:`~galsph.accuracy.fronts.realisation_noise`)."""


@dataclass(frozen=True)
class Scaled:
    """A knob value given relative to the default at each size (``Scaled(0.75)``: 0.75 times
    it, rounded where the default is an integer), for a default that changes with N."""

    factor: float

    def of(self, default):
        value = self.factor * default
        return int(round(value)) if isinstance(default, (int, np.integer)) else value


EVRARD_END = 1.15
"""The Evrard runs stop past the reference's E_thermal maximum (t = 1.065; the runs' at ~1.08),
so that both energy maxima are measured beside the t = 0.8 profile."""
EVRARD_PROFILE_TIME = 0.8
"""The time of the 1D reference's profiles."""
EVRARD_METRICS = ("density_log_error", "E_kin_peak_error", "E_thermal_peak_error",
                  "energy_error")
RUN_CROSSINGS = 5.0
"""Length of the Plummer energy-drift runs, in half-mass crossing times."""
PLUMMER_DT_MAX = 0.6737917314628 / 64
"""The Plummer scene's dt_max (t_cross / 64): it sets every particle's step (no gravity step
sqrt(2 eta eps / |a|) is shorter at eta 0.0125 to 0.05, which gave bit-identical runs), so the
sweep varies dt_max, not eta."""
PLUMMER_SEEDS = (0, 1, 2, 3, 4)
"""The Plummer energy runs' IC realisations: the drift of one point varies by up to 2.4 times
between them, so each point is judged by its geometric mean over these five."""

SWEEPS = {
    "evrard": {
        False: Sweep("evrard", "n_particles", (2500, 5000, 10000, 20000), 10000,
                     # theta 0.9 is not swept here: 2.3-6.9 times the energy error of 0.6 at
                     # every N in three full sweeps, for 10-20 % less time (README)
                     {"Gravity:theta": (0.4,), "Gravity:opening": ("relative",),
                      "SPH:CFL_condition": (0.0375, 0.15),
                      "SPH:neighbours": (Scaled(0.75), Scaled(1.5)),
                      # dt_max, not eta, caps the steps of the slowly falling outer gas
                      # (its gravity step sqrt(2 eta eps / |a|) is longer), and most of the
                      # energy error arises on those long steps (N = 5e3, theta 0.25:
                      # 2.9e-4 at dt_max 0.01, 4.2e-5 at 0.0025); eta moved no step count by
                      # more than 1 in 700, so it is not swept
                      "TimeIntegration:dt_max": (Scaled(0.5), Scaled(2.0)),
                      # the Balsara switch alone (fixed alpha, GADGET-2) is not swept: its
                      # profile was 30-50 % worse at every N in three full sweeps (README),
                      # and the sweep must end within 15 minutes
                      "SPH:viscosity_alpha_max": (1.0, 4.0)},
                     (2500, 5000, 10000, 20000), EVRARD_METRICS,
                     (f"TimeIntegration:time_end:{EVRARD_END}",), repeats=1),
        # the quick sweep (a smoke run) stops at the profile's time: no energy maxima
        True: Sweep("evrard", "n_particles", (500, 1000, 2000), 1000, {}, (),
                    ("density_log_error", "energy_error"),
                    (f"TimeIntegration:time_end:{EVRARD_PROFILE_TIME}",)),
    },
    "sod": {
        False: Sweep("sod", "resolution", (32, 64, 128), 64,
                     {"SPH:kernel": ("cubic_spline", "wendland_c6"),
                      "SPH:CFL_condition": (0.0375, 0.15), "SPH:viscosity_alpha": (0.4, 1.6),
                      "SPH:viscosity_switch": ("cullen_dehnen",)},
                     (32, 64), ("L1_rho", "L1_v_x", "L1_P")),
        True: Sweep("sod", "resolution", (16, 32), 32, {}, (), ("L1_rho", "L1_v_x", "L1_P")),
    },
    "sedov": {
        False: Sweep("sedov", "resolution", (24, 32, 48), 48,
                     {"SPH:kernel": ("wendland_c4", "wendland_c2"),
                      "SPH:CFL_condition": (0.0375, 0.15), "SPH:viscosity_alpha": (0.4, 1.6),
                      "SPH:viscosity_switch": ("cullen_dehnen",)},
                     (24, 32), ("L1_rho", "shock_radius_error", "energy_error")),
        True: Sweep("sedov", "resolution", (16, 24, 32), 24, {}, (),
                    ("L1_rho", "shock_radius_error", "energy_error")),
    },
    "zeldovich": {
        # the dark-matter plane wave (the gas pancake has no sweep yet), at a = a_c / 2 against
        # the exact solution; the mesh, the split, the opening and the step around the scene's
        # defaults (mesh 2 n, a_smooth 1.25, relative opening, dt_max 4e-3 of ln a)
        False: Sweep("zeldovich", "resolution", (16, 32), 32,
                     {"Gravity:mesh_side_length": (Scaled(0.5), Scaled(2.0)),
                      "Gravity:a_smooth": (1.0, 2.0), "Gravity:opening": ("geometric",),
                      "TimeIntegration:dt_max": (Scaled(0.5), Scaled(2.0))},
                     (16, 32), ("position_rms_error", "velocity_rms_error"), repeats=0,
                     ic_options={"dark_matter": True, "a_end": 0.25}),
        True: Sweep("zeldovich", "resolution", (8,), 8,
                    {"TimeIntegration:dt_max": (Scaled(2.0),)}, (8,),
                    ("position_rms_error", "velocity_rms_error"), repeats=0,
                    ic_options={"dark_matter": True, "a_end": 0.25}),
    },
    "box": {
        # a cosmological box of gas and dark matter (galsph ic cosmo --gas, 25 Mpc/h: the
        # shipped box's mass resolution at 2 x 16^3) to z = 0, against a run of the same IC at
        # high accuracy; the box opens nodes with GADGET-2's relative criterion, whose accuracy
        # knob is alpha (theta is swept through the geometric criterion at its default)
        False: Sweep("cosmo", "n_side", (16,), 16,
                     {"Gravity:alpha": (Scaled(0.25), Scaled(4.0)),
                      "Gravity:opening": ("geometric",),
                      "Gravity:mesh_side_length": (Scaled(0.5), Scaled(2.0)),
                      "TimeIntegration:dt_max": (Scaled(0.5), Scaled(2.0))},
                     # the repeats matter here: a box's halos and small-scale power respond
                     # chaotically to any change, so their scatter is the noise floor
                     (16,), ("power_error", "halo_mass_error"), repeats=2,
                     ic_options={"gas": True, "box_size": 25.0},
                     reference=("Gravity:alpha:0.0005", "Gravity:mesh_side_length:64",
                                "Gravity:r_cut_max:6.0", "TimeIntegration:dt_max:0.0025")),
        # the quick sweep: 2 x 8^3 to z = 3 (no halos yet: the power only)
        True: Sweep("cosmo", "n_side", (8,), 8, {"TimeIntegration:dt_max": (Scaled(2.0),)},
                    (8,), ("power_error",), repeats=0,
                    ic_options={"gas": True, "box_size": 12.5, "a_end": 0.25},
                    reference=("Gravity:alpha:0.0005", "Gravity:mesh_side_length:32",
                               "Gravity:r_cut_max:6.0", "TimeIntegration:dt_max:0.0025")),
    },
    "square": {
        # the square test to t = 1 (the corners' measure at the last snapshot, and the start's
        # pressure blip): the scheme, conduction, kernel and neighbour number around the
        # scene's defaults (density-entropy SPH, Wendland C4 at 200 neighbours)
        False: Sweep("square", "resolution", (16, 24), 24,
                     {"SPH:scheme": ("pressure_entropy",), "SPH:conduction": ("price2008",),
                      "SPH:kernel": ("cubic_spline",),
                      "SPH:neighbours": (Scaled(0.75), Scaled(1.5))},
                     (24,), ("corner_error", "pressure_blip"),
                     ("TimeIntegration:time_end:1.0",), repeats=1),
        True: Sweep("square", "resolution", (8, 12), 12,
                    {"SPH:scheme": ("pressure_entropy",)}, (12,),
                    ("corner_error", "pressure_blip"),
                    ("TimeIntegration:time_end:0.2", "Snapshots:delta_time:0.1"), repeats=0),
    },
    "gresho": {
        # the vortex to t = 1: L1 of v_phi against the exact profile; the scheme, kernel,
        # viscosity switch and neighbour number around the scene's defaults
        False: Sweep("gresho", "resolution", (32, 64), 64,
                     {"SPH:scheme": ("pressure_entropy",), "SPH:kernel": ("wendland_c4",),
                      "SPH:viscosity_switch": ("cullen_dehnen",),
                      "SPH:neighbours": (Scaled(0.75), Scaled(1.5))},
                     (32,), ("L1_v_phi",), repeats=1),
        True: Sweep("gresho", "resolution", (16, 24), 24, {}, (), ("L1_v_phi",),
                    ("TimeIntegration:time_end:0.1", "Snapshots:delta_time:0.1"), repeats=0),
    },
    "kelvin_helmholtz": {
        # McNally et al.'s smooth KH to t = 1: the mode amplitude M(t) against the linear
        # evolution of the same seeded flow (galsph.references.kh_linear; rms ln(M / M_lin)
        # over the snapshots), and the growth rate over t = 0.3-0.9 against the same fit to
        # M_lin; the scheme, conduction, kernel, viscosity switch and neighbour number around
        # the scene's defaults (density-entropy, Wendland C4 at 200 neighbours) at n = 32,
        # the default also at 64
        False: Sweep("kelvin_helmholtz", "resolution", (32, 64), 64,
                     {"SPH:scheme": ("pressure_entropy",), "SPH:conduction": ("price2008",),
                      "SPH:kernel": ("cubic_spline",),
                      "SPH:viscosity_switch": ("cullen_dehnen",),
                      # not x1.5: the slab's half-thickness (4 / n) bounds the kernel support,
                      # and C4 at 300 neighbours needs h = 4.15 / n
                      "SPH:neighbours": (Scaled(0.75),)},
                     (32,), ("amplitude_error", "growth_rate_error"),
                     ("TimeIntegration:time_end:1.0",), repeats=1),
        True: Sweep("kelvin_helmholtz", "resolution", (16, 24), 24, {}, (),
                    ("amplitude_error", "growth_rate_error"),
                    ("TimeIntegration:time_end:0.9",), repeats=0),
    },
    "plummer": {
        False: Sweep("plummer", "n_particles", (3000, 10000), 10000,
                     # eta is not swept: under the scene's dt_max no particle's gravity step
                     # sqrt(2 eta eps / |a|) is the shorter one, so eta 0.0125, 0.025 and 0.05
                     # gave bit-identical runs (400 steps at N = 3000)
                     {"Gravity:theta": (0.4, 0.9), "Gravity:opening": ("relative",),
                      "TimeIntegration:dt_max": (PLUMMER_DT_MAX / 2, PLUMMER_DT_MAX * 4)},
                     (3000, 10000), ("force_rms", "energy_error"),
                     force_points={"sizes": (10_000, 100_000),
                                   "theta": (0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0),
                                   "alpha": (0.0025, 0.005, 0.01, 0.02),
                                   "pytreegrav_theta": (0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0),
                                   "targets": 2000, "repeats": 3}, front_per_size=True,
                     repeats=0, realisations=PLUMMER_SEEDS),
        True: Sweep("plummer", "n_particles", (1000,), 1000,
                    {"TimeIntegration:dt_max": (PLUMMER_DT_MAX / 2, PLUMMER_DT_MAX * 4)}, (1000,),
                    ("force_rms", "energy_error"),
                    force_points={"sizes": (2000,), "theta": (0.3, 0.6, 1.0), "alpha": (0.005,),
                                  "pytreegrav_theta": (0.3, 0.6, 1.0), "targets": 500,
                                  "repeats": 1}, front_per_size=True,
                    repeats=0, realisations=(0, 1, 2)),
    },
}


def sweep_for(scene: str, quick: bool = False) -> Sweep:
    """The sweep of ``scene`` (``quick``: the small one the test suite runs)."""
    if scene not in SWEEPS:
        raise ValueError(f"galsph accuracy: no sweep for scene {scene!r}; sweeps exist for "
                         f"{', '.join(sorted(SWEEPS))}")
    return SWEEPS[scene][bool(quick)]


# --- the points of a sweep ---------------------------------------------------------------

def default_values(sweep: Sweep, size=None) -> dict:
    """The default of every knob at ``size`` (default: the sweep's default size): the IC's
    parameter layer, as the scene makes it at that size, over galsph's defaults
    (``SPH:neighbours`` None resolves to the kernel's own number)."""
    from galsph.scenes import scene_by_name
    from galsph.sph.kernels import kernel_by_name

    scene = scene_by_name(sweep.scene)
    parameters = default_parameters()
    size = sweep.default_size if size is None else size
    made_layer = scene.make_ic(**{sweep.size_option: size}, **sweep.ic_options).parameters
    for section, values in made_layer.items():
        parameters.setdefault(section, {}).update(values)
    values = {}
    for knob in sweep.knobs:
        section, key = knob.split(":")
        value = parameters[section][key]
        if knob == "SPH:neighbours" and value is None:
            value = kernel_by_name(parameters["SPH"]["kernel"]).default_neighbours
        if knob == "SPH:neighbours":
            value = int(value)
        if knob == "SPH:scheme" and value is None:
            value = "density_entropy"  # the scheme's derived default (galsph.physics)
        values[knob] = value
    return values


def sweep_points(sweep: Sweep) -> list[dict]:
    """Every run of the sweep: ``{"size": s, "knobs": {knob: value}, "default": bool}`` (and
    ``"repeat": seed`` for the repeats of the default). A varied ``SPH:kernel`` brings its own
    default neighbour number where ``SPH:neighbours`` is a knob too."""
    from galsph.sph.kernels import kernel_by_name

    points = []
    for size in sweep.sizes:
        defaults = default_values(sweep, size)
        points.append({"size": size, "knobs": dict(defaults), "default": True})
        if size not in sweep.knob_sizes:
            continue
        varied = []
        for knob, alternatives in sweep.knobs.items():
            for value in alternatives:
                if isinstance(value, Scaled):
                    value = value.of(defaults[knob])
                if value == defaults[knob]:
                    continue
                knobs = dict(defaults)
                knobs[knob] = value
                if knob == "SPH:kernel" and "SPH:neighbours" in knobs:
                    # another kernel at its own neighbour number (Wendland C4 at 48, the cubic
                    # spline's, is a different, narrower smoothing than at its 200)
                    knobs["SPH:neighbours"] = int(kernel_by_name(value).default_neighbours)
                varied.append({"size": size, "knobs": knobs, "default": False})
        # the repeats are spread through the size's runs, so that their median samples the
        # machine's speed over the same stretch of time as the runs it is compared with
        for seed in range(1, sweep.repeats + 1):
            at = round(seed * len(varied) / sweep.repeats) + seed - 1
            varied.insert(at, {"size": size, "knobs": dict(defaults), "default": False,
                               "repeat": seed})
        points += varied
    if not sweep.realisations:
        return points
    # every point on each seed in turn, so that the runs of one point sample the machine's
    # speed over the whole sweep, as do those it is compared with
    first, *others = sweep.realisations
    return [dict(point, seed=first) for point in points] + \
        [dict(point, seed=seed, realisation=True) for seed in others for point in points
         if "repeat" not in point]
