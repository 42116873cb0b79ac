"""Kernel-smoothed projections (galsph.analysis.render) and the figures built on them.

Ladder: the column kernel against independent (Simpson) quadrature of the 3D kernel -> a
single particle against the analytic projected kernel -> mass conservation (resolved,
sub-pixel, larger than the map, cut by the map's edge) -> layout, averages, validation, thread
independence -> every figure of galsph.analysis (maps, movie, figures) from a tiny Evrard run.
"""

import matplotlib.image
import numba
import numpy as np
import pytest
from PIL import Image
from scipy.integrate import simpson

from galsph.analysis import figures, maps, movie, render
from galsph.analysis.profiles import read_gas
from galsph.io.snapshot import write_snapshot
from galsph.scenes import evrard
from galsph.simulation import Simulation
from galsph.sph.kernels import KERNELS, kernel_by_name

# centre value F(0, h) h^2 = 2 int_0^1 w(q) dq, by hand from the kernel formulas
CENTRE_VALUES = {"cubic_spline": 6.0 / np.pi, "wendland_c2": 7.0 / np.pi}


def column_reference(kernel, radius, h=1.0, n_z=4001):
    """F(R, h) = int W(sqrt(R^2 + z^2), h) dz by composite Simpson along z of the 3D kernel,
    vectorised over R (agrees with adaptive quadrature split at q = 1/2 to 3e-15)."""
    radius = np.atleast_1d(np.asarray(radius, dtype=np.float64))
    z = np.sqrt(np.clip(h * h - radius ** 2, 0.0, None))[:, None] * np.linspace(0.0, 1.0, n_z)
    values = kernel.W(np.sqrt(radius[:, None] ** 2 + z ** 2), h)
    return 2.0 * simpson(values, x=z, axis=1)


def map_mass(result):
    return result["surface_density"].sum() * result["pixel_size"] ** 2


# --- the column kernel ---------------------------------------------------------------------------

@pytest.mark.parametrize("name", list(KERNELS))
def test_column_kernel_table_integrates_to_one(name):
    u, f = render.column_kernel_table(name)
    # int F d^2R = 2 pi int f(s) s ds = pi int f du: Simpson on the table, and the midpoint
    # rule for the interpolated kernel over R
    assert np.pi * simpson(f, x=u) == pytest.approx(1.0, abs=1e-6)
    s = (np.arange(400_000) + 0.5) / 400_000  # midpoints in R/h
    ring = np.sum(2.0 * np.pi * s * render.projected_kernel(s, 1.0, name)) / s.size
    assert ring == pytest.approx(1.0, abs=1e-6)


@pytest.mark.parametrize("name", list(KERNELS))
def test_column_kernel_matches_quadrature_of_the_3d_kernel(name):
    kernel = kernel_by_name(name)
    radius = np.array([0.0, 0.1, 0.3, 0.49, 0.5, 0.51, 0.7, 0.9, 0.97])
    expected = column_reference(kernel, radius)
    tabulated = render.projected_kernel(radius, 1.0, name)
    # linear interpolation: 2e-6 of the value, or 1e-6 of the peak in the far tail
    assert tabulated == pytest.approx(expected, rel=2e-6, abs=1e-6 * expected[0])
    assert render.projected_kernel([1.0, 1.5], 1.0, name) == pytest.approx([0.0, 0.0], abs=0)


@pytest.mark.parametrize("name", list(CENTRE_VALUES))
def test_projected_kernel_centre_is_analytic(name):
    h = 0.37
    assert float(render.projected_kernel(0.0, h, name)) == pytest.approx(
        CENTRE_VALUES[name] / h ** 2, rel=1e-6)


# --- a single particle ---------------------------------------------------------------------------

@pytest.mark.parametrize("name", list(CENTRE_VALUES))
def test_single_particle_map_matches_projected_kernel(name):
    pixels, width, h, mass = 101, 2.0, 0.5, 3.0  # h = 25 pixels; particle on a pixel centre
    result = render.project([[0.0, 0.0, 0.4]], mass, h, axis="z", centre=[0.0, 0.0, 0.0],
                            width=width, pixels=pixels, kernel=name)
    sigma = result["surface_density"]
    assert sigma[50, 50] == pytest.approx(mass * CENTRE_VALUES[name] / h ** 2, rel=0.01)
    # along a row, against the independent quadrature of W
    kernel = kernel_by_name(name)
    centres = -1.0 + (np.arange(pixels) + 0.5) * result["pixel_size"]
    inside = np.abs(centres) < 0.9 * h
    expected = mass * column_reference(kernel, np.abs(centres[inside]), h)
    assert sigma[50, inside] == pytest.approx(expected, rel=0.01)


# --- mass conservation ---------------------------------------------------------------------------

