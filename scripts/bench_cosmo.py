"""Benchmark of cosmological boxes: the shipped box (2 x 32^3 gas + DM, 50 Mpc/h, z = 49 -> 0)
and a 2 x 64^3 box in 100 Mpc/h, to z = 0 or as far as the time limit takes it.

Each box is run by ``galsph run`` in its own process (so its peak memory is its own); the table
gives the scale factor reached, the steps, the particle updates (the sum of the active counts
of ``timesteps.txt``), the wall time and its cost per update, the wall time of each stage
(``timers.txt``), the Layzer-Irvine energy error and the peak resident memory. A run that hits
the time limit is stopped cleanly through its ``OUTDIR/stop`` file (it writes a restart file)
and reports how far it got.

    python scripts/bench_cosmo.py                  # both boxes, 3600 s limit for the large one
    python scripts/bench_cosmo.py --boxes shipped  # only the shipped box
    python scripts/bench_cosmo.py --limit 600      # the large box for 10 minutes

The shipped box's IC is ``ics/cosmo_box.hdf5``; the large one is made with ``galsph ic cosmo
--gas -n 64 --box-size 100`` (seed 1). Numba compiles before the first step of each run (its
cost is in the first step; with the cache warm it is ~2 s): the first run of a fresh checkout
pays ~30 s more.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
STAGES = ("gravity walk", "tree build", "sph density", "sph forces", "time-step limiter",
          "run guards", "prediction", "kick", "io")


def read_timers(path):
    shares = {}
    for line in Path(path).read_text().splitlines()[1:]:
        parts = line.split()
        if len(parts) >= 4 and parts[-1].endswith("%"):
            name = " ".join(parts[:-3])
            shares[name] = float(parts[-2])
        if line.startswith("total"):
            break
    return shares


def run_box(ic, outdir, limit):
    """Run ``galsph run ic -o outdir`` for at most ``limit`` seconds; the measurements."""
    command = [sys.executable, "-m", "galsph", "run", str(ic), "-o", str(outdir)]
    begun = time.perf_counter()
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                               text=True)

    def stop_later():
        if process.poll() is None:
            (Path(outdir) / "stop").write_text("bench_cosmo time limit\n")

    timer = threading.Timer(limit, stop_later)
    timer.start()
    output = process.communicate()[0]
    timer.cancel()
    wall = time.perf_counter() - begun
    if process.returncode != 0:
        raise RuntimeError(f"galsph run {ic} failed:\n{output[-3000:]}")
    steps = np.loadtxt(Path(outdir) / "timesteps.txt", comments="#", ndmin=2)
    # a finished run's last snapshot is at a_end; a stopped one got as far as its last
    # statistics row (the rows fall every 1 % in a, not on a_end)
    a_reached = float(np.loadtxt(Path(outdir) / "statistics.txt", comments="#", ndmin=2)[-1, 2])
    snapshots = sorted(Path(outdir).glob("snapshot_*.hdf5"))
    if snapshots:
        import h5py

        with h5py.File(snapshots[-1], "r") as handle:
            a_reached = max(a_reached, float(handle["Header"].attrs["Time"]))
    energy_line = [line for line in output.splitlines() if line.startswith("done:")]
    return {"wall_s": wall, "steps": len(steps), "updates": int(steps[:, 5:7].sum()),
            "a": a_reached, "timers": read_timers(Path(outdir) / "timers.txt")
            if (Path(outdir) / "timers.txt").exists() else {},
            "energy": energy_line[-1].split("|dE/E0| = ")[-1] if energy_line else "-"}


def peak_memory_mb() -> float:
    """Peak resident memory of the finished child processes (Linux: ru_maxrss in kB)."""
    return resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--boxes", choices=("both", "shipped", "large"), default="both")
    parser.add_argument("--limit", type=float, default=3600.0,
                        help="wall-time limit of the large box, s (default 3600)")
    args = parser.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory(prefix="galsph_bench_cosmo_") as tmp:
        tmp = Path(tmp)
        boxes = []
        if args.boxes in ("both", "shipped"):
            boxes.append(("2x32^3, 50 Mpc/h (ics/cosmo_box.hdf5)", ROOT / "ics" / "cosmo_box.hdf5",
                          1e9))
        if args.boxes in ("both", "large"):
            large = tmp / "large.hdf5"
            subprocess.run([sys.executable, "-m", "galsph", "ic", "cosmo", "--gas", "-n", "64",
                            "--box-size", "100", "-o", str(large)], check=True,
                           stdout=subprocess.DEVNULL)
            boxes.append(("2x64^3, 100 Mpc/h", large, args.limit))
        for name, ic, limit in boxes:
            before = peak_memory_mb()
            result = run_box(ic, tmp / f"out_{len(rows)}", limit)
            result["name"], result["memory_mb"] = name, max(peak_memory_mb(), before)
            rows.append(result)
            print(f"{name}: a = {result['a']:.4f} in {result['wall_s']:.0f} s", flush=True)
    cores = os.cpu_count()
    threads = os.environ.get("NUMBA_NUM_THREADS", str(cores))
    print(f"\n# galsph cosmological boxes, {cores} cores, NUMBA_NUM_THREADS={threads}")
    print("| box | z reached | steps | particle updates | wall [s] | us / update | "
          "Layzer-Irvine | peak RSS [MB] | " + " | ".join(STAGES) + " |")
    print("|---" * (8 + len(STAGES)) + "|")
    for row in rows:
        z = 1.0 / row["a"] - 1.0
        shares = " | ".join(f"{row['timers'].get(stage, 0.0):.0f}" for stage in STAGES)
        print(f"| {row['name']} | {z:.3f} | {row['steps']} | {row['updates']:.3e} | "
              f"{row['wall_s']:.0f} | {1e6 * row['wall_s'] / max(row['updates'], 1):.2f} | "
              f"{row['energy']} | {row['memory_mb']:.0f} | {shares} |")
    print("(stage columns: wall seconds per stage from timers.txt; peak RSS is the largest of "
          "the runs so far, as getrusage reports children)")


if __name__ == "__main__":
    main()
