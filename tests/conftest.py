"""Shared test helpers."""

import pytest

from galsph.io.snapshot import write_snapshot


def write_scene_ic(scene, path, **options):
    """Write ``scene.make_ic(**options)`` as ``galsph ic`` does; returns ``(path, made)``."""
    made = scene.make_ic(**options)
    write_snapshot(path, made.particles, time=0.0, units=made.units, parameters=made.parameters,
                   physics=scene.PHYSICS, box_size=made.box_size)
    return path, made


@pytest.fixture
def evrard_ic(tmp_path):
    """A 1000-particle Evrard IC file in the test's directory, and the scene IC it holds."""
    from galsph.scenes import evrard

    return write_scene_ic(evrard, tmp_path / "evrard.hdf5", n_particles=1000)
