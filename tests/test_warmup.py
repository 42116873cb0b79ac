"""``galsph run`` on a cold numba cache: the helper process that compiles the kernels first."""

import subprocess

import pytest

import galsph.warmup as warmup
from galsph import cli
from galsph.gravity import tree
from galsph.scenes import evrard, plummer, write_scene_ic
from galsph.simulation import Simulation
from galsph.sph import density, forces


@pytest.fixture(scope="module")
def ics(tmp_path_factory):
    directory = tmp_path_factory.mktemp("warmup")
    paths = {"plummer": directory / "plummer.hdf5", "evrard": directory / "evrard.hdf5"}
    write_scene_ic(plummer, plummer.make_ic(n_particles=200), paths["plummer"])
    write_scene_ic(evrard, evrard.make_ic(n_particles=500), paths["evrard"])
    return paths


def test_cold_kernels_follow_numba_cache_index(ics, monkeypatch):
    n_body = Simulation.from_ic(ics["plummer"], verbose=False)
    gas = Simulation.from_ic(ics["evrard"], verbose=False)
    for kernel in (tree._walk_groups, density._density_groups, forces._force_groups):
        monkeypatch.setattr(kernel._cache._cache_file, "_load_index", lambda: {})
    # only the kernels of the run's own stages count (a pure N-body run needs no SPH)
    assert warmup.cold_kernels(n_body) == ["galsph.gravity.tree._walk_groups"]
    assert warmup.cold_kernels(gas) == ["galsph.gravity.tree._walk_groups",
                                        "galsph.sph.density._density_groups",
                                        "galsph.sph.forces._force_groups"]
    for kernel in (tree._walk_groups, density._density_groups, forces._force_groups):
        monkeypatch.setattr(kernel._cache._cache_file, "_load_index", lambda: {"entry": 0})
    assert warmup.cold_kernels(gas) == []
    # numba's private cache API changed: no helper rather than an error
    monkeypatch.setitem(warmup.KERNELS, "gravity", (("galsph.gravity.tree", "no_such"),))
    assert warmup.cold_kernels(n_body) == []


@pytest.mark.parametrize("cold, flag, helper_runs", [(["k"], [], True), ([], [], False),
                                                     (["k"], ["--no-warmup"], False)])
def test_run_starts_the_helper_only_on_a_cold_cache(ics, tmp_path, monkeypatch, cold, flag,
                                                    helper_runs):
    calls = []
    monkeypatch.setattr(warmup, "cold_kernels", lambda simulation: cold)
    monkeypatch.setattr(warmup, "compile_in_helper", lambda *args: calls.append(args) or True)
    status = cli.main(["run", str(ics["plummer"]), "-o", str(tmp_path / "out"), "-P",
                       "TimeIntegration:time_end:0.01", *flag])
    assert status == 0
    assert calls == ([(str(ics["plummer"]), None, ["TimeIntegration:time_end:0.01"])]
                     if helper_runs else [])
    assert (tmp_path / "out" / "statistics.txt").exists()


@pytest.mark.parametrize("reverse", [False, True], ids=["in order", "stages reversed"])
def test_helper_takes_the_first_steps_and_writes_nothing(ics, tmp_path, reverse):
    command = warmup.helper_command(ics["evrard"], None, ["TimeIntegration:time_end:0.05"],
                                    reverse=reverse)
    assert ("--reverse" in command) == reverse
    result = subprocess.run(command, capture_output=True, text=True, cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert list(tmp_path.iterdir()) == []


def test_a_second_helper_runs_beside_the_first_on_several_cores(ics, monkeypatch):
    started = []

    class Process:
        def __init__(self, command, **kwargs):
            started.append(command)
            self.returncode = 0

        def wait(self):
            return 0

    monkeypatch.setattr(warmup.subprocess, "Popen", Process)
    monkeypatch.setattr(warmup.subprocess, "run", Process)
    for cores, helpers in ((4, 2), (1, 1)):
        started.clear()
        monkeypatch.setattr(warmup.os, "cpu_count", lambda: cores)
        assert warmup.compile_in_helper(ics["evrard"])
        assert len(started) == helpers
        assert sum("--reverse" in command for command in started) == helpers - 1
