"""Artificial-viscosity alpha: the Cullen & Dehnen switch's update rule, its parameters, and what
it does in a converging cold flow (the Noh inflow) compared with GADGET-2's fixed alpha."""

import numpy as np
import pytest

from galsph.io.snapshot import write_snapshot
from galsph.scenes import noh
from galsph.simulation import Simulation
from galsph.sph.viscosity import check_switch_parameters, update_alpha


def one_particle(alpha, div_old, div_new, elapsed, h=0.1, v_sig=1.0, c=0.2,
                 alpha_max=2.0, alpha_min=0.0, length=0.25):
    a = np.array([alpha], dtype=np.float64)
    update_alpha(a, np.array([0]), np.array([div_old]), np.array([div_new]),
                 np.array([elapsed]), np.array([h]), np.array([v_sig]), np.array([c]),
                 alpha_max, alpha_min, length)
    return a[0]


def test_alpha_jumps_to_the_local_value_in_a_steepening_compression():
    # d(div v)/dt = (-30 - -10) / 0.01 = -2000; S = h^2 2000 = 20; v = max(1, 0.4) = 1
    got = one_particle(0.1, -10.0, -30.0, 0.01)
    assert got == pytest.approx(2.0 * 20.0 / (1.0 + 20.0), rel=1e-12)


def test_alpha_decays_implicitly_towards_the_local_value():
    # no source (div v > 0): alpha_loc = 0, r = 0.25 v dt / h = 0.25 * 1 * 0.2 / 0.1 = 0.5
    assert one_particle(1.2, 5.0, 4.0, 0.2) == pytest.approx(1.2 / 1.5, rel=1e-12)
    # compression that is easing (d div v / dt > 0) is no source either
    assert one_particle(1.2, -5.0, -4.0, 0.2) == pytest.approx(1.2 / 1.5, rel=1e-12)
    # the signal velocity is at least 2 c: v_sig 0.1, c 0.5 -> v = 1, the same decay
    assert one_particle(1.2, 5.0, 4.0, 0.2, v_sig=0.1, c=0.5) == pytest.approx(0.8, rel=1e-12)


def test_first_pass_and_bounds():
    assert one_particle(0.7, -1.0, -50.0, 0.0) == 0.7        # no previous pass: unchanged
    assert one_particle(0.0, 5.0, 4.0, 0.2, alpha_min=0.1) == pytest.approx(0.1)
    assert one_particle(0.0, 0.0, -1e9, 1e-6, alpha_max=1.5) <= 1.5


@pytest.mark.parametrize("switch,alpha,amax,amin,length,key", [
    ("cullen", 0.8, 2.0, 0.0, 0.25, "viscosity_switch"),
    ("balsara", -0.1, 2.0, 0.0, 0.25, "viscosity_alpha"),
    ("cullen_dehnen", 0.8, 0.5, 1.0, 0.25, "viscosity_alpha_min"),
    ("cullen_dehnen", 0.8, 2.0, 0.0, 0.0, "viscosity_length")])
def test_bad_switch_parameters_are_named(switch, alpha, amax, amin, length, key):
    with pytest.raises(ValueError, match=key):
        check_switch_parameters(switch, alpha, amax, amin, length)


def noh_run(tmp_path, switch, resolution=16, time_end=0.3):
    made = noh.make_ic(resolution=resolution)
    path = tmp_path / f"noh_{switch}.hdf5"
    write_snapshot(path, made.particles, time=0.0, units=made.units, parameters=made.parameters,
                   physics=noh.PHYSICS, box_size=made.box_size)
    sim = Simulation.from_ic(path, output_dir=tmp_path / switch, verbose=False, overrides=[
        f"SPH:viscosity_switch:{switch}", f"TimeIntegration:time_end:{time_end!r}",
        f"Snapshots:delta_time:{time_end!r}"])
    return sim.run()


def test_switch_keeps_alpha_in_bounds_and_conserves_energy(tmp_path):
    """Noh inflow at low resolution: alpha moves (per particle, in [alpha_min, alpha_max]), the
    fixed-alpha run keeps 0.8 everywhere, and energy is conserved with either. (What the switch
    does to the post-shock state is checked at n = 48 by the slow test in test_hydro_scenes.)"""
    fixed = noh_run(tmp_path, "balsara")
    switched = noh_run(tmp_path, "cullen_dehnen")
    alpha = switched.particles.ViscosityAlpha
    assert np.all(np.isfinite(alpha)) and np.all((alpha >= 0.0) & (alpha <= 2.0))
    assert np.ptp(alpha) > 0.1  # it did respond to the flow
    assert np.all(fixed.particles.ViscosityAlpha == 0.8)
    assert fixed.energy_error < 1e-3 and switched.energy_error < 1e-3
    assert switched.stage("hydro").record()["viscosity"] == "signal_velocity_cullen_dehnen_balsara"
