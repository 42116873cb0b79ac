"""The extreme-gravity scenes: cold collapse, close encounter, heavy particle, density spread.

Each is run with its recommended parameters (``make_ic`` + ``write_snapshot``, as ``galsph ic``
does, then ``Simulation.from_ic``). The fast tests run a small, short version (about a second
each) through the stiff part and check energy conservation, that the block steps spread over
several bins, and that a deliberately bad ``TimeIntegration:dt_min`` stops the run with the
guard's message naming the particle. The full default runs are ``slow``.

Bounds: 2-3 times the measured value (seeded runs, so the measurement is reproducible; the margin
is for round-off and tree-order changes, not for a different scheme). Measured on the 2-core
machine (max |dE/E| over statistics.txt):

=================  =====================================  ===========  ======  =================
scene              short run (fast test)                  measured     bound   default run
=================  =====================================  ===========  ======  =================
cold_collapse      N = 500 to 1.2 t_ff (the bounce)       3.4e-3       1e-2    3.7e-3 -> 1e-2
close_encounter    N = 500 halo to 0.375 t_cross = 0.253  2.8e-3       7e-3    2.0e-3 -> 5e-3
heavy_particle     N = 500 halo to t_cross / 4            1.9e-3       5e-3    4.5e-3 -> 1e-2
density_spread     N = 500 to t = 0.05 (33 clump t_cr)    2.3e-3       6e-3    2.3e-3 -> 6e-3
=================  =====================================  ===========  ======  =================

(The default runs use the scenes' ``TimeIntegration: eta``: 0.025 / 4 for the cold collapse and
the density spread, 0.025 / 16 for the heavy particle, where the code's 0.025 loses 1.9e-2,
1.9e-2 and 0.14 of the energy; see the scene modules.)
"""

import argparse
import re

import numpy as np
import pytest

from galsph.config import default_parameters, merge_parameters
from galsph.integrate.timeline import TimestepError
from galsph.io.snapshot import write_snapshot
from galsph.scenes import SCENES, SceneIC
from galsph.scenes import close_encounter, cold_collapse, density_spread, heavy_particle
from galsph.analysis.profiles import read_timesteps
from galsph.scenes.plummer import half_mass_crossing_time
from galsph.simulation import Simulation
from galsph.units import UnitSystem

GRAVITY_SCENES = [cold_collapse, close_encounter, heavy_particle, density_spread]

SHORT = {  # scene: (make_ic options, time_end, energy bound, smallest bin spread)
    "cold_collapse": ({"n_particles": 500}, 1.25 * cold_collapse.free_fall_time(), 1e-2, 3),
    "close_encounter": ({"n_particles": 500}, 0.375 * half_mass_crossing_time(), 7e-3, 3),
    "heavy_particle": ({"n_particles": 500}, 0.25 * half_mass_crossing_time(), 5e-3, 5),
    "density_spread": ({"n_particles": 500}, 0.05, 6e-3, 6),
}

FULL = {  # scene: (energy bound, smallest bin spread)
    "cold_collapse": (1e-2, 4), "close_encounter": (5e-3, 3), "heavy_particle": (1e-2, 5),
    "density_spread": (6e-3, 7),
}

# scene: a dt_min of twice the smallest step of the short run (a step is the power-of-two bin
# at or below the one asked for, so someone asked for less than this). In the cold collapse and
# the encounter that is below what every particle asks for at the start: the guard fires mid-run,
# at the stiff moment. The heavy particle's neighbours and the clump ask for their shortest steps
# from the start: the guard fires at t = 0.
GUARD = {"cold_collapse": 2 * 5.423441e-4, "close_encounter": 2 * 6.579997e-4,
         "heavy_particle": 2 * 1.644999e-4, "density_spread": 2 * 3.90625e-05}
STIFF_FROM_START = ("heavy_particle", "density_spread")


def write_ic(scene, directory, **options):
    made = scene.make_ic(**options)
    path = directory / f"{scene.NAME}.hdf5"
    write_snapshot(path, made.particles, time=0.0, units=made.units, parameters=made.parameters,
                   physics=scene.PHYSICS, box_size=made.box_size)
    return path, made


