"""Restarts: a run stopped by SIGTERM and resumed writes byte-identical particle data."""

import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest

from galsph.io.restart import restart_path

PARTICLE_DATASETS = ("Coordinates", "Velocities", "Masses", "ParticleIDs", "Potential",
                     "Acceleration", "InternalEnergy", "Entropy", "Density", "SmoothingLength")


def galsph(*args):
    return [sys.executable, "-m", "galsph", *args]


def particle_data(path):
    with h5py.File(path, "r") as snapshot:
        return {f"{group}/{name}": snapshot[group][name][...].tobytes()
                for group in ("PartType0", "PartType1") if group in snapshot
                for name in PARTICLE_DATASETS if name in snapshot[group]}


def test_sigterm_then_restart_is_bit_identical(tmp_path):
    ic = tmp_path / "evrard.hdf5"
    subprocess.run(galsph("ic", "evrard", "-n", "1000", "-o", str(ic)), check=True)
    settings = ["-P", "TimeIntegration:time_end:0.4", "-P", "Snapshots:delta_time:0.05",
                "-P", "Statistics:delta_time:0.01"]
    whole = tmp_path / "whole"
    subprocess.run(galsph("run", str(ic), "-o", str(whole), *settings), check=True,
                   capture_output=True)
    split = tmp_path / "split"
    run = subprocess.Popen(galsph("run", str(ic), "-o", str(split), *settings),
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while not (split / "snapshot_0003.hdf5").exists() and time.time() < deadline:
        time.sleep(0.05)
    run.send_signal(signal.SIGTERM)
    out, err = run.communicate(timeout=120)
    assert run.returncode == 0, err
    assert "stopped at step" in out and restart_path(split).exists()
    assert not (split / "snapshot_0008.hdf5").exists()  # it really stopped halfway
    # the same command line plus --restart, as SWIFT and GADGET users resume
    resumed = subprocess.run(galsph("run", str(ic), "-o", str(split), *settings, "--restart"),
                             capture_output=True, text=True)
    assert resumed.returncode == 0, resumed.stderr
    assert "resumed" in resumed.stdout
    snapshots = sorted(whole.glob("snapshot_*.hdf5"))
    assert len(snapshots) == 9
    for path in snapshots:
        assert particle_data(path) == particle_data(split / path.name), path.name
    whole_stats = np.loadtxt(whole / "statistics.txt")
    split_stats = np.loadtxt(split / "statistics.txt")
    assert np.array_equal(whole_stats[:, :-1], split_stats[:, :-1])  # all but wall clock


def test_stop_file_writes_a_restart_and_resume_finishes(tmp_path):
    ic = tmp_path / "plummer.hdf5"
    subprocess.run(galsph("ic", "plummer", "-n", "300", "-o", str(ic)), check=True)
    out = tmp_path / "out"
    out.mkdir()
    (out / "stop").touch()
    first = subprocess.run(galsph("run", str(ic), "-o", str(out),
                                  "-P", "TimeIntegration:time_end:0.3"),
                           capture_output=True, text=True)
    assert first.returncode == 0 and "stop file" in first.stdout
    # a changed value that would break bit-identity is refused, naming the key
    changed = subprocess.run(galsph("run", str(ic), "-o", str(out), "-P",
                                    "TimeIntegration:time_end:0.3", "-P", "Gravity:theta:0.5",
                                    "--restart"), capture_output=True, text=True)
    assert changed.returncode == 2 and "Gravity:theta = 0.5" in changed.stderr
    assert "Traceback" not in changed.stderr
    lowered = subprocess.run(galsph("run", str(ic), "-o", str(out), "-P",
                                    "TimeIntegration:time_end:0.2", "--restart"),
                             capture_output=True, text=True)
    assert lowered.returncode == 2 and "TimeIntegration:time_end" in lowered.stderr
    second = subprocess.run(galsph("run", str(ic), "-o", str(out), "-P",
                                   "TimeIntegration:time_end:0.3", "--restart"),
                            capture_output=True, text=True)
    assert second.returncode == 0, second.stderr
    assert "done:" in second.stdout and not (out / "stop").exists()


def test_raised_time_end_extends_a_finished_run_bit_identically(tmp_path):
    """A run to 0.2 resumed with time_end 0.4 ends where a run to 0.4 ends, bit for bit (both
    have a synchronisation point at 0.2: snapshots every 0.1)."""
    ic = tmp_path / "plummer.hdf5"
    subprocess.run(galsph("ic", "plummer", "-n", "300", "-o", str(ic)), check=True)
    settings = ["-P", "Snapshots:delta_time:0.1", "-P", "Restarts:enable:1"]
    whole, split = tmp_path / "whole", tmp_path / "split"
    subprocess.run(galsph("run", str(ic), "-o", str(whole), *settings,
                          "-P", "TimeIntegration:time_end:0.4"), check=True, capture_output=True)
    subprocess.run(galsph("run", str(ic), "-o", str(split), *settings,
                          "-P", "TimeIntegration:time_end:0.2"), check=True, capture_output=True)
    assert not (split / "snapshot_0004.hdf5").exists()
    extended = subprocess.run(galsph("run", str(ic), "-o", str(split), *settings, "-P",
                                     "TimeIntegration:time_end:0.4", "--restart"),
                              capture_output=True, text=True)
    assert extended.returncode == 0, extended.stderr
    for index in range(5):
        name = f"snapshot_{index:04d}.hdf5"
        assert particle_data(whole / name) == particle_data(split / name), name


@pytest.mark.parametrize("conduction, written", [
    (["-P", "SPH:conduction:price2008"], ("WeightedDensity", "Pressure")),
    (["-P", "SPH:conduction:sphenix", "-P", "SPH:viscosity_switch:cullen_dehnen"],
     ("WeightedDensity", "Pressure", "DiffusionAlpha"))], ids=["price2008", "sphenix"])
def test_pressure_entropy_with_conduction_resumes_bit_identically(tmp_path, conduction,
                                                                   written):
    """The same with pressure-entropy SPH and conduction: rho_bar and g, state that the
    weighted passes need from inactive neighbours, come back from the restart file, and so
    do SPHENIX's alpha_D and the Laplacian and neighbour alpha_V its next update uses."""
    ic = tmp_path / "square.hdf5"
    subprocess.run(galsph("ic", "square", "-n", "8", "-o", str(ic)), check=True)
    settings = ["-P", "Snapshots:delta_time:0.05", "-P", "Restarts:enable:1",
                "-P", "SPH:scheme:pressure_entropy", *conduction]
    whole, split = tmp_path / "whole", tmp_path / "split"
    subprocess.run(galsph("run", str(ic), "-o", str(whole), *settings,
                          "-P", "TimeIntegration:time_end:0.1"), check=True, capture_output=True)
    subprocess.run(galsph("run", str(ic), "-o", str(split), *settings,
                          "-P", "TimeIntegration:time_end:0.05"), check=True, capture_output=True)
    extended = subprocess.run(galsph("run", str(ic), "-o", str(split), *settings, "-P",
                                     "TimeIntegration:time_end:0.1", "--restart"),
                              capture_output=True, text=True)
    assert extended.returncode == 0, extended.stderr
    for index in range(3):
        name = f"snapshot_{index:04d}.hdf5"
        assert particle_data(whole / name) == particle_data(split / name), name
    with h5py.File(whole / "snapshot_0002.hdf5", "r") as a, \
            h5py.File(split / "snapshot_0002.hdf5", "r") as b:
        for name in written:
            assert a["PartType0"][name][...].tobytes() == b["PartType0"][name][...].tobytes()