def blob(rng, n, half_width, h_pixels, pixel_size):
    """n particles whose kernels lie wholly inside a map of half-width ``half_width``."""
    h = rng.uniform(*h_pixels, n) * pixel_size
    reach = half_width - h[:, None]
    positions = rng.uniform(-1.0, 1.0, (n, 3)) * reach
    return positions, rng.uniform(0.5, 2.0, n), h


@pytest.mark.parametrize("h_pixels, tolerance", [((1.0, 16.0), 1e-12), ((16.0, 40.0), 1e-6)])
def test_projection_conserves_mass_of_resolved_particles(h_pixels, tolerance):
    rng = np.random.default_rng(3)
    pixels, width = 128, 4.0
    positions, masses, h = blob(rng, 3000, 0.5 * width, h_pixels, width / pixels)
    for axis in render.AXIS_NAMES:
        result = render.project(positions, masses, h, axis=axis, centre=[0, 0, 0], width=width,
                                pixels=pixels)
        assert map_mass(result) == pytest.approx(masses.sum(), rel=tolerance)


@pytest.mark.parametrize("name", list(KERNELS))
def test_pixel_sum_of_a_well_resolved_kernel_is_one(name):
    # above EXACT_NORMALISATION_BELOW pixels the normalisation is skipped: the pixel sum of the
    # column kernel must then already be 1, wherever the particle sits in its pixel
    rng = np.random.default_rng(7)
    pixels, width = 128, 4.0
    pixel_size = width / pixels
    for _ in range(10):
        h = rng.uniform(1.0, 1.1) * render.EXACT_NORMALISATION_BELOW * pixel_size
        position = np.append(rng.uniform(-0.5, 0.5, 2) * pixel_size, 0.0)
        result = render.project([position], 1.0, h, axis="z", centre=[0, 0, 0], width=width,
                                pixels=pixels, kernel=name)
        assert map_mass(result) == pytest.approx(1.0, abs=1e-6)


def test_projection_conserves_mass_of_particles_much_smaller_than_a_pixel():
    rng = np.random.default_rng(4)
    pixels, width = 64, 1.0
    positions = rng.uniform(-0.45, 0.45, (5000, 3))
    masses = rng.uniform(0.5, 2.0, 5000)
    h = np.full(5000, 0.01 * width / pixels)
    result = render.project(positions, masses, h, axis="z", centre=[0, 0, 0], width=width,
                            pixels=pixels)
    assert map_mass(result) == pytest.approx(masses.sum(), rel=1e-12)
    # each particle lands whole in the pixel holding it: the mass histogram, exactly
    edges = np.linspace(-0.5, 0.5, pixels + 1)
    histogram, _, _ = np.histogram2d(positions[:, 1], positions[:, 0], bins=(edges, edges),
                                     weights=masses)
    pixel_area = (width / pixels) ** 2
    assert result["surface_density"] * pixel_area == pytest.approx(histogram, abs=1e-12)


def test_projection_of_a_particle_larger_than_the_map_deposits_its_kernel_inside():
    name, width, h, mass = "cubic_spline", 1.0, 5.0, 2.0
    result = render.project([[0.1, -0.2, 0.0]], mass, h, axis="z", centre=[0, 0, 0],
                            width=width, pixels=64, kernel=name)
    # mass expected inside: the independent column kernel integrated over the square
    radius = np.linspace(0.0, 1.0, 1501)
    column = column_reference(kernel_by_name(name), radius)
    grid = (np.arange(2000) + 0.5) / 2000 - 0.5
    x, y = np.meshgrid(grid - 0.1, grid + 0.2)
    inside = np.interp(np.hypot(x, y) / h, radius, column).mean() * width ** 2 / h ** 2
    assert map_mass(result) == pytest.approx(mass * inside, rel=0.01)
    assert 0 < map_mass(result) < 0.1 * mass  # 6 / pi (width / h)^2 of it, roughly


def test_projection_of_a_particle_on_the_edge_deposits_half():
    pixels, width = 64, 1.0
    h = 6.3 * width / pixels
    result = render.project([[-0.5, 0.0, 0.0]], 1.0, h, axis="z", centre=[0, 0, 0],
                            width=width, pixels=pixels)
    assert map_mass(result) == pytest.approx(0.5, rel=1e-12)