def run_scene(scene, directory, overrides=(), **options):
    path, made = write_ic(scene, directory, **options)
    out = directory / "out"
    sim = Simulation.from_ic(path, output_dir=out, overrides=list(overrides), verbose=False)
    return sim, out, made


# --- interface ---

@pytest.mark.parametrize("scene", GRAVITY_SCENES)
def test_scene_interface_and_parameter_layer(scene):
    assert SCENES[scene.NAME] is scene
    assert isinstance(scene.DESCRIPTION, str) and "\n" not in scene.DESCRIPTION
    assert scene.PHYSICS == {"gravity": "isolated", "hydro": "off", "cosmology": "off"}
    parser = argparse.ArgumentParser()
    scene.add_arguments(parser)
    from_args = scene.make_ic_from_args(parser.parse_args(["-n", "300"]))
    made = scene.make_ic(n_particles=300)
    assert isinstance(from_args, SceneIC)
    np.testing.assert_array_equal(from_args.particles.Coordinates, made.particles.Coordinates)
    p = made.particles
    assert p.n_gas == 0 and p.n_dm == p.n and len(np.unique(p.ParticleIDs)) == p.n
    merged = merge_parameters(default_parameters(), made.parameters, scene.NAME)
    assert made.units == UnitSystem(1.0, 1.0, 1.0, 1.0) == UnitSystem.from_parameters(merged)
    assert merged["PhysicalConstants"]["G"] == 1.0
    assert merged["Gravity"]["softening_dm"] == pytest.approx(p.Softening[0])
    assert np.all(p.Softening == p.Softening[0])
    t = merged["TimeIntegration"]
    assert 0 < t["dt_max"] <= merged["Statistics"]["delta_time"] < t["time_end"]
    # the centre of mass at rest at the origin
    np.testing.assert_allclose(np.average(p.Coordinates, axis=0, weights=p.Masses), 0.0,
                               atol=1e-12)
    np.testing.assert_allclose(np.sum(p.Masses[:, None] * p.Velocities, axis=0), 0.0,
                               atol=1e-12)


def test_scene_setups():
    cold = cold_collapse.make_ic(n_particles=2000).particles
    assert np.all(cold.Velocities == 0) and cold.Masses.sum() == pytest.approx(1.0)
    assert np.max(np.linalg.norm(cold.Coordinates, axis=1)) < 1.0 + 0.01
    assert cold_collapse.free_fall_time() == pytest.approx(np.pi / 2 / np.sqrt(2))

    enc = close_encounter.make_ic(n_particles=300).particles
    perturbers = np.isin(enc.ParticleIDs, [301, 302])
    assert np.all(enc.Masses[perturbers] == close_encounter.DEFAULT_PERTURBER_MASS)
    impact = abs(np.diff(enc.Coordinates[perturbers, 1])[0])
    assert impact == pytest.approx(0.1 * close_encounter.DEFAULT_SOFTENING)
    relative = abs(np.diff(enc.Velocities[perturbers, 0])[0])
    assert relative == pytest.approx(5.0 * close_encounter.central_dispersion())

    heavy = heavy_particle.make_ic(n_particles=300).particles
    i = np.argmax(heavy.Masses)
    assert heavy.ParticleIDs[i] == 301 and heavy.Masses[i] / heavy.Masses[0] == pytest.approx(1e4)
    assert np.all(heavy.Coordinates[i] == 0) and np.all(heavy.Velocities[i] == 0)

    parts = density_spread.components()
    contrast = density_spread.central_density(parts["mass_clump"], parts["scale_clump"]) / \
        density_spread.central_density(parts["mass_diffuse"], parts["scale_diffuse"])
    assert contrast == pytest.approx(1e6)
    assert parts["scale_clump"] == pytest.approx(0.1 ** (1 / 3) * 0.01)
    spread = density_spread.make_ic().particles
    assert np.all(spread.Masses == spread.Masses[0])
    clump = spread.ParticleIDs > parts["n_diffuse"]
    assert np.count_nonzero(clump) == parts["n_clump"] == 182
    assert np.median(np.linalg.norm(spread.Coordinates[clump], axis=1)) < 0.02


# --- short runs through the stiff part ---

