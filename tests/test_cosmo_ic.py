"""IC conventions of comoving runs (galsph.io.cosmo_ic): h-factors, GADGET's sqrt(a) velocities,
the internal p = a² dx/dt, and the cosmology of a GADGET-format header."""

import h5py
import numpy as np
import pytest

from galsph.config import resolve_parameters
from galsph.cosmology import Cosmology
from galsph.io.cosmo_ic import (cleaned_ic_fields, cosmology_from_header,
                                gadget_from_peculiar_velocity, h_factor_exponent,
                                h_free_fields, h_scaled_fields, momentum_from_peculiar_velocity,
                                peculiar_from_gadget_velocity, peculiar_velocity_from_momentum)

H = 0.7
A = 0.04  # scale factor of the synthetic IC (z = 24)
GAMMA = 5.0 / 3.0


def gadget_particles():
    """Three gas particles as a GADGET-format IC holds them (h-units, u = sqrt(a) dx/dt).

    h-free (h = 0.7) they are at (10, 20, 30), (1, 0, 0.1), (5, 5, 5) in a box of 100, of
    masses 1, 2, 3, density 0.5 and peculiar velocity (100, -50, 0), in internal units.
    """
    return {
        "Coordinates": np.array([[7.0, 14.0, 21.0], [0.7, 0.0, 0.07], [3.5, 3.5, 3.5]]),
        "Velocities": np.array([[100.0, -50.0, 0.0]] * 3) / np.sqrt(A),
        "Masses": np.array([0.7, 1.4, 2.1]),
        "SmoothingLength": np.array([0.07, 0.14, 0.21]),
        "InternalEnergy": np.array([10.0, 20.0, 30.0]),
        "Density": np.full(3, 0.5 / H ** 2),
        "ParticleIDs": np.array([1, 2, 3], dtype=np.uint64),
        "BoxSize": np.array(70.0),
    }


def test_h_exponents_follow_swifts_rule():
    """Minus the sum of mass, length and time exponents (SWIFT src/units.c)."""
    expected = {"Coordinates": -1, "SmoothingLength": -1, "Softening": -1, "BoxSize": -1,
                "Masses": -1, "Velocities": 0, "InternalEnergy": 0, "Potential": 0,
                "Density": 2, "Acceleration": 1, "ParticleIDs": 0}
    assert {name: h_factor_exponent(name) for name in expected} == expected
    # A = P / rho^gamma = (gamma - 1) u rho^(1 - gamma): u has no h, rho h^2
    assert h_factor_exponent("Entropy", GAMMA) == pytest.approx(2 * (1 - GAMMA), abs=1e-15)
    with pytest.raises(KeyError, match="Temperature"):
        h_factor_exponent("Temperature")


def test_h_free_fields_known_numbers_and_round_trip():
    fields = gadget_particles()
    before = {name: values.copy() for name, values in fields.items()}
    free = h_free_fields(fields, H)
    np.testing.assert_allclose(free["Coordinates"], [[10, 20, 30], [1, 0, 0.1], [5, 5, 5]],
                               rtol=1e-15)
    np.testing.assert_allclose(free["Masses"], [1, 2, 3], rtol=1e-15)
    np.testing.assert_allclose(free["SmoothingLength"], [0.1, 0.2, 0.3], rtol=1e-15)
    np.testing.assert_allclose(free["Density"], 0.5, rtol=1e-15)
    assert free["BoxSize"] == pytest.approx(100.0, rel=1e-15)
    # no h in velocities and specific energies
    np.testing.assert_array_equal(free["Velocities"], fields["Velocities"])
    np.testing.assert_array_equal(free["InternalEnergy"], fields["InternalEnergy"])
    assert free["ParticleIDs"].dtype == np.uint64
    np.testing.assert_array_equal(free["ParticleIDs"], [1, 2, 3])
    # the input is untouched, and the inverse restores it (measured 2.2e-16)
    for name, values in before.items():
        np.testing.assert_array_equal(fields[name], values)
    back = h_scaled_fields(free, H)
    for name, values in before.items():
        np.testing.assert_allclose(back[name], values, rtol=4e-16, atol=0)


def test_h_free_density_is_mass_over_volume():
    """The exponents are dimensionally consistent: rho = m / L^3 and A = (gamma-1) u rho^(1-gamma)
    hold before and after."""
    mass, length, energy = 0.7, 3.5, 12.0
    in_h_units = {"Masses": np.array(mass), "Coordinates": np.array(length),
                  "Density": np.array(mass / length ** 3), "InternalEnergy": np.array(energy),
                  "Entropy": np.array((GAMMA - 1) * energy * (mass / length ** 3) ** (1 - GAMMA))}
    free = h_free_fields(in_h_units, H, GAMMA)
    density = free["Masses"] / free["Coordinates"] ** 3
    assert free["Density"] == pytest.approx(density, rel=1e-15)
    entropy = (GAMMA - 1) * free["InternalEnergy"] * density ** (1 - GAMMA)
    assert free["Entropy"] == pytest.approx(entropy, rel=1e-15)


