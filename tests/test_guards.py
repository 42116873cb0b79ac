"""Run guards: a NaN mid-run stops the run with the particle named and a readable last state;
bad gas ICs fail with a clear message; each run builds only the stages its physics needs."""

import numpy as np
import pytest

import galsph.sph.stage
from galsph.config import ParameterError
from galsph.errors import RunError
from galsph.io.ic import read_ic
from galsph.io.snapshot import write_snapshot
from galsph.scenes import evrard, plummer, write_scene_ic
from galsph.simulation import Simulation


def write_scene(scene, path, **kwargs):
    write_scene_ic(scene, scene.make_ic(**kwargs), path)
    return path


def test_nan_mid_run_names_the_particle_and_keeps_the_last_good_state(tmp_path, monkeypatch):
    ic = write_scene(evrard, tmp_path / "evrard.hdf5", n_particles=1000)
    original = galsph.sph.stage.HydroStage.compute
    calls = {"n": 0}

    def poisoned(self, particles, tree, active, time, timers):
        original(self, particles, tree, active, time, timers)
        calls["n"] += 1
        if calls["n"] == 6:
            particles.HydroAcceleration[active[3]] = np.nan

    monkeypatch.setattr(galsph.sph.stage.HydroStage, "compute", poisoned)
    out = tmp_path / "out"
    sim = Simulation.from_ic(ic, output_dir=out, verbose=False,
                             overrides=["TimeIntegration:time_end:0.2"])
    with pytest.raises(RunError) as caught:
        sim.run()
    message = str(caught.value)
    assert "Acceleration" in message and "particle ID" in message and "step 5" in message
    last_good = read_ic(out / "snapshot_last_good.hdf5")
    assert np.all(np.isfinite(last_good.particles.Acceleration))
    assert (out / "restart" / "restart.hdf5").exists()


def test_energy_alarm_stops_the_run(tmp_path):
    ic = write_scene(plummer, tmp_path / "plummer.hdf5", n_particles=300)
    sim = Simulation.from_ic(ic, output_dir=tmp_path / "out", verbose=False,
                             overrides=["TimeIntegration:time_end:0.5",
                                        "Statistics:energy_error_alarm:1e-12"])
    with pytest.raises(RunError, match="energy_error_alarm"):
        sim.run()


@pytest.mark.parametrize("problem", ["zero_u", "coincident"])
def test_bad_gas_initial_conditions_are_named(tmp_path, problem):
    made = evrard.make_ic(n_particles=1000)
    p = made.particles
    if problem == "zero_u":
        p.InternalEnergy[7] = 0.0
    else:
        p.Coordinates[9] = p.Coordinates[4]
    path = tmp_path / "bad.hdf5"
    write_snapshot(path, p, time=0.0, units=made.units, parameters=made.parameters,
                   physics=evrard.PHYSICS)
    with pytest.raises(ParameterError) as caught:
        Simulation.from_ic(path, verbose=False)
    ids = [str(int(p.ParticleIDs[i])) for i in ((7,) if problem == "zero_u" else (4, 9))]
    assert all(f"ID {i}" in str(caught.value) or f" {i} " in str(caught.value) for i in ids)


def test_nbody_run_never_calls_sph_and_builds_no_gas_fields(tmp_path, monkeypatch):
    def forbidden(*args, **kwargs):
        raise AssertionError("an N-body run must not call the SPH driver")

    monkeypatch.setattr(galsph.sph.stage.HydroStage, "compute", forbidden)
    ic = write_scene(plummer, tmp_path / "plummer.hdf5", n_particles=300)
    sim = Simulation.from_ic(ic, verbose=False, overrides=["TimeIntegration:time_end:0.05"])
    sim.run()
    assert [stage.name for stage in sim.stages] == ["gravity"]
    assert sim.particles.gas_field_names == () and not hasattr(sim.particles, "Density")
    assert "sph" not in " ".join(sim.timers.seconds)


@pytest.mark.parametrize("bad, positive", [(np.nan, False), (np.inf, False), (-np.inf, False),
                                           (0.0, True), (-1.0, True)])
def test_fast_guard_pass_finds_every_kind_of_bad_value(bad, positive):
    from galsph.integrate.guards import _all_good, _bad_rows
    values = np.ones((1001, 3))
    assert _all_good(values, positive, 8)
    values[777, 1] = bad
    # the fast pass sees it, and the exact pass then names the row
    assert not _all_good(values, positive, 8)
    assert _bad_rows(values, positive, 8) == (777, 1)
    if not positive:
        values[777, 1] = 0.0  # zero is fine where only finiteness is asked
        assert _all_good(values, positive, 8)
