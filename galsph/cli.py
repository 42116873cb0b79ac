"""The ``galsph`` command line (DESIGN §3.1).

    galsph run IC.hdf5 [-p params.yml] [-P Section:key:value ...] [-o OUTDIR] [--restart]
    galsph ic SCENE [scene options] -o FILE
    galsph info FILE
    galsph power SNAPSHOT -o p.txt          (P(k) of a comoving box)
    galsph halos SNAPSHOT -o halos.txt      (friends-of-friends halos with M200c)
    galsph plot map|profiles|energy|power|massfunction ...
    galsph movie OUTDIR -o movie.gif
    galsph parameters          (every parameter with its default, unit and meaning)

Errors the user can fix (a bad IC, an unknown parameter) print one clear line and exit with
status 2, without a traceback.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings

import numpy as np

from galsph.config import ParameterError, describe_parameters
from galsph.errors import RunError
from galsph.io.ic import ICError


QUANTITY_CHOICES = ("density", "temperature", "velocity", "dm_density")
"""Map and movie quantities (galsph.analysis.maps.QUANTITIES, not imported here: matplotlib)."""


class ProgressDisplay:
    """One progress line per second (time, dt, active count, energy error, wall time, ETA);
    on a terminal a tqdm bar over simulated time instead (DESIGN §3.1). A comoving run shows
    the redshift beside the time and runs its bar over ln a (its timeline's variable), from
    z_begin to z_end; the ETA extrapolates the wall time per unit of that variable."""

    def __init__(self):
        self.last = -float("inf")
        self.bar = None

    @staticmethod
    def where(sim) -> str:
        """``t = ...``, with ``z = ..., a = ...`` in a comoving run."""
        text = f"t = {sim.time:.6g}"
        if sim.clock.comoving:
            a = sim.scale_factor
            text = f"z = {1.0 / a - 1.0:8.4f}  a = {a:.5f}  " + text
        return text

    def __call__(self, sim, active, dt):
        now = time.perf_counter()
        done = sim.timeline.finished
        if sys.stdout.isatty():
            self.update_bar(sim, active, dt)
        elif now - self.last >= 1.0 or done:
            self.last = now
            elapsed = sim.timers.elapsed
            fraction = (sim.tau - sim.time_begin) / (sim.time_end - sim.time_begin)
            eta = elapsed * (1 - fraction) / fraction if fraction > 0 else float("nan")
            print(f"step {sim.step_count:7d}  {self.where(sim)}  dt = {dt:.3e}  active "
                  f"{len(active):7d}/{sim.particles.n}  |dE/E0| = {sim.energy_error:.2e}  "
                  f"wall {elapsed:8.1f} s  ETA {eta:7.1f} s", flush=True)

    def update_bar(self, sim, active, dt):
        from tqdm import tqdm

        if self.bar is None:
            if sim.clock.comoving:
                z_begin = 1.0 / float(sim.clock.scale_factor(sim.time_begin)) - 1.0
                z_end = 1.0 / float(sim.clock.scale_factor(sim.time_end)) - 1.0
                label = f"ln a (z {z_begin:.4g} -> {z_end:.4g})"
            else:
                label = "time"
            self.bar = tqdm(total=sim.time_end - sim.time_begin, unit=label,
                            bar_format="{l_bar}{bar}| {n:.4g}/{total:.4g} "
                                       "[{elapsed}<{remaining}{postfix}]")
        self.bar.update((sim.tau - sim.time_begin) - self.bar.n)
        self.bar.set_postfix_str(f"{self.where(sim)}, step {sim.step_count}, dt {dt:.2e}, "
                                 f"active {len(active)}, |dE/E0| {sim.energy_error:.1e}",
                                 refresh=False)
        if sim.timeline.finished:
            self.bar.close()
            self.bar = None


def command_run(args):
    from galsph.simulation import Simulation
    from galsph.warmup import cold_kernels, compile_in_helper

    def build():
        if args.restart:
            # the original command line again (as SWIFT and GADGET users do): a changed value
            # that would break bit-identity is refused by name; time_end may be raised
            return Simulation.from_restart(args.output, ic=args.ic,
                                           parameter_file=args.params, overrides=args.set,
                                           progress=ProgressDisplay())
        return Simulation.from_ic(args.ic, parameter_file=args.params, overrides=args.set,
                                  output_dir=args.output, progress=ProgressDisplay())

    simulation = build()
    cold = [] if args.no_warmup else cold_kernels(simulation)
    if cold:
        # numba's freshly compiled parallel code runs slower than its cached copy
        # (galsph.warmup): a helper process compiles and caches the kernels first, and the
        # run, built again (so its clock starts after the helper), loads them
        print(f"galsph run: numba's cache lacks {len(cold)} of this run's kernels (first run "
              f"after an install or an upgrade): compiling them in a helper process first "
              f"(~25 s on 2 cores, once) so that the run loads them from the cache", flush=True)
        del simulation
        compile_in_helper(args.ic, args.params, args.set)
        simulation = build()
    simulation.run()


def command_ic(args):
    from galsph.scenes import scene_by_name, write_scene_ic

    scene = scene_by_name(args.scene)
    made = scene.make_ic_from_args(args)
    write_scene_ic(scene, made, args.output)
    print(f"galsph ic {args.scene}: wrote {args.output} ({made.particles.n_gas} gas, "
          f"{made.particles.n_dm} dark matter particles)")


def command_info(args):
    from galsph.io.info import describe_file

    print(describe_file(args.file))


def command_parameters(args):
    print(describe_parameters(markdown=args.markdown), end="\n" * (not args.markdown))


def command_plot(args):
    from galsph.analysis.figures import plot_energy, plot_profiles
    from galsph.analysis.maps import plot_map

    try:
        if args.figure == "map":
            plot_map(args.snapshot, quantity=args.quantity, axis=args.axis,
                     output=args.output, width=args.width, pixels=args.pixels,
                     thickness=args.thickness)
        elif args.figure == "power":
            from galsph.analysis.cosmo_figures import plot_power

            plot_power(args.outdir, args.output, n_mesh=args.mesh)
        elif args.figure == "massfunction":
            from galsph.analysis.cosmo_figures import plot_mass_function

            result = plot_mass_function(args.snapshot, args.output)
            for particles, found, tinker, press in result["counts"]:
                mass = particles * result["particle_mass"]
                print(f"M200c >= {mass:.3e} Msun/h ({particles} particles' mass): {found} "
                      f"halos (Poisson +-{np.sqrt(found):.1f}), Tinker et al. 2008 expects "
                      f"{tinker:.1f}, Press-Schechter {press:.1f}")
        elif args.figure == "profiles":
            plot_profiles(args.outdir, args.output)
        else:
            plot_energy(args.outdir, args.output)
    except (ValueError, OSError) as error:  # bad file or field: said by name, no traceback
        raise ParameterError(str(error)) from None
    print(f"galsph plot {args.figure}: wrote {args.output}")


def command_power(args):
    from galsph.analysis.power import snapshot_power, write_power_table

    try:
        result = snapshot_power(args.snapshot, args.mesh)
        write_power_table(result, args.output)
    except (ValueError, OSError, KeyError) as error:
        raise ParameterError(str(error)) from None
    print(f"galsph power: wrote {args.output} ({len(result['matter']['k'])} shells, mesh "
          f"{result['n_mesh']}^3, z = {result['redshift']:.4g})")


def command_halos(args):
    from galsph.analysis.halos import find_halos, write_halo_table

    try:
        catalogue = find_halos(args.snapshot, b=args.linking_length,
                               min_members=args.min_particles)
        write_halo_table(catalogue, args.output)
    except (ValueError, OSError, KeyError) as error:
        raise ParameterError(str(error)) from None
    print(f"galsph halos: wrote {args.output} ({len(catalogue['mass'])} halos with >= "
          f"{args.min_particles} dark-matter particles, z = {catalogue['redshift']:.4g})")


def command_movie(args):
    from galsph.analysis.movie import make_movie

    try:
        result = make_movie(args.outdir, args.output, quantity=args.quantity, axis=args.axis,
                            pixels=args.pixels, fps=args.fps, thickness=args.thickness)
    except (ValueError, RuntimeError, OSError) as error:  # e.g. .mp4 without ffmpeg
        raise ParameterError(str(error)) from None
    print(f"galsph movie: wrote {args.output} ({result['frames']} frames)")


def command_accuracy(args):
    from galsph.accuracy import run_sweep, sweep_for

    try:
        sweep_for(args.scene, args.quick)
    except ValueError as error:
        raise ParameterError(str(error)) from None
    result = run_sweep(args.scene, quick=args.quick, output_dir=args.output)
    print(f"wrote {result['csv']} ({len(result['rows'])} rows) and {result['png']}")
    for metric, points in result["defaults_on_front"].items():
        verdict = ", ".join(f"N = {n}: {'on' if on else 'OFF'}" for n, on in points)
        print(f"defaults on the {metric} front: {verdict or '-'}")
    print("noise the fronts allow (relative; one standard error from the repeats or the IC "
          "seeds, or the floor): "
          + ", ".join(f"{key} {value:.3g}" for key, value in result["noise"].items()))
    print(f"{result['seconds']:.0f} s in all (numba warm-up {result['warm_up_seconds']:.1f} s "
          f"not in any point)")


def build_parser() -> argparse.ArgumentParser:
    from galsph.scenes import SCENES

    parser = argparse.ArgumentParser(prog="galsph", description="gravity + SPH mini code")
    commands = parser.add_subparsers(dest="command", required=True)

    run = commands.add_parser("run", help="run a simulation from an IC file")
    run.add_argument("ic", help="initial conditions (HDF5, GADGET or SWIFT layout)")
    run.add_argument("-p", "--params", help="YAML parameter file (SWIFT-like sections)")
    run.add_argument("-P", "--set", action="append", default=[], metavar="SECTION:KEY:VALUE",
                     help="override one parameter (repeatable)")
    run.add_argument("-o", "--output", default="output", help="output directory (default "
                                                               "./output)")
    run.add_argument("--restart", action="store_true",
                     help="resume from OUTDIR/restart/restart.hdf5 (bit-identical); give the "
                          "original run's -p/-P again (a raised TimeIntegration:time_end "
                          "extends the run)")
    run.add_argument("--no-warmup", action="store_true",
                     help="on a cold numba cache, compile in this process instead of a helper "
                          "process first (the freshly compiled code runs slower: "
                          "galsph.warmup)")
    run.set_defaults(handler=command_run)

    plot = commands.add_parser("plot", help="figures of a snapshot or a run (PNG)")
    figures = plot.add_subparsers(dest="figure", required=True)
    map_figure = figures.add_parser("map", help="kernel-smoothed projection of the gas")
    map_figure.add_argument("snapshot", help="snapshot file")
    map_figure.add_argument("--quantity", choices=QUANTITY_CHOICES,
                            default="density", help="projected gas density (default), "
                            "mass-weighted temperature or line-of-sight velocity, or the dark "
                            "matter's projected density (dm_density)")
    map_figure.add_argument("--axis", choices=("x", "y", "z"), default="z",
                            help="line of sight (default z)")
    map_figure.add_argument("--width", type=float, default=None,
                            help="side of the field of view in internal length units "
                                 "(default: 99 %% of the gas mass, or the box)")
    map_figure.add_argument("--pixels", type=int, default=512, help="pixels per side (512)")
    map_figure.add_argument("--thickness", type=float, default=None,
                            help="periodic boxes: thickness of the projected slab about the "
                                 "box centre, in Mpc/h for comoving boxes (default: the whole "
                                 "box)")
    map_figure.add_argument("-o", "--output", required=True, help="PNG file")
    power_figure = figures.add_parser("power", help="P(k) of dark matter and gas at every "
                                                    "snapshot with linear theory")
    power_figure.add_argument("outdir", help="a comoving run's output directory")
    power_figure.add_argument("--mesh", type=int, default=None,
                              help="CIC mesh per side (default twice the particles per side)")
    power_figure.add_argument("-o", "--output", required=True, help="PNG file")
    mass_figure = figures.add_parser("massfunction", help="halo counts above M200c against "
                                                          "Tinker et al. 2008 and "
                                                          "Press-Schechter")
    mass_figure.add_argument("snapshot", help="a comoving snapshot")
    mass_figure.add_argument("-o", "--output", required=True, help="PNG file")
    for name, text in (("profiles", "density, temperature, v_r and entropy against radius "
                                    "at several times"),
                       ("energy", "energy components and the energy error against time "
                                  "and wall-clock time")):
        figure = figures.add_parser(name, help=text)
        figure.add_argument("outdir", help="a run's output directory")
        figure.add_argument("-o", "--output", required=True, help="PNG file")
    plot.set_defaults(handler=command_plot)

    movie = commands.add_parser("movie", help="animated GIF (or MP4 with ffmpeg) of a run's "
                                              "projected gas (or dark matter)")
    movie.add_argument("outdir", help="a run's output directory")
    movie.add_argument("-o", "--output", required=True, help="FILE.gif or FILE.mp4")
    movie.add_argument("--quantity", choices=QUANTITY_CHOICES,
                       default="density", help="projected quantity (default gas density)")
    movie.add_argument("--thickness", type=float, default=None,
                       help="periodic boxes: projected slab thickness (Mpc/h for comoving "
                            "boxes; default the whole box)")
    movie.add_argument("--axis", choices=("x", "y", "z"), default="z",
                       help="line of sight (default z)")
    movie.add_argument("--pixels", type=int, default=256, help="pixels per side (256)")
    movie.add_argument("--fps", type=float, default=10, help="frames per second (10)")
    movie.set_defaults(handler=command_movie)

    power = commands.add_parser("power", help="P(k) table of a comoving snapshot (dark "
                                              "matter, gas, all matter)")
    power.add_argument("snapshot")
    power.add_argument("--mesh", type=int, default=None,
                       help="CIC mesh per side (default twice the particles per side)")
    power.add_argument("-o", "--output", required=True, help="text table")
    power.set_defaults(handler=command_power)

    halos = commands.add_parser("halos", help="friends-of-friends halos with M200c of a "
                                              "comoving snapshot")
    halos.add_argument("snapshot")
    halos.add_argument("--linking-length", type=float, default=0.2,
                       help="b, in units of the mean dark-matter spacing (default 0.2)")
    halos.add_argument("--min-particles", type=int, default=20,
                       help="least dark-matter particles of a halo (default 20)")
    halos.add_argument("-o", "--output", required=True, help="text table")
    halos.set_defaults(handler=command_halos)

    accuracy = commands.add_parser(
        "accuracy", help="sweep a scene over resolution and accuracy parameters: error "
                         "against run time, CSV and plot")
    accuracy.add_argument("scene", help="evrard, sod, sedov, plummer, zeldovich, box, "
                                        "square, gresho or kelvin_helmholtz")
    accuracy.add_argument("--quick", action="store_true",
                          help="the small sweep of the test suite (under 2 minutes)")
    accuracy.add_argument("-o", "--output", default=".",
                          help="directory of accuracy_SCENE.csv and .png (default .)")
    accuracy.set_defaults(handler=command_accuracy)

    ic = commands.add_parser("ic", help="write the initial conditions of a scene")
    scenes = ic.add_subparsers(dest="scene", required=True)
    for name, module in SCENES.items():
        scene = scenes.add_parser(name, help=module.DESCRIPTION)
        module.add_arguments(scene)
        scene.add_argument("-o", "--output", required=True, help="IC file to write")
    ic.set_defaults(handler=command_ic)

    info = commands.add_parser("info", help="what a snapshot or IC file holds")
    info.add_argument("file")
    info.set_defaults(handler=command_info)

    parameters = commands.add_parser("parameters", help="list every run parameter")
    parameters.add_argument("--markdown", action="store_true",
                            help="as the Markdown of docs/parameters.md")
    parameters.set_defaults(handler=command_parameters)
    return parser


def main(argv=None):
    args = build_parser().parse_args(argv)

    def plain_warning(message, category, filename, lineno, file=None, line=None):
        # one line a user can read, not Python's source line of where it was raised
        print(f"galsph {args.command}: warning: {message}", file=sys.stderr)

    with warnings.catch_warnings():
        warnings.showwarning = plain_warning
        try:
            args.handler(args)
        except (ICError, ParameterError, RunError, FileNotFoundError) as error:
            print(f"galsph {args.command}: error: {error}", file=sys.stderr)
            return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
