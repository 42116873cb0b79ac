"""Benchmark the SPH density and force passes (DESIGN §5).

N ~ 1e5 gas particles on a perturbed cubic lattice (glass-like) in a periodic unit box, all
active. For each kernel at its default neighbour number: the density pass (h guesses 2 %
off, as after a drift) and the force pass (viscosity on), each the median (and the fastest)
of ``--repeat`` runs, in microseconds per particle per pass and in neighbour pairs per second
per core (pairs / wall time / threads); the first call (numba compile or cache load) is
reported separately. The last line is the headline figure with the machine's core count.
``--schemes density_entropy pressure_entropy`` times both SPH schemes (pressure-entropy: the
entropy-weighted sums in the density pass, A = 1 +- 10 %), ``--conduction off price2008
sphenix`` times the force pass without and with each artificial conduction (sphenix: alpha_D
uniform in [0, 1), viscosity alpha in [0, 2)), so their costs are measured side by side in one
run.

Usage: ``python scripts/bench_sph.py [--n-side 46] [--repeat 7] [--kernels cubic_spline ...]
[--schemes density_entropy ...] [--conduction off price2008 sphenix]``
"""

from __future__ import annotations

import argparse
import os
import time

import numba
import numpy as np

from galsph.sph import KERNELS, balsara_factor, compute_density, compute_hydro_forces
from galsph.tree import build_tree

GAMMA = 5.0 / 3.0


def glass_like_box(n_side, seed=1):
    """Perturbed lattice (10 % of the spacing, uniform) in the periodic unit box."""
    rng = np.random.default_rng(seed)
    g = (np.arange(n_side) + 0.5) / n_side
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    x += (rng.random(x.shape) - 0.5) * 0.2 / n_side
    x = np.mod(x, 1.0)
    v = 0.1 * rng.standard_normal(x.shape)
    return x, v, np.full(x.shape[0], 1.0 / x.shape[0])


def timed(function, repeat):
    """(first-call seconds, median and fastest seconds of ``repeat`` further calls, last
    result)."""
    t0 = time.perf_counter()
    result = function()
    first = time.perf_counter() - t0
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = function()
        times.append(time.perf_counter() - t0)
    return first, float(np.median(times)), float(np.min(times)), result


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--n-side", type=int, default=46, help="lattice side (46^3 = 97336)")
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--kernels", nargs="+", default=["cubic_spline", "wendland_c4"])
    parser.add_argument("--schemes", nargs="+", default=["density_entropy"],
                        choices=["density_entropy", "pressure_entropy"])
    parser.add_argument("--conduction", nargs="+", default=["off"],
                        choices=["off", "price2008", "sphenix"],
                        help="conduction in the force pass, each timed in turn (default off)")
    args = parser.parse_args()
    x, v, m = glass_like_box(args.n_side)
    n = x.shape[0]
    active = np.arange(n)
    rng = np.random.default_rng(2)
    t0 = time.perf_counter()
    tree = build_tree(x, m, 0.01)
    tree = build_tree(x, m, 0.01)
    t_tree = time.perf_counter() - t0
    cores = numba.get_num_threads()
    print(f"N = {n} gas, periodic unit box, perturbed lattice; numba threads = {cores}, "
          f"os.cpu_count = {os.cpu_count()}; tree build {t_tree / 2:.3f} s")
    entropy = 1.0 + 0.1 * (2.0 * rng.random(n) - 1.0)
    print(f"{'kernel':<14}{'scheme':<28}{'pass':<9}{'N_ngb':>6}{'first call s':>14}{'median s':>10}"
          f"{'fastest s':>11}{'us/particle':>13}{'pairs/part':>12}{'pairs/s/core':>14}")
    headline = None
    for name in args.kernels:
        for scheme in args.schemes:
            kernel = KERNELS[name]
            n_ngb = kernel.default_neighbours
            h0 = np.full(n, np.cbrt(3 * n_ngb / (4 * np.pi * n)))
            weights = entropy ** (1.0 / GAMMA) if scheme == "pressure_entropy" else None
            exact = compute_density(tree, x, v, m, h0, active, n, kernel.id, n_ngb, box_size=1.0)
            guess = exact.smoothing_length * (1 + 0.02 * rng.standard_normal(n))
            first_d, med_d, min_d, dens = timed(lambda: compute_density(
                tree, x, v, m, guess, active, n, kernel.id, n_ngb, box_size=1.0,
                weights=weights), args.repeat)
            extra = {}
            if weights is None:
                thermal = dens.density
            else:
                thermal = dens.weighted / weights
                extra = {"weighted_density": thermal, "weights": weights,
                         "weight_correction": dens.smoothing_length * dens.grad_h
                         * dens.weighted_dh / (3.0 * dens.density)}
            pressure = entropy * thermal**GAMMA
            c = np.sqrt(GAMMA * pressure / thermal)
            balsara = balsara_factor(dens.div_v, dens.curl_v, c, dens.smoothing_length)
            rate_d = dens.n_neighbours.sum() / med_d / cores
            print(f"{name:<14}{scheme:<28}{'density':<9}{n_ngb:>6.0f}{first_d:>14.2f}{med_d:>10.3f}"
                  f"{min_d:>11.3f}{1e6 * med_d / n:>13.2f}{dens.n_neighbours.mean():>12.1f}"
                  f"{rate_d:>14.2e}")
            for conduction in args.conduction:
                forces = dict(extra)
                if conduction != "off":
                    forces.update(conduction_alpha=1.0,
                                  internal_energy=pressure / ((GAMMA - 1.0) * thermal))
                if conduction == "sphenix":
                    forces.update(diffusion_alphas=rng.random(n),
                                  viscosity_alphas=2.0 * rng.random(n))
                first_f, med_f, min_f, hydro = timed(lambda: compute_hydro_forces(
                    tree, x, v, m, dens.smoothing_length, dens.density, dens.grad_h, pressure,
                    c, balsara, active, n, kernel.id, 0.8, GAMMA, box_size=1.0, **forces),
                    args.repeat)
                rate_f = hydro.pair_count / med_f / cores
                label = scheme + ("" if conduction == "off" else f" +{conduction}")
                print(f"{name:<14}{label:<28}{'force':<9}{n_ngb:>6.0f}{first_f:>14.2f}"
                      f"{med_f:>10.3f}{min_f:>11.3f}{1e6 * med_f / n:>13.2f}"
                      f"{hydro.pair_count / n:>12.1f}{rate_f:>14.2e}")
                if headline is None:
                    headline = (name, n_ngb, med_d, med_f, rate_d, rate_f)
    name, n_ngb, med_d, med_f, rate_d, rate_f = headline
    print(f"headline: {name} N_ngb={n_ngb:.0f}, N={n}, {cores} cores (median of {args.repeat}): "
          f"density {1e6 * med_d / n:.2f} us/particle ({rate_d:.2e} pairs/s/core), force "
          f"{1e6 * med_f / n:.2f} us/particle ({rate_f:.2e} pairs/s/core)")


if __name__ == "__main__":
    main()