def test_periodic_map_of_the_whole_box_holds_all_the_mass():
    rng = np.random.default_rng(8)
    box = 2.0
    positions = rng.uniform(0.0, box, (3000, 3))  # many kernels cross the box's faces
    masses = rng.uniform(0.5, 2.0, 3000)
    h = rng.uniform(0.02, 0.4, 3000)
    result = render.project(positions, masses, h, positions[:, 0], axis="y",
                            centre=[1.0, 1.0, 1.0], width=box, pixels=96, box_size=box)
    # exact but for the kernels of h >= 16 pixels, whose pixel sums are 1 to < 1e-6
    assert map_mass(result) == pytest.approx(masses.sum(), rel=1e-6)
    # moving the centre by a quarter box (24 pixels along z, the first in-plane axis) rolls
    # the map by as many columns
    shifted = render.project(positions, masses, h, axis="y", centre=[1.0, 1.0, 1.5],
                             width=box, pixels=96, box_size=box)
    rolled = np.roll(result["surface_density"], -24, axis=1)
    assert shifted["surface_density"] == pytest.approx(rolled, abs=1e-9 * rolled.max())
    with pytest.raises(ValueError, match="larger than the periodic box"):
        render.project(positions, masses, h, centre=[1, 1, 1], width=2.5, box_size=box)


# --- layout, averages, validation ----------------------------------------------------------------

@pytest.mark.parametrize("axis, in_plane, names", [("z", (0, 1), ("x", "y")),
                                                   ("x", (1, 2), ("y", "z")),
                                                   ("y", (2, 0), ("z", "x"))])
def test_projection_axes_and_layout(axis, in_plane, names):
    position = np.array([1.0, 2.0, 3.0])
    result = render.project([position], 1.0, 0.5, axis=axis, centre=[0, 0, 0], width=10.0,
                            pixels=100)
    assert result["axes"] == names
    assert result["extent"] == pytest.approx((-5.0, 5.0, -5.0, 5.0))
    row, column = np.unravel_index(np.argmax(result["surface_density"]), (100, 100))
    # column: first in-plane coordinate, row: second, row 0 at the low edge
    assert -5.0 + (column + 0.5) * 0.1 == pytest.approx(position[in_plane[0]], abs=0.051)
    assert -5.0 + (row + 0.5) * 0.1 == pytest.approx(position[in_plane[1]], abs=0.051)


def test_mean_is_the_mass_weighted_line_of_sight_average():
    rng = np.random.default_rng(5)
    positions = rng.uniform(-0.3, 0.3, (400, 3))
    masses = rng.uniform(1.0, 2.0, 400)
    h = rng.uniform(0.05, 0.2, 400)
    constant = render.project(positions, masses, h, np.full(400, 3.7), axis="z",
                              centre=[0, 0, 0], width=1.0, pixels=48)
    covered = constant["surface_density"] > 0
    assert np.all(np.isnan(constant["mean"][~covered]))
    assert constant["mean"][covered] == pytest.approx(3.7, rel=1e-12)
    # two particles at one place: the mean is their mass-weighted value
    pair = render.project([[0, 0, 0.1], [0, 0, -0.1]], [1.0, 3.0], 0.3, [10.0, 2.0],
                          axis="z", centre=[0, 0, 0], width=1.0, pixels=32)
    filled = pair["surface_density"] > 0
    assert pair["mean"][filled] == pytest.approx((10.0 + 3 * 2.0) / 4.0, rel=1e-12)


@pytest.mark.parametrize("change, words", [
    (lambda a: a.update(positions=np.zeros((5, 2))), ["positions", "(N, 3)"]),
    (lambda a: a["positions"].__setitem__((1, 2), np.inf), ["positions[1]"]),
    (lambda a: a["smoothing_length"].__setitem__(3, -1.0), ["smoothing_length[3]", "positive"]),
    (lambda a: a["masses"].__setitem__(2, np.nan), ["masses[2]"]),
    (lambda a: a.update(masses=np.ones(4)), ["masses", "(5,)"]),
    (lambda a: a.update(values=np.ones(6)), ["values", "(5,)"]),
    (lambda a: a.update(axis="w"), ["axis", "'w'", "x, y, z"]),
    (lambda a: a.update(kernel="gaussian"), ["gaussian", "cubic_spline"]),
    (lambda a: a.update(width=0.0), ["width"]),
])
def test_project_rejects_bad_input_by_name(change, words):
    arguments = {"positions": np.zeros((5, 3)), "masses": np.ones(5),
                 "smoothing_length": np.full(5, 0.1), "values": None, "axis": "z",
                 "kernel": "cubic_spline", "width": 1.0}
    change(arguments)
    with pytest.raises(ValueError) as error:
        render.project(arguments.pop("positions"), arguments.pop("masses"),
                       arguments.pop("smoothing_length"), arguments.pop("values"),
                       centre=[0, 0, 0], **arguments)
    for word in words:
        assert word in str(error.value)


