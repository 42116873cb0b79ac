"""The gallery figures of the shipped cosmological box, from its run directory.

    galsph run ics/cosmo_box.hdf5 -o box && python scripts/box_figures.py box

writes ``docs/figures/box/``: gas density, temperature and dark-matter density at z = 0 (a 10
Mpc/h slab), P(k) at every snapshot against linear theory, the z = 0 mass function against
Tinker et al. (2008), and a movie of the gas density from z = 49 to 0; and prints the halo
counts. Each is the CLI command of the same name (``galsph plot map``, ``plot power``, ``plot
massfunction``, ``movie``).
"""

import sys
from pathlib import Path

from galsph.cli import main

outdir = Path(sys.argv[1] if len(sys.argv) > 1 else "box")
figures = Path(__file__).resolve().parents[1] / "docs" / "figures" / "box"
figures.mkdir(parents=True, exist_ok=True)
last = sorted(outdir.glob("snapshot_*.hdf5"))[-1]
for quantity in ("density", "temperature", "dm_density"):
    assert main(["plot", "map", str(last), "--quantity", quantity, "--thickness", "10",
                 "--pixels", "400", "-o", str(figures / f"{quantity}_z0.png")]) == 0
assert main(["plot", "power", str(outdir), "-o", str(figures / "power.png")]) == 0
assert main(["plot", "massfunction", str(last), "-o", str(figures / "massfunction.png")]) == 0
assert main(["movie", str(outdir), "--thickness", "10", "--pixels", "256", "--fps", "6",
             "-o", str(figures / "gas_density.gif")]) == 0
