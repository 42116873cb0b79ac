"""Cosmological boxes run: linear growth of the largest modes, what a DM-only box builds, the
box's snapshots in yt and pynbody, and the power / halo commands (issue 15)."""

import glob

import numpy as np
import pytest

from galsph.analysis.halos import find_halos, friends_of_friends, write_halo_table
from galsph.analysis.power import power_spectrum, snapshot_power, write_power_table
from galsph.cli import main
from galsph.cosmology import Cosmology
from galsph.scenes import cosmo, write_scene_ic
from galsph.simulation import Simulation

Z_END = 9.0


def growth_run(tmp_path_factory, name, n_side):
    """A DM box of n_side^3 in 100 Mpc/h from z = 49 to z = 9, snapshots at a = 0.04, 0.08,
    0.1; the ratio P(k, a) / P(k, a_start) of the three lowest shells over [D(a) / D(a_start)]^2
    - 1 at each."""
    directory = tmp_path_factory.mktemp(f"growth_{name}_{n_side}")
    path = directory / "ic.hdf5"
    write_scene_ic(cosmo, cosmo.make_ic(n_side=n_side, box_size=100.0, cosmology=name, seed=7,
                                        a_end=1 / (1 + Z_END)), path)
    sim = Simulation.from_ic(path, output_dir=directory / "out", verbose=False,
                             overrides=["Snapshots:delta_time:2.0"])
    sim.run()
    snapshots = sorted(glob.glob(str(directory / "out" / "snapshot_*.hdf5")))
    first = snapshot_power(snapshots[0])
    c = first["parameters"]["Cosmology"]
    background = Cosmology(c["h"], c["Omega_cdm"], c["Omega_b"], c["Omega_lambda"],
                           c["a_begin"])
    errors = {}
    for snapshot in snapshots[1:]:
        later = snapshot_power(snapshot)
        ratio = later["dark_matter"]["power"][:3] / first["dark_matter"]["power"][:3]
        growth = (background.growth_factor(later["a"]) / background.growth_factor(first["a"]))
        errors[round(later["redshift"], 3)] = ratio / growth ** 2 - 1.0
    return errors, sim


@pytest.fixture(scope="module")
def planck(tmp_path_factory):
    return growth_run(tmp_path_factory, "Planck18", 32)


@pytest.fixture(scope="module")
def eds(tmp_path_factory):
    return growth_run(tmp_path_factory, "EdS", 32)


@pytest.mark.parametrize("box", ["planck", "eds"])
def test_the_largest_mode_grows_as_linear_theory_to_z_9(box, request):
    """LCDM and EdS, 32^3 DM in 100 Mpc/h: the lowest shell (k_f = 0.063 h/Mpc) grows as D^2
    within 1 % at every snapshot to z = 9 (measured -0.48 % LCDM, -0.46 % EdS at z = 9)."""
    errors, _ = request.getfixturevalue(box)
    assert set(errors) == {24.0, 11.5, 9.0}
    for z, error in errors.items():
        assert abs(error[0]) < 0.01, (z, error)
    # the next two shells grow slower, by the lattice's discreteness (module note below):
    # measured at z = 9: -1.0 % and -3.1 % (LCDM), -1.3 % and -3.2 % (EdS)
    assert np.all(errors[9.0][1:] < 0) and errors[9.0][2] < errors[9.0][1]


def test_the_growth_deficit_of_higher_shells_shrinks_with_resolution(eds, tmp_path_factory):
    """What slows shells 2 and 3 is the simple-cubic lattice: its exact (Ewald) force on a
    displacement mode falls below the fluid's as (k / k_Nyquist)^2 (0.997, 0.972, 0.964 of it
    at k = 1, 2, 3 k_f for 16^3: galsph.references.ewald), so such modes grow as a^alpha with
    alpha < 1. At fixed k the deficit must shrink as the particles get denser: 16^3 -> 32^3
    (measured 2.9 % -> 1.3 % and 5.2 % -> 3.2 % at z = 9)."""
    coarse, _ = growth_run(tmp_path_factory, "EdS", 16)
    fine = eds[0]
    shrink = fine[9.0][1:] / coarse[9.0][1:]
    assert np.all(shrink < 0.75) and np.all(shrink > 0), shrink  # measured 0.43, 0.61