@pytest.mark.parametrize("scene", GRAVITY_SCENES)
def test_short_run_conserves_energy_and_spreads_the_bins(scene, tmp_path):
    options, time_end, bound, spread = SHORT[scene.NAME]
    sim, out, _ = run_scene(scene, tmp_path, [f"TimeIntegration:time_end:{time_end!r}"],
                            **options)
    sim.run()
    assert sim.time == pytest.approx(time_end)
    result = scene.compare(out)
    assert result["energy_error_max"] < bound  # measured: the docstring's table
    assert result["bin_spread_max"] >= spread  # measured 3, 4, 6, 8
    steps = read_timesteps(out)
    assert result["steps"] == sim.step_count == int(steps["step"][-1])
    assert result["dt_smallest"] == pytest.approx(steps["dt"][steps["dt"] > 0].min())


@pytest.mark.parametrize("scene", GRAVITY_SCENES)
def test_dt_min_too_high_stops_with_the_particle_named(scene, tmp_path):
    options, time_end, _, _ = SHORT[scene.NAME]
    dt_min = GUARD[scene.NAME]
    sim, out, made = run_scene(scene, tmp_path, [f"TimeIntegration:time_end:{time_end!r}",
                                                 f"TimeIntegration:dt_min:{dt_min!r}"],
                               **options)
    with pytest.raises(TimestepError) as caught:
        sim.run()
    message = str(caught.value)
    match = re.search(r"time step underflow at t = (\S+): particle\(s\) with ID ([\d, ]+) ask "
                      r"for dt = .*below dt_min = ", message)
    assert match, message
    assert f"below dt_min = {dt_min:.3g}" in message
    ids = np.array([int(i) for i in match.group(2).split(",")])
    p = made.particles
    assert np.all((1 <= ids) & (ids <= p.n))
    if scene.NAME in STIFF_FROM_START:
        assert float(match.group(1)) == 0.0
    if scene is density_spread:
        # the clump's particles
        assert np.all(ids > density_spread.components(500)["n_diffuse"]), message
    elif scene is heavy_particle:
        # halo particles close to the heavy particle (ID N + 1, at the origin)
        named = p.Coordinates[np.isin(p.ParticleIDs, ids)]
        assert np.all(ids <= 500) and np.all(np.linalg.norm(named, axis=1) < 0.1), message
    else:
        # the stiff moment comes mid-run: the last good state is saved and named
        assert float(match.group(1)) > 0
        assert (out / "snapshot_last_good.hdf5").exists()
        assert "snapshot_last_good.hdf5" in message


def test_close_encounter_steps_shrink_at_the_encounter(tmp_path):
    options, time_end, _, _ = SHORT["close_encounter"]
    sim, out, _ = run_scene(close_encounter, tmp_path,
                            [f"TimeIntegration:time_end:{time_end!r}"], **options)
    sim.run()
    steps = read_timesteps(out)
    spread = steps["bin_max"] - steps["bin_min"]
    t_enc = close_encounter.encounter_time()
    near = np.abs(steps["time"] - t_enc) < 0.3 * t_enc
    assert spread[near].max() >= 3 > spread[steps["time"] < 0.3 * t_enc].max()


# --- the full default runs (slow) ---

@pytest.mark.slow
@pytest.mark.parametrize("scene", GRAVITY_SCENES)
def test_default_run_conserves_energy_to_the_stated_bound(scene, tmp_path):
    bound, spread = FULL[scene.NAME]
    sim, out, _ = run_scene(scene, tmp_path)
    sim.run()
    result = scene.compare(out)
    assert result["run_time_end"] == pytest.approx(sim.time_end, rel=1e-9)
    assert result["energy_error_max"] < bound  # measured: the docstring's table
    assert result["bin_spread_max"] >= spread
    # measured at the defaults (the scene docstrings): collapse at 1.019 t_ff, the heavy
    # particle moves by 0.006, the clump's half-mass radius changes by 3.5 %
    if scene is cold_collapse:
        assert abs(result["collapse_time_ratio"] - 1.0) < 0.05
    if scene is heavy_particle:
        assert result["heavy_displacement"] < 0.018
    if scene is density_spread:
        assert abs(result["clump_radius_ratio"] - 1.0) < 0.105