def test_projection_does_not_depend_on_the_thread_count():
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("one numba thread only")
    rng = np.random.default_rng(6)
    positions = rng.normal(0.0, 0.3, (4000, 3))
    h = rng.uniform(0.005, 0.3, 4000)
    threads = numba.get_num_threads()
    maps = []
    try:
        for count in (1, 2):
            numba.set_num_threads(count)
            maps.append(render.project(positions, 1.0, h, positions[:, 2], axis="z",
                                       centre=[0, 0, 0], width=2.0, pixels=96))
    finally:
        numba.set_num_threads(threads)
    assert np.array_equal(maps[0]["surface_density"], maps[1]["surface_density"])
    assert np.array_equal(maps[0]["mean"], maps[1]["mean"], equal_nan=True)


# --- figures from a tiny run ---------------------------------------------------------------------

@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    directory = tmp_path_factory.mktemp("render_run")
    made = evrard.make_ic(n_particles=500)
    path = directory / "evrard.hdf5"
    write_snapshot(path, made.particles, time=0.0, units=made.units, parameters=made.parameters,
                   physics=evrard.PHYSICS, box_size=made.box_size)
    out = directory / "out"
    Simulation.from_ic(path, output_dir=out, verbose=False,
                       overrides=["TimeIntegration:time_end:0.3",
                                  "Snapshots:delta_time:0.1"]).run()
    return out


def assert_image(path):
    assert path.exists()
    pixels = matplotlib.image.imread(path)
    assert pixels.shape[0] > 100 and pixels.shape[1] > 100
    assert np.std(pixels[..., :3]) > 0.02
    assert not [p.name for p in path.parent.iterdir() if p.name.startswith(".")]  # no temp


@pytest.mark.parametrize("quantity", [q for q in maps.QUANTITIES if q != "dm_density"])
def test_plot_map_writes_an_image(tiny_run, tmp_path, quantity):
    output = tmp_path / f"map_{quantity}.png"
    result = maps.plot_map(tiny_run / "snapshot_0003.hdf5", quantity, "x", output=output,
                           pixels=128)
    assert_image(output)
    assert result["field"].shape == (128, 128)
    assert np.isfinite(result["field"]).any()
    assert result["axes"] == ("y", "z")


def test_plot_map_density_holds_the_gas_mass(tiny_run, tmp_path):
    snapshot = tiny_run / "snapshot_0003.hdf5"
    gas = read_gas(snapshot)
    # a map wider than the sphere (radius 1) and its kernels holds all of the gas
    result = maps.plot_map(snapshot, output=tmp_path / "wide.png", width=4.0, pixels=200,
                           centre=[0.0, 0.0, 0.0])
    pixel_area = (4.0 / 200) ** 2
    assert result["surface_density"].sum() * pixel_area == pytest.approx(
        gas["Masses"].sum(), rel=1e-6)
    # the default view (the square holding 99 % of the particle mass) holds nearly all of it
    default = maps.plot_map(snapshot, output=tmp_path / "default.png", pixels=200)
    held = default["surface_density"].sum() * (default["width"] / 200) ** 2
    assert 0.9 * gas["Masses"].sum() < held < gas["Masses"].sum()


def test_plot_profiles_writes_an_image(tiny_run, tmp_path):
    output = tmp_path / "profiles.png"
    result = figures.plot_profiles(tiny_run, output)
    assert_image(output)
    assert result["times"] == pytest.approx([0.0, 0.1, 0.2, 0.3])
    chosen = figures.plot_profiles(tiny_run, tmp_path / "two.png", times=[0.09, 0.31])
    assert chosen["times"] == pytest.approx([0.1, 0.3])


def test_plot_energy_writes_an_image(tiny_run, tmp_path):
    output = tmp_path / "energy.png"
    result = figures.plot_energy(tiny_run, output)
    assert_image(output)
    assert result["relative_error"][0] == 0.0
    assert np.all(result["relative_error"] < 1e-2)


def test_make_movie_writes_one_frame_per_snapshot(tiny_run, tmp_path):
    output = tmp_path / "movie.gif"
    result = movie.make_movie(tiny_run, output, pixels=128, progress=False)
    assert_image(output)
    with Image.open(output) as gif:
        assert gif.n_frames == 4 == result["frames"]
        gif.seek(3)
        last = np.asarray(gif.convert("RGB"))
    assert last.shape == (128, 128, 3)
    assert result["times"] == pytest.approx([0.0, 0.1, 0.2, 0.3])


def test_make_movie_refuses_mp4_without_ffmpeg_and_unknown_formats(tiny_run, tmp_path,
                                                                   monkeypatch):
    monkeypatch.setattr(movie.shutil, "which", lambda name: None)
    with pytest.raises(RuntimeError, match="ffmpeg"):
        movie.make_movie(tiny_run, tmp_path / "movie.mp4", progress=False)
    with pytest.raises(ValueError, match=r"\.gif, \.mp4"):
        movie.make_movie(tiny_run, tmp_path / "movie.avi", progress=False)
    assert not list(tmp_path.iterdir())