def test_a_dark_matter_box_builds_no_sph(planck):
    _, sim = planck
    names = [type(stage).__name__ for stage in sim.stages]
    assert not any("SPH" in name or "Hydro" in name for name in names), names
    assert sim.physics["hydro"] == "off" and sim.physics["gravity"] == "periodic"


# --- a small gas box: snapshots, readers, power and halos ---------------------------------------

@pytest.fixture(scope="module")
def gas_box(tmp_path_factory):
    directory = tmp_path_factory.mktemp("gas_box")
    path = directory / "ic.hdf5"
    write_scene_ic(cosmo, cosmo.make_ic(n_side=8, box_size=20.0, gas=True, seed=3,
                                        a_end=0.03), path)
    Simulation.from_ic(path, output_dir=directory / "out", verbose=False).run()
    return directory


def test_yt_opens_a_box_snapshot_as_cosmological(gas_box):
    yt = pytest.importorskip("yt")
    snapshot = sorted(glob.glob(str(gas_box / "out" / "snapshot_*.hdf5")))[-1]
    ds = yt.load(snapshot)
    assert ds.cosmological_simulation
    assert ds.current_redshift == pytest.approx(1 / 0.03 - 1, rel=1e-9)
    assert float(ds.domain_width.to("Mpccm/h")[0]) == pytest.approx(20.0, rel=1e-9)
    ad = ds.all_data()
    mass = float(ad["all", "Masses"].to("Msun").sum())
    snap = snapshot_power(snapshot)["parameters"]["Cosmology"]
    # the box's mass Omega_m rho_crit,0 L^3 with L = 20 / h Mpc
    rho_crit = 2.77536627e11 * snap["h"] ** 2  # Msun / Mpc^3
    expected = (snap["Omega_cdm"] + snap["Omega_b"]) * rho_crit * (20.0 / snap["h"]) ** 3
    assert mass == pytest.approx(expected, rel=1e-4)


@pytest.mark.filterwarnings("ignore:Unable to find cosmological factors")
def test_pynbody_opens_a_box_snapshot_as_cosmological(gas_box):
    pynbody = pytest.importorskip("pynbody")
    snapshot = sorted(glob.glob(str(gas_box / "out" / "snapshot_*.hdf5")))[-1]
    s = pynbody.load(snapshot)
    assert s.properties["a"] == pytest.approx(0.03, rel=1e-9)
    assert s.properties["h"] == pytest.approx(0.6766)
    assert float(s.properties["boxsize"].in_units("Mpc a h**-1")) == pytest.approx(20.0,
                                                                                   rel=1e-9)
    assert len(s.gas) == len(s.dm) == 512
    c = snapshot_power(snapshot)["parameters"]["Cosmology"]
    rho_crit = 2.77536627e11 * c["h"] ** 2  # Msun / Mpc^3
    expected = (c["Omega_cdm"] + c["Omega_b"]) * rho_crit * (20.0 / c["h"]) ** 3
    assert float(s["mass"].sum().in_units("Msol")) == pytest.approx(expected, rel=1e-4)


def test_power_of_a_sine_wave_is_exact():
    """Particles displaced by a small plane wave along x: P at k_f is V (k A)^2 / 4 (delta =
    -k A cos(k q) to first order), the other shells hold only the second order."""
    n, box, amplitude = 32, 100.0, 0.01
    q = cosmo.lattice(n, box)[0]
    k = 2 * np.pi / box
    x = q.copy()
    x[:, 0] += amplitude * np.sin(k * q[:, 0])
    spectrum = power_spectrum(x, 1.0, box, 2 * n)
    # shell 1 holds |n| in [0.5, 1.5): the 6 modes (1, 0, 0) and the 12 (1, 1, 0); two carry it
    assert spectrum["modes"][0] == 18
    expected = box ** 3 * (k * amplitude) ** 2 / 4.0 * 2 / 18
    # measured -4.0e-4: the CIC window assumes sub-cell positions spread evenly, a lattice's are
    # not, an error of order (k Delta)^2 / 24 = 4e-4
    assert spectrum["power"][0] == pytest.approx(expected, rel=1.2e-3)
    assert spectrum["shot_noise"] == pytest.approx(box ** 3 / n ** 3)


