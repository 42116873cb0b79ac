"""Time-step limiter: neighbour bins by brute force, the limiter rule during a run, and what it
does for energy conservation in a point blast."""

import numpy as np

from galsph.integrate.limiter import LIMITER_LEVELS
from galsph.simulation import Simulation
from galsph.sph.limiter import min_neighbour_bin
from galsph.tree import build_tree


def brute_min_bin(x, h, bins, box=None):
    d = x[:, None, :] - x[None, :, :]
    if box is not None:
        d -= box * np.round(d / box)
    r2 = (d ** 2).sum(-1)
    neighbour = r2 < np.maximum(h[:, None], h[None, :]) ** 2
    return np.where(neighbour, bins[None, :], 10 ** 6).min(axis=1)


def test_min_neighbour_bin_matches_brute_force():
    rng = np.random.default_rng(5)
    n_gas, n_dm = 600, 200
    box = np.array([1.0, 0.8, 0.6])
    x = np.concatenate([rng.normal(0.5, 0.05, (300, 3)), rng.uniform(0, 1, (n_gas - 300 + n_dm, 3))])
    x %= box
    h = np.concatenate([rng.uniform(0.02, 0.06, 300), rng.uniform(0.05, 0.2, n_gas - 300)])
    bins = rng.integers(10, 20, n_gas)
    tree = build_tree(x, np.ones(len(x)), np.zeros(len(x)))
    for periodic in (None, box):
        got = min_neighbour_bin(tree, h, bins, n_gas, periodic)
        want = brute_min_bin(x[:n_gas], h, bins, periodic)
        assert np.array_equal(got, want)


def blast_simulation(limiter, n_side=16, time_end=0.02):
    """A point blast in cold gas: uniform periodic lattice, the 8 central particles hot."""
    from galsph.config import resolve_parameters
    from galsph.particles import GAS, Particles

    spacing = 1.0 / n_side
    grid = (np.stack(np.meshgrid(*(np.arange(n_side) + 0.5,) * 3, indexing="ij"), -1)
            .reshape(-1, 3) * spacing)
    mass = spacing ** 3
    u = np.full(len(grid), 1e-6)
    hot = np.argsort(np.linalg.norm(grid - 0.5, axis=1))[:8]
    u[hot] = 1.0 / (8 * mass)  # E = 1 in the 8 central particles, u_ambient 1e-6
    particles = Particles.from_arrays(grid, np.zeros_like(grid), mass,
                                      part_type=np.full(len(grid), GAS), InternalEnergy=u,
                                      SmoothingLength=np.full(len(grid), 2.3 * spacing))
    parameters = resolve_parameters(({
        "InternalUnitSystem": {"UnitLength_in_cgs": 1, "UnitMass_in_cgs": 1,
                               "UnitVelocity_in_cgs": 1},
        "PhysicalConstants": {"G": 1}, "InitialConditions": {"periodic": 1},
        "TimeIntegration": {"time_end": time_end, "dt_max": 0.01, "limiter": limiter},
        "Statistics": {"delta_time": time_end / 4}}, "test"))
    return Simulation(particles, parameters, box_size=np.ones(3), physics={"gravity": "off"},
                      verbose=False)


def test_limiter_keeps_neighbour_bins_within_two_levels_in_a_blast():
    sim = blast_simulation(limiter=1)
    sim.start()
    worst = 0
    while not sim.timeline.finished:
        sim.step()
        p, line = sim.particles, sim.timeline
        if line.finished:
            break
        smallest = min_neighbour_bin(sim.tree, p.SmoothingLength, line.time_bin[: p.n_gas],
                                     p.n_gas, sim.box_size)
        worst = max(worst, int(np.max(line.time_bin[: p.n_gas] - smallest)))
    woken = sim.timers.counts.get("limiter wake-ups", 0)
    energy_error = sim.energy_error
    print(f"limiter on: largest bin difference to a neighbour {worst}, wake-ups {woken}, "
          f"|dE/E| {energy_error:.2e}")
    assert worst <= LIMITER_LEVELS
    assert woken > 0  # the blast front really met sleeping cold particles


def test_restricted_targets_and_candidates_match_brute_force():
    rng = np.random.default_rng(8)
    n_gas = 500
    x = rng.uniform(0, 1, (n_gas, 3))
    h = rng.uniform(0.05, 0.15, n_gas)
    bins = rng.integers(10, 20, n_gas)
    tree = build_tree(x, np.ones(n_gas), np.zeros(n_gas))
    targets = np.sort(rng.choice(n_gas, 60, replace=False))
    candidates = rng.uniform(size=n_gas) < 0.2
    got = min_neighbour_bin(tree, h, bins, n_gas, targets=targets, candidates=candidates)
    masked = np.where(candidates, bins, 10 ** 6)
    d2 = ((x[:, None] - x[None]) ** 2).sum(-1)
    neighbour = d2 < np.maximum(h[:, None], h[None]) ** 2
    want = bins.copy()
    want[targets] = np.minimum(bins[targets],
                               np.where(neighbour, masked[None, :], 10 ** 6).min(1)[targets])
    assert np.array_equal(got, want)


def sedov_energy_error(tmp_path, limiter):
    """|dE/E| at t_end of the Sedov scene's blast at 12^3 to t = 0.04, with dt_max = t_end so that
    the cold ambient gas (Courant step ~0.2) sleeps through the run unless the limiter wakes it
    (dt_max is rounded down to a power-of-two fraction of the statistics interval, so that is
    t_end too)."""
    from galsph.io.snapshot import write_snapshot
    from galsph.scenes import sedov

    made = sedov.make_ic(resolution=12)
    path = tmp_path / "sedov.hdf5"
    write_snapshot(path, made.particles, time=0.0, units=made.units, parameters=made.parameters,
                   physics=sedov.PHYSICS, box_size=made.box_size)
    time_end = 16 * sedov.DT_MAX
    sim = Simulation.from_ic(path, output_dir=tmp_path / f"limiter_{limiter}", verbose=False,
                             overrides=[f"TimeIntegration:time_end:{time_end!r}",
                                        f"TimeIntegration:dt_max:{time_end!r}",
                                        f"Statistics:delta_time:{time_end!r}",
                                        f"Snapshots:delta_time:{time_end!r}",
                                        f"TimeIntegration:limiter:{limiter}"])
    sim.run()
    return sedov.compare(tmp_path / f"limiter_{limiter}")["energy_error_max"]


def test_limiter_conserves_energy_in_a_point_blast_where_its_absence_does_not(tmp_path):
    """The same small Sedov blast with the limiter on and off: without it the shell runs into
    particles asleep in long steps (Saitoh & Makino 2009), which then take their first kick
    from a pressure they have not seen, and energy is not conserved."""
    with_limiter = sedov_energy_error(tmp_path, 1)
    without = sedov_energy_error(tmp_path, 0)
    print(f"Sedov 12^3 to t = 0.04, dt_max 0.04: |dE/E| limiter on {with_limiter:.2e}, "
          f"off {without:.2e}")
    assert with_limiter < 1.6e-3  # measured 5.4e-4
    assert without > 1.6e-2  # measured 4.7e-2
    assert without > 10.0 * with_limiter  # measured 87 times worse
