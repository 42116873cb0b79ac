"""A small-amplitude sound wave in a periodic tube travels at the sound speed (hydro only).

Kernel choice: on a perfect cubic lattice the cubic spline's zeroth-order (E0) error makes the
restoring force of a long wave depend on h/spacing: measured -8 % (48 neighbours) to +6 % (64),
i.e. a sound speed off by up to 4 %. Wendland C4 with its 200 neighbours is within 0.4 %, so
this test (a statement about the scheme, not about lattice noise) uses it.
"""

import numpy as np
import pytest

import galsph.gravity.stage
from galsph.config import resolve_parameters
from galsph.particles import GAS, Particles
from galsph.simulation import Simulation

GAMMA = 5.0 / 3.0


def sound_wave_particles(n_along=64, n_across=10, amplitude=1e-3, length=1.0):
    """A cubic lattice in a (1 x 10/64 x 10/64) box with a travelling wave of one wavelength.

    Density rho0 (1 + d sin kx) by displacing the lattice by (d / k) cos(k x0); velocity
    c d sin(kx); u perturbed adiabatically. rho0 = 1, P0 = 3/5 so that c = 1.
    """
    spacing = length / n_along
    box = np.array([length, n_across * spacing, n_across * spacing])
    grid = np.stack(np.meshgrid(*(np.arange(n) + 0.5 for n in (n_along, n_across, n_across)),
                                indexing="ij"), axis=-1).reshape(-1, 3) * spacing
    k = 2 * np.pi / length
    x0 = grid[:, 0].copy()
    grid[:, 0] = x0 + amplitude / k * np.cos(k * x0)
    phase = np.sin(k * grid[:, 0])
    velocities = np.zeros_like(grid)
    velocities[:, 0] = 1.0 * amplitude * phase
    u0 = 0.6 / ((GAMMA - 1) * 1.0)
    particles = Particles.from_arrays(
        grid, velocities, np.full(len(grid), spacing ** 3), part_type=np.full(len(grid), GAS),
        InternalEnergy=u0 * (1 + (GAMMA - 1) * amplitude * phase),
        SmoothingLength=np.full(len(grid), 3.7 * spacing))
    return particles, box, k


def velocity_phase(sim, k):
    """Phase of the sin(kx) Fourier component of v_x."""
    p = sim.particles
    coefficient = np.sum(p.Masses * p.Velocities[:, 0] * np.exp(-1j * k * p.Coordinates[:, 0]))
    return np.angle(coefficient)


def run_wave(monkeypatch, viscosity_alpha, n_along, n_across, time_end):
    """The wave's speed over the sound speed, less 1, and the largest change of the total energy
    over the wave's energy, from the synchronisation points of a hydro-only run."""
    def no_gravity(*args, **kwargs):
        raise AssertionError("a hydro-only run must not call the gravity walk")

    monkeypatch.setattr(galsph.gravity.stage, "tree_gravity", no_gravity)
    particles, box, k = sound_wave_particles(n_along=n_along, n_across=n_across)
    parameters = resolve_parameters(({
        "InternalUnitSystem": {"UnitLength_in_cgs": 1, "UnitMass_in_cgs": 1,
                               "UnitVelocity_in_cgs": 1},
        "PhysicalConstants": {"G": 1},
        "InitialConditions": {"periodic": 1},
        "TimeIntegration": {"time_end": time_end, "dt_max": 0.01},
        "Statistics": {"delta_time": time_end / 10},
        "SPH": {"gamma": GAMMA, "kernel": "wendland_c4", "viscosity_alpha": viscosity_alpha}},
        "test"))
    sim = Simulation(particles, parameters, box_size=box, physics={"gravity": "off"},
                     verbose=False)
    assert [stage.name for stage in sim.stages] == ["hydro"]
    sim.start()
    p = sim.particles
    pressure = p.Entropy * p.Density ** GAMMA
    sound_speed = np.sqrt(GAMMA * pressure.mean() / p.Density.mean())
    times, phases = [sim.time], [velocity_phase(sim, k)]
    energies = [sim.energy()["E_total"]]
    wave_energy = 2 * sim.energy()["E_kin"]  # kinetic + the same again in compression
    while not sim.timeline.finished:
        sim.step()
        if sim.timeline.ti_current == 0 or sim.timeline.finished:  # a synchronisation point
            times.append(sim.time)
            phases.append(velocity_phase(sim, k))
            energies.append(sim.energy()["E_total"])
    assert sim.stage("hydro").calls > 0
    # v ~ sin(kx - wt): the Fourier phase falls by w t
    omega = -np.polyfit(times, np.unwrap(phases), 1)[0]
    speed_error = omega / k / sound_speed - 1.0
    energy_change = np.max(np.abs(np.array(energies) - energies[0])) / wave_energy
    print(f"alpha {viscosity_alpha}, {n_along} per wavelength to t = {time_end}: sound speed "
          f"{speed_error:+.2e} off; max |dE| / E_wave = {energy_change:.2e}")
    return speed_error, energy_change


def test_sound_wave_travels_at_the_sound_speed_short(monkeypatch):
    """The default run's version: 32 particles per wavelength (8 across), half a period, no
    viscosity (a smooth adiabatic flow, so the total energy is conserved). Measured: speed
    -3.6e-3 (the C4 lattice's dispersion at this h / wavelength; -2.7e-4 at 64), energy change
    1.9e-4 of the wave's energy."""
    speed_error, energy_change = run_wave(monkeypatch, 0.0, 32, 8, 0.5)
    assert abs(speed_error) < 0.011
    assert energy_change < 6e-4


@pytest.mark.slow
@pytest.mark.parametrize("viscosity_alpha", [0.8, 0.0])
def test_sound_wave_travels_at_the_sound_speed(monkeypatch, viscosity_alpha):
    """64 per wavelength over one period, with the default viscosity and without (total energy
    is conserved either way: viscosity only turns kinetic into thermal energy). Measured:
    speed -3.8e-4 and -2.7e-4, energy change 1.6e-4 and 4.9e-5 of the wave's energy (~25 s
    each on an idle 2-core machine)."""
    speed_error, energy_change = run_wave(monkeypatch, viscosity_alpha, 64, 10, 1.0)
    assert abs(speed_error) < 1e-3
    assert energy_change < (5e-4 if viscosity_alpha else 1.5e-4)
