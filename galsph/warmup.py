"""The first run after install: numba's kernels compiled in a helper process.

Purpose
-------
numba's freshly compiled parallel code can run slower than the same functions loaded from its
disk cache (numba issue #10617, "parallel=True code loaded from cache can be faster than
freshly compiled code"). Measured here on the README's Evrard run (2 cores): 112 s and 118 s
in processes that compiled their own kernels, 80 s in processes that loaded them (the gravity
walk 39 s against 22 s, the SPH passes 10-20 % slower), and the freshly compiled code's
results differ from the cached code's in the last bits (1e-11 of the energies). Every first
run after an install or an upgrade -- the README's first command -- would pay that for its
whole length, not just the ~30 s of compilation.

So ``galsph run`` first asks whether numba's cache holds the main kernels the run will use
(:func:`cold_kernels`); if not, a helper process (:func:`compile_in_helper`, ``python -m
galsph.warmup`` with the run's IC and parameters) builds the same simulation without outputs
and takes its first :data:`STEPS` steps, which compiles and caches those kernels; the run
itself then loads them. A kernel the helper's steps did not reach (e.g. one only a later,
partial step needs) is compiled by the run as before. ``galsph run --no-warmup`` skips it.
The Python API (``Simulation``) never starts a helper.

The cache check reads numba's cache index through its private API (``Dispatcher._cache``);
if that fails (another numba version), no helper is started.
"""

from __future__ import annotations

import argparse
import importlib
import os
import subprocess
import sys

#: Steps the helper takes (the first is a full step; the second reaches the partial-step
#: path of block time steps, e.g. the tree refit).
STEPS = 2
#: The kernels whose cache entries decide whether a run needs the helper, per stage name.
KERNELS = {
    "gravity": (("galsph.gravity.tree", "_walk_groups"),),
    "hydro": (("galsph.sph.density", "_density_groups"), ("galsph.sph.forces", "_force_groups")),
}


def cold_kernels(simulation) -> list:
    """Names (``module.function``) of the main kernels of ``simulation``'s stages that numba's
    disk cache does not hold for the current source (missing or stale index)."""
    cold = []
    try:
        for stage in simulation.stages:
            for module, function in KERNELS.get(stage.name, ()):
                dispatcher = getattr(importlib.import_module(module), function)
                if not dispatcher._cache._cache_file._load_index():
                    cold.append(f"{module}.{function}")
    except Exception:  # numba's private cache API changed: run as before, without a helper
        return []
    return cold


def helper_command(ic, parameter_file=None, overrides=(), reverse=False) -> list:
    """The helper's command line for a run of ``ic`` with these parameters (``reverse``: its
    stages in the opposite order, :func:`compile_in_helper`)."""
    command = [sys.executable, "-m", "galsph.warmup", str(ic)]
    if parameter_file:
        command += ["-p", str(parameter_file)]
    for override in overrides:
        command += ["-P", override]
    if reverse:
        command.append("--reverse")
    return command


def compile_in_helper(ic, parameter_file=None, overrides=()) -> bool:
    """Run the helper; True when it succeeded. A failing helper is not an error: the run then
    compiles its kernels itself and reports any problem of its inputs with its own messages.

    numba compiles on one core, so on a machine with more a second helper takes the same
    steps with the stages in the opposite order (e.g. the SPH passes before gravity): each
    process compiles what the other has not reached yet and loads from the cache what it has
    (numba writes its cache files atomically), and the first run's wait shrinks (measured in
    docs/performance.md). Only the first helper's outcome counts."""
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    second = None
    if (os.cpu_count() or 1) > 1:
        second = subprocess.Popen(helper_command(ic, parameter_file, overrides, reverse=True),
                                  **quiet)
    result = subprocess.run(helper_command(ic, parameter_file, overrides), **quiet)
    if second is not None:
        second.wait()
    return result.returncode == 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m galsph.warmup",
                                     description="compile and cache the numba kernels of a "
                                                 "run (its first steps, no outputs)")
    parser.add_argument("ic")
    parser.add_argument("-p", "--params", default=None)
    parser.add_argument("-P", "--set", action="append", default=[])
    parser.add_argument("--reverse", action="store_true",
                        help="compute the stages in the opposite order (the second helper)")
    args = parser.parse_args(argv)
    from galsph.simulation import Simulation

    simulation = Simulation.from_ic(args.ic, parameter_file=args.params, overrides=args.set,
                                    verbose=False)
    if args.reverse:
        simulation.stages.reverse()
    simulation.start()
    for _ in range(STEPS):
        if simulation.timeline.finished:
            break
        simulation.step()
    return 0


if __name__ == "__main__":
    sys.exit(main())
