"""The 1D Lagrangian Evrard-collapse reference solver and its shipped data files.

Ladder: initial state (exact discrete energies) -> conservation (energy, mass) -> convergence
between resolutions -> the shipped files (format, and agreement with a fresh low-resolution run)
-> loose physical sanity of the bounce. Every default test runs at 100-400 shells (the whole file
takes a few seconds once numba's cache is warm); the comparison at 3200 shells is ``slow``.

Measured with the shipped settings (courant 0.25, viscosity 2.0 / 0.25, "radius" spacing):
max |dE/E0| to t = 3 is 7.5e-7 at 200 shells and 9e-10 at 6400; the E_thermal maximum is
1.7258 at t = 1.0659 (200 shells), 1.7436 at 1.0656 (400), 1.7618 at 1.06535 (6400).
"""

import numpy as np
import pytest

from galsph.references.evrard1d import (ENERGY_COLUMNS, PROFILE_COLUMNS, energy_maxima,
                                        log_density_difference, solve_evrard)
from galsph.references.evrard1d_files import load_reference, write_reference

ALL_PROFILE_TIMES = (0.5, 0.8, 1.0, 2.0, 3.0)


@pytest.fixture(scope="module")
def run_200():
    return solve_evrard(n_shells=200, t_end=3.0, profile_times=(0.8, 3.0))


@pytest.fixture(scope="module")
def run_400():
    return solve_evrard(n_shells=400, t_end=3.0, profile_times=(0.8,))


def test_initial_energies_are_the_discrete_values():
    # E_potential = -sum G M_i m_i / r_i on the equal-thickness grid is -2/3 + 1/(6 N^2)
    # exactly (module docstring); E_thermal = u0 * M exactly; at rest.
    for n in (50, 200):
        energy = solve_evrard(n_shells=n, t_end=0.01, profile_times=()).energy
        assert energy["time"][0] == 0.0
        assert energy["E_kin"][0] == 0.0
        assert energy["E_thermal"][0] == pytest.approx(0.05, rel=1e-14)
        assert energy["E_potential"][0] == pytest.approx(-2.0 / 3.0 + 1.0 / (6.0 * n * n),
                                                         rel=1e-13)
    # equal-mass shells: node quadrature of -int sqrt(M) dM, error ~ 0.2 N^-1.5
    energy = solve_evrard(n_shells=400, t_end=0.01, profile_times=(),
                          spacing="mass").energy
    assert abs(energy["E_potential"][0] + 2.0 / 3.0) < 400 ** -1.5


def test_total_energy_conserved_to_t3(run_200):
    energy = run_200.energy
    assert energy["time"][-1] == pytest.approx(3.0, abs=1e-12)
    assert energy["time"].shape == (301,)
    drift = np.abs(energy["E_total"] - energy["E_total"][0]) / abs(energy["E_total"][0])
    assert drift.max() < 1e-5  # measured 7.5e-7 at 200 shells


def test_mass_conserved(run_200):
    state = run_200.final_state
    profile = run_200.profiles[3.0]
    volume = 4.0 * np.pi / 3.0 * np.diff(state["r"] ** 3)
    assert np.sum(profile["rho"] * volume) == pytest.approx(1.0, rel=1e-12)
    assert np.sum(state["shell_mass"]) == pytest.approx(1.0, rel=1e-14)
    assert np.all(np.diff(profile["mass"]) > 0)
    assert np.all(np.diff(state["r"]) > 0)  # no shell crossing
    assert state["r"][0] == 0.0 and state["v"][0] == 0.0  # reflecting centre


def test_converges_between_resolutions():
    runs = [solve_evrard(n_shells=n, t_end=1.5, profile_times=(0.8,)) for n in (100, 200, 400)]
    maxima = [energy_maxima(run.energy) for run in runs]
    value_steps = [abs(b["E_thermal"]["value"] - a["E_thermal"]["value"])
                   for a, b in zip(maxima[:-1], maxima[1:])]
    density_steps = [log_density_difference(a.profiles[0.8], b.profiles[0.8])
                     for a, b in zip(runs[:-1], runs[1:])]
    assert value_steps[1] < 0.75 * value_steps[0]  # first order: measured ratio 0.56
    assert density_steps[1] < 0.75 * density_steps[0]  # measured 0.59
    for a, b in zip(maxima[:-1], maxima[1:]):
        assert abs(b["E_thermal"]["time"] - a["E_thermal"]["time"]) < 0.02  # measured < 1e-3
        assert abs(b["E_kin"]["time"] - a["E_kin"]["time"]) < 0.02


def test_bounce_sanity(run_200):
    # Loose physical bounds (time in units of sqrt(R^3 / G M)): the outermost shell would reach
    # the centre in cold free fall at t = pi / (2 sqrt 2) = 1.11; the kinetic energy peaks
    # before the thermal energy as the infall is shocked; the gas virialises by t = 3
    # (E_total = -0.6167, so 2 E_thermal + E_kin-ish ~ -E_potential).
    maxima = energy_maxima(run_200.energy)
    assert maxima["E_kin"]["time"] < maxima["E_thermal"]["time"]
    assert 0.7 < maxima["E_kin"]["time"] < 1.0 and 0.35 < maxima["E_kin"]["value"] < 0.6
    assert 0.9 < maxima["E_thermal"]["time"] < 1.2 and 1.4 < maxima["E_thermal"]["value"] < 2.0
    energy = run_200.energy
    virial_ratio = (2 * (energy["E_kin"][-1] + energy["E_thermal"][-1])
                    / abs(energy["E_potential"][-1]))
    assert 0.8 < virial_ratio < 1.4


