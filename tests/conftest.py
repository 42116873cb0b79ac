"""Shared test helpers."""

import pytest

from galsph.scenes import evrard, write_scene_ic


@pytest.fixture
def evrard_ic(tmp_path):
    """A 1000-particle Evrard IC file in the test's directory, and the scene IC it holds."""
    made = evrard.make_ic(n_particles=1000)
    path = tmp_path / "evrard.hdf5"
    write_scene_ic(evrard, made, path)
    return path, made