def test_friends_of_friends_finds_planted_groups():
    rng = np.random.default_rng(5)
    box = 10.0
    centres = np.array([[1.0, 1.0, 1.0], [9.95, 5.0, 5.0], [5.0, 5.0, 5.0]])
    groups = [c + rng.normal(0, 0.02, (30, 3)) for c in centres]  # one straddles x = L
    field = rng.uniform(0, box, (200, 3))
    labels = friends_of_friends(np.concatenate(groups + [field]), box, 0.1)
    for i in range(3):
        assert len(np.unique(labels[30 * i:30 * (i + 1)])) == 1
    assert len(np.unique(labels[:90])) == 3


def test_power_and_halo_commands(gas_box, tmp_path):
    snapshot = sorted(glob.glob(str(gas_box / "out" / "snapshot_*.hdf5")))[-1]
    assert main(["power", snapshot, "-o", str(tmp_path / "p.txt")]) == 0
    table = np.loadtxt(tmp_path / "p.txt")
    assert table.shape[1] == 5 and np.all(table[:, 1] > 0)
    assert main(["halos", snapshot, "-o", str(tmp_path / "h.txt")]) == 0
    assert (tmp_path / "h.txt").read_text().startswith("# galsph halos")
    catalogue = find_halos(snapshot)
    write_halo_table(catalogue, tmp_path / "again.txt")
    write_power_table(snapshot_power(snapshot), tmp_path / "again_p.txt")


@pytest.mark.slow
def test_the_shipped_box_runs_to_z_0_with_the_halos_of_tinker(tmp_path):
    """ics/cosmo_box.hdf5 (2 x 32^3, 50 Mpc/h, Planck18, z = 49) with its own parameters, as
    the README's command: to a = 1, Layzer-Irvine within the 2 % bound of the comoving issue
    (measured 6.3e-3), and the halos above 50 particles' mass (M200c) against Tinker et al.
    2008 within 2 Poisson sigma (measured 30 against 26.8; 366 s alone on 2 cores)."""
    from pathlib import Path

    from galsph.analysis.cosmo_figures import expected_counts
    from galsph.references.linear_power import LinearPower

    ic = Path(__file__).resolve().parents[1] / "ics" / "cosmo_box.hdf5"
    sim = Simulation.from_ic(ic, output_dir=tmp_path / "box", verbose=False)
    sim.run()
    assert sim.scale_factor == pytest.approx(1.0)
    assert sim.energy_error < 0.02
    last = sorted(glob.glob(str(tmp_path / "box" / "snapshot_*.hdf5")))[-1]
    catalogue = find_halos(last)
    c = catalogue["parameters"]["Cosmology"]
    unit = catalogue["particle_mass_dm"] * (c["Omega_cdm"] + c["Omega_b"]) / c["Omega_cdm"]
    found = int(np.count_nonzero(catalogue["m200c"] >= 50 * unit))
    expected = float(expected_counts(LinearPower.from_parameters(catalogue["parameters"]),
                                     50 * unit, 0.0, catalogue["box_size"] ** 3)[0])
    print(f"halos above 50 particles: {found}, Tinker {expected:.1f}; Layzer-Irvine "
          f"{sim.energy_error:.2e}")
    assert abs(found - expected) < 2.0 * np.sqrt(expected)


def test_box_maps_show_comoving_slabs_of_gas_and_dark_matter(gas_box, tmp_path):
    """A comoving box's maps: comoving Mpc/h axes over the whole box, the redshift in the title,
    the dark matter with its own adaptive kernels, and a thinner slab holding less mass."""
    from galsph.analysis.maps import plot_map

    snapshot = sorted(glob.glob(str(gas_box / "out" / "snapshot_*.hdf5")))[-1]
    whole = plot_map(snapshot, "dm_density", output=tmp_path / "dm.png", pixels=64)
    assert whole["extent"] == pytest.approx((0.0, 20.0, 0.0, 20.0))
    slab = plot_map(snapshot, "dm_density", output=tmp_path / "slab.png", pixels=64,
                    thickness=5.0)
    # a quarter of the box's depth holds about a quarter of its mass (measured 0.25)
    ratio = slab["field"].sum() / whole["field"].sum()
    assert 0.15 < ratio < 0.35, ratio
    gas = plot_map(snapshot, "temperature", output=tmp_path / "t.png", pixels=64)
    finite = gas["field"][np.isfinite(gas["field"])]
    assert finite.size and np.all(finite > 0)
    assert "comoving" in whole["label"]