def test_shipped_files_load():
    energy, profiles = load_reference()
    assert set(ENERGY_COLUMNS) <= set(energy)
    assert energy["time"][0] == 0.0 and energy["time"][-1] == pytest.approx(3.0)
    assert np.all(np.diff(energy["time"]) > 0)
    assert energy["E_potential"][0] == pytest.approx(-2.0 / 3.0, abs=1e-7)
    assert energy["E_thermal"][0] == pytest.approx(0.05, rel=1e-9)
    drift = np.abs(energy["E_total"] - energy["E_total"][0]) / abs(energy["E_total"][0])
    assert drift.max() < 1e-6
    assert 0.8 in profiles
    for profile in profiles.values():
        assert set(PROFILE_COLUMNS) <= set(profile)
        assert np.all(np.diff(profile["r"]) > 0) and np.all(profile["rho"] > 0)


def test_shipped_reference_agrees_with_fresh_low_resolution_run(run_400):
    # The 400-shell run differs from the 6400-shell reference by its first-order error:
    # measured max |dE| 0.038 (at the steep thermal peak), 0.018 in the E_thermal maximum,
    # 8e-4 in its time and 8.2e-3 dex in the t = 0.8 density.
    energy, profiles = load_reference()
    fresh = run_400.energy
    assert np.allclose(fresh["time"], energy["time"], atol=1e-9)
    for name in ("E_kin", "E_thermal", "E_potential"):
        assert np.max(np.abs(fresh[name] - energy[name])) < 0.06
    shipped, computed = energy_maxima(energy), energy_maxima(fresh)
    for name in ("E_kin", "E_thermal"):
        assert abs(shipped[name]["time"] - computed[name]["time"]) < 0.005
        assert abs(shipped[name]["value"] - computed[name]["value"]) < 0.03
    assert log_density_difference(run_400.profiles[0.8], profiles[0.8]) < 0.015


def test_write_load_roundtrip(tmp_path):
    solution = solve_evrard(n_shells=60, t_end=0.2, profile_times=(0.1, 0.2),
                            energy_interval=0.05)
    written = write_reference(solution, tmp_path, max_profile_rows=25)
    assert [path.name for path in written] == ["evrard1d_energy.txt",
                                               "evrard1d_profiles_t0.10.txt",
                                               "evrard1d_profiles_t0.20.txt"]
    header = written[0].read_text().splitlines()[:10]
    assert any("n_shells=60" in line for line in header)
    assert any("scripts/make_evrard_reference.py" in line for line in header)
    energy, profiles = load_reference(tmp_path)
    for name in ENERGY_COLUMNS:
        np.testing.assert_allclose(energy[name], solution.energy[name], rtol=1e-9, atol=1e-14)
    assert sorted(profiles) == [0.1, 0.2]
    loaded = profiles[0.2]
    assert 20 <= loaded["r"].shape[0] <= 25
    assert loaded["r"][-1] == pytest.approx(solution.profiles[0.2]["r"][-1], rel=1e-7)


def test_energy_maxima_finds_a_parabola_vertex():
    time = np.linspace(0.0, 2.0, 201)
    energy = {"time": time, "E_kin": 0.7 - 3.0 * (time - 0.6234) ** 2,
              "E_thermal": 1.2 - 5.0 * (time - 0.8711) ** 2}
    maxima = energy_maxima(energy)
    assert maxima["E_kin"]["time"] == pytest.approx(0.6234, abs=1e-9)
    assert maxima["E_kin"]["value"] == pytest.approx(0.7, abs=1e-9)
    assert maxima["E_thermal"]["time"] == pytest.approx(0.8711, abs=1e-9)
    assert maxima["E_thermal"]["value"] == pytest.approx(1.2, abs=1e-9)


@pytest.mark.parametrize("keywords, named", [({"spacing": "log"}, "spacing"),
                                             ({"n_shells": 3}, "n_shells"),
                                             ({"courant": 0.9}, "courant"),
                                             ({"profile_times": (4.0,)}, "profile_times"),
                                             ({"gamma": 1.0}, "gamma")])
def test_bad_parameters_are_named(keywords, named):
    with pytest.raises(ValueError, match=named):
        solve_evrard(**{"n_shells": 20, "t_end": 0.1, "profile_times": (), **keywords})


@pytest.mark.slow
def test_shipped_reference_agrees_at_half_its_resolution():
    # 3200 shells (~20 s) against the shipped 6400: the convergence the script reports.
    energy, profiles = load_reference()
    fresh = solve_evrard(n_shells=3200, profile_times=ALL_PROFILE_TIMES)
    shipped, computed = energy_maxima(energy), energy_maxima(fresh.energy)
    for name in ("E_kin", "E_thermal"):
        assert abs(shipped[name]["time"] - computed[name]["time"]) < 1e-3  # measured 1.2e-4
        assert abs(shipped[name]["value"] - computed[name]["value"]) < 3e-3  # measured 1.3e-3
    for profile_time in ALL_PROFILE_TIMES:
        assert log_density_difference(fresh.profiles[profile_time],
                                      profiles[profile_time]) < 2e-3  # measured <= 6e-4
