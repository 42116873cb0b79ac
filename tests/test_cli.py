"""End to end through the command line: ic -> run -> snapshots and logs with the right columns."""

import subprocess
import sys

import h5py
import numpy as np
import pytest

from galsph.statistics import STATISTICS_COLUMNS, TIMESTEP_COLUMNS


def galsph(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "galsph", *args], capture_output=True,
                          text=True, cwd=cwd)


def columns_of(path):
    with open(path) as handle:
        header = [line for line in handle if line.startswith("#")]
    return header[-1].lstrip("#").split()


def test_ic_run_produces_snapshots_statistics_and_timesteps(tmp_path):
    ic = tmp_path / "plummer.hdf5"
    made = galsph("ic", "plummer", "-n", "300", "-o", str(ic))
    assert made.returncode == 0, made.stderr
    out = tmp_path / "out"
    ran = galsph("run", str(ic), "-o", str(out), "-P", "TimeIntegration:time_end:0.5",
                 "-P", "Snapshots:delta_time:0.25", "-P", "Statistics:delta_time:0.05")
    assert ran.returncode == 0, ran.stderr
    assert "physics: gravity isolated, hydro off" in ran.stdout
    assert "units:" in ran.stdout and "|dE/E0|" in ran.stdout
    snapshots = sorted(out.glob("snapshot_*.hdf5"))
    assert [s.name for s in snapshots] == [f"snapshot_{i:04d}.hdf5" for i in range(3)]
    times = [h5py.File(s, "r")["Header"].attrs["Time"] for s in snapshots]
    assert np.allclose(times, [0.0, 0.25, 0.5], rtol=0, atol=1e-14)
    assert columns_of(out / "statistics.txt") == list(STATISTICS_COLUMNS)
    statistics = np.loadtxt(out / "statistics.txt")
    assert statistics.shape == (11, len(STATISTICS_COLUMNS))
    assert np.allclose(statistics[:, 1], np.linspace(0, 0.5, 11), atol=1e-12)
    assert columns_of(out / "timesteps.txt") == list(TIMESTEP_COLUMNS)
    steps = np.loadtxt(out / "timesteps.txt")
    assert steps.shape[1] == len(TIMESTEP_COLUMNS) and steps[-1, 1] == pytest.approx(0.5)
    assert (out / "used_parameters.yml").read_text().count("time_end: 0.5") == 1
    info = galsph("info", str(snapshots[-1]))
    assert info.returncode == 0 and "300" in info.stdout


def test_unknown_parameter_is_named_without_traceback(tmp_path):
    ic = tmp_path / "plummer.hdf5"
    assert galsph("ic", "plummer", "-n", "100", "-o", str(ic)).returncode == 0
    ran = galsph("run", str(ic), "-o", str(tmp_path / "out"), "-P", "Gravity:thetta:0.5")
    assert ran.returncode == 2
    assert "Gravity:thetta" in ran.stderr and "Traceback" not in ran.stderr
    params = tmp_path / "params.yml"
    params.write_text("Gravity:\n  theta: 0.5\nSnapshot:\n  delta_time: 1\n")
    ran = galsph("run", str(ic), "-p", str(params), "-o", str(tmp_path / "out"))
    assert ran.returncode == 2 and "'Snapshot'" in ran.stderr


def test_docs_parameters_is_generated_from_config():
    """docs/parameters.md is `galsph parameters --markdown` (regenerate it after a change)."""
    from pathlib import Path

    from galsph.config import PARAMETERS, describe_parameters

    text = (Path(__file__).parents[1] / "docs" / "parameters.md").read_text()
    assert text == describe_parameters(markdown=True)
    for section, keys in PARAMETERS.items():
        assert f"## {section}" in text and all(f"| `{key}` |" in text for key in keys)