def test_velocity_conventions():
    """GADGET u = sqrt(a) dx/dt, peculiar v = a dx/dt, internal p = a^2 dx/dt."""
    dx_dt = np.array([[3.0, -1.0, 0.5]])
    gadget, peculiar, momentum = np.sqrt(A) * dx_dt, A * dx_dt, A ** 2 * dx_dt
    np.testing.assert_allclose(peculiar_from_gadget_velocity(gadget, A), peculiar, rtol=1e-15)
    np.testing.assert_allclose(gadget_from_peculiar_velocity(peculiar, A), gadget, rtol=1e-15)
    np.testing.assert_allclose(momentum_from_peculiar_velocity(peculiar, A), momentum,
                               rtol=1e-15)
    np.testing.assert_allclose(peculiar_velocity_from_momentum(momentum, A), peculiar,
                               rtol=1e-15)
    # GADGET-2 init.c: P.Vel = sqrt(a) a u
    np.testing.assert_allclose(
        momentum_from_peculiar_velocity(peculiar_from_gadget_velocity(gadget, A), A),
        A ** 1.5 * gadget, rtol=1e-15)
    with pytest.raises(ValueError, match="a must be a positive"):
        peculiar_from_gadget_velocity(gadget, 0.0)


@pytest.mark.parametrize("cleanup_h, cleanup_velocity", [(0, 0), (1, 0), (0, 1), (1, 1)])
def test_cleaned_ic_fields_as_swift_reads_them(cleanup_h, cleanup_velocity):
    fields = gadget_particles()
    cleaned = cleaned_ic_fields(fields, h=H, a=A, cleanup_h_factors=cleanup_h,
                                cleanup_velocity_factors=cleanup_velocity)
    length_factor = 1 / H if cleanup_h else 1.0
    np.testing.assert_allclose(cleaned["Coordinates"], fields["Coordinates"] * length_factor,
                               rtol=1e-15)
    assert cleaned["BoxSize"] == pytest.approx(70.0 * length_factor, rel=1e-15)
    np.testing.assert_allclose(cleaned["Density"], fields["Density"] * (H ** 2 if cleanup_h
                                                                        else 1.0), rtol=1e-15)
    # velocities: only the sqrt(a) flag touches them; with it they are the peculiar (100, -50, 0)
    expected = [[100.0, -50.0, 0.0]] * 3 if cleanup_velocity else fields["Velocities"]
    np.testing.assert_allclose(cleaned["Velocities"], expected, rtol=1e-15, atol=1e-12)
    assert cleaned["ParticleIDs"].dtype == np.uint64
    assert cleaned["Coordinates"] is not fields["Coordinates"]


def test_cleaned_ic_fields_rejects_bad_flags():
    with pytest.raises(ValueError, match="cleanup_h_factors"):
        cleaned_ic_fields(gadget_particles(), h=H, a=A, cleanup_h_factors=2)
    with pytest.raises(ValueError, match="h must be a positive"):
        cleaned_ic_fields(gadget_particles(), h=0.0, a=A, cleanup_h_factors=1)


def music_header():
    """The cosmology attributes a MUSIC / monofonIC GADGET-HDF5 file writes (numpy types)."""
    return {"Omega0": np.float64(0.3), "OmegaLambda": np.float64(0.7),
            "OmegaBaryon": np.float64(0.045), "HubbleParam": np.float64(H),
            "Time": np.float64(1 / 51), "Redshift": np.float64(50.0),
            "BoxSize": np.float64(100.0)}


def test_cosmology_from_header(tmp_path):
    path = tmp_path / "music.hdf5"
    with h5py.File(path, "w") as handle:
        group = handle.create_group("Header")
        for key, value in music_header().items():
            group.attrs[key] = value
        group.attrs["OmegaLambda"] = np.array([0.7])  # a one-element array, as some writers do
    with h5py.File(path, "r") as handle:
        cosmology = cosmology_from_header(dict(handle["Header"].attrs))
    assert cosmology == pytest.approx({"h": H, "Omega_cdm": 0.255, "Omega_b": 0.045,
                                       "Omega_lambda": 0.7, "a_begin": 1 / 51}, rel=1e-15)
    assert all(type(value) is float for value in cosmology.values())
    # the header as a parameter layer builds the background
    parameters = resolve_parameters(({"Cosmology": cosmology}, "header"))
    background = Cosmology.from_parameters(parameters)
    assert background.Omega_m == pytest.approx(0.3, rel=1e-15) and background.a_end == 1.0


def test_cosmology_from_header_absent_or_partial():
    assert cosmology_from_header({}) is None
    assert cosmology_from_header({"Omega0": 0.0, "OmegaLambda": 0.0, "HubbleParam": 1.0}) is None
    header = music_header()
    del header["OmegaBaryon"], header["Time"]
    assert cosmology_from_header(header) == {"h": H, "Omega_cdm": 0.3, "Omega_b": 0.0,
                                             "Omega_lambda": 0.7}
    del header["HubbleParam"]
    with pytest.raises(ValueError, match="HubbleParam is missing"):
        cosmology_from_header(header)
    with pytest.raises(ValueError, match="OmegaBaryon"):
        cosmology_from_header({**music_header(), "OmegaBaryon": 0.5})
