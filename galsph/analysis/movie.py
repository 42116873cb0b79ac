"""Movies of a run: every ``OUTDIR/snapshot_*.hdf5`` as one frame of an animated GIF (or an MP4
through ffmpeg), with one field of view and one colour scale for all frames.

Each frame is the projected field of :func:`galsph.analysis.maps.frame_grid`, coloured into a
palette image directly (:func:`frame_image`), with no matplotlib figure per frame; units, the
field of view and the atomic write are those of :mod:`galsph.analysis.maps`.

Parameters read: from each snapshot those of :mod:`galsph.analysis.maps` (``/Header``
``Time``, ``BoxSize``; ``/Units``; ``/Parameters`` ``SPH:gamma``, ``SPH:kernel``,
``PhysicalConstants:G``), and ``/PartType0`` ``Coordinates``, ``Masses``, ``SmoothingLength``
for the common field of view.

Dependencies: Pillow (the frames, GIF), tqdm (progress bar), matplotlib (its colour maps),
h5py; ffmpeg on the PATH for MP4 only. :mod:`galsph.analysis.maps`,
:mod:`galsph.analysis.profiles`.
"""

from __future__ import annotations

import math
import shutil
import subprocess
from pathlib import Path

import h5py
import numpy as np
from matplotlib import colormaps
from PIL import Image, ImageDraw, ImageFont
from tqdm import tqdm

from galsph.analysis.maps import (DIVERGING_MAP, MEAN_MOLECULAR_WEIGHT, SEQUENTIAL_MAP,
                                  _centre_of_mass, _check_axis, _check_quantity,
                                  _read_snapshot, _time_text, _view_width, _write_atomically,
                                  colour_limits, frame_grid, snapshot_units)
from galsph.analysis.profiles import snapshot_times


MOVIE_SUFFIXES = (".gif", ".mp4")


def _font(pixels):
    size = max(10, pixels // 18)
    try:
        return ImageFont.load_default(size=size)
    except (TypeError, OSError):  # Pillow without FreeType: its fixed bitmap font
        return ImageFont.load_default()


def frame_image(field, limits, scale: str, caption: str = "", font=None) -> Image.Image:
    """One movie frame: ``field`` coloured on fixed ``limits``, ``caption`` in the top-left.

    The image is a palette ("P") image: indices 0-254 are the colour map (NaN / non-positive
    values of a log scale take its lowest colour, NaN of a symmetric scale its middle), 255 the
    caption's colour (white on the sequential map, black on the diverging one), so every frame
    shares one palette and needs no quantisation.

    Parameters
    ----------
    field : array (rows, columns)
        Row 0 at the bottom (as :func:`galsph.analysis.render.project` lays it out).
    limits : (float, float)
        (vmin, vmax), from :func:`~galsph.analysis.maps.colour_limits`.
    scale : {"log", "symmetric"}
    caption : str
    font : PIL font, optional
        Default: Pillow's default font at 1/18 of the image height (at least 10 px).
    """
    field = np.asarray(field, dtype=np.float64)
    vmin, vmax = limits
    with np.errstate(invalid="ignore", divide="ignore"):
        if scale == "log":
            position = (np.log10(field) - math.log10(vmin)) / (math.log10(vmax) - math.log10(vmin))
            bad_index = 0
        else:
            position = (field - vmin) / (vmax - vmin)
            bad_index = 127
    index = np.clip(np.nan_to_num(position * 254.0 + 0.5, nan=-1.0), -1.0, 254.0)
    index = np.where(index < 0, bad_index, index).astype(np.uint8)
    cmap = colormaps[SEQUENTIAL_MAP if scale == "log" else DIVERGING_MAP]
    palette = (cmap(np.linspace(0.0, 1.0, 255))[:, :3] * 255.0 + 0.5).astype(np.uint8)
    caption_colour = (255, 255, 255) if scale == "log" else (0, 0, 0)
    palette = np.vstack((palette, np.array([caption_colour], dtype=np.uint8)))
    image = Image.fromarray(np.ascontiguousarray(index[::-1]), mode="P")
    image.putpalette(palette.ravel().tolist())
    if caption:
        pixels = image.height
        ImageDraw.Draw(image).text((max(2, pixels // 64), max(1, pixels // 128)), caption,
                                   fill=255, font=font or _font(pixels))
    return image


def _movie_view(paths, axis):
    """One centre and width for every frame: the first snapshot's gas centre of mass (the box
    centre when periodic) and the largest 99 %-of-the-mass square over all snapshots (the box
    when periodic)."""
    units = snapshot_units(paths[0])
    box = units["box_size"]
    if box > 0:
        return np.full(3, 0.5 * box), box
    centre, width = None, 0.0
    for path in paths:
        with h5py.File(path, "r") as handle:
            if "PartType0" not in handle:
                raise ValueError(f"{path}: no gas (/PartType0) in this snapshot")
            positions = handle["PartType0/Coordinates"][()]
            masses = handle["PartType0/Masses"][()]
            smoothing_length = handle["PartType0/SmoothingLength"][()]
        if centre is None:
            centre = _centre_of_mass(positions, masses)
        width = max(width, _view_width(positions, masses, smoothing_length, centre, axis))
    return centre, width


def _write_gif(images, temporary, fps):
    images[0].save(temporary, format="GIF", save_all=True, append_images=images[1:],
                   duration=max(20, round(1000.0 / fps)), loop=0, optimize=False)


def _write_mp4(images, temporary, fps, ffmpeg):
    width, height = images[0].size
    command = [ffmpeg, "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24",
               "-s", f"{width}x{height}", "-r", str(fps), "-i", "-",
               "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-pix_fmt", "yuv420p",
               "-c:v", "libx264", "-f", "mp4", str(temporary)]
    process = subprocess.Popen(command, stdin=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        for image in images:
            process.stdin.write(image.convert("RGB").tobytes())
        process.stdin.close()
    except BrokenPipeError:
        pass
    error = process.stderr.read().decode(errors="replace")
    if process.wait() != 0:
        raise RuntimeError(f"ffmpeg failed writing {temporary}: {error.strip()}")


def make_movie(outdir, output, quantity: str = "density", axis: str = "z", pixels: int = 256,
               fps: float = 10, *, mu: float = MEAN_MOLECULAR_WEIGHT,
               progress: bool = True, thickness: float | None = None) -> dict:
    """A movie of every ``OUTDIR/snapshot_*.hdf5``, in time order, one frame per snapshot.

    Each frame is the projected gas field (:func:`~galsph.analysis.maps.frame_grid`; surface
    density by default) with the time in the top-left corner. All frames share one field of
    view: centred on the gas centre of mass of the *first* snapshot, as wide as the largest
    square holding 99 % of the gas mass over *all* snapshots (the box when periodic); and one
    colour scale, taken from *all* frames (:func:`~galsph.analysis.maps.colour_limits`). Grids
    are rendered with numba and coloured into palette images directly, with no matplotlib
    figure per frame; they are held in memory (4 pixels^2 bytes per frame as float32, plus
    1 pixels^2 byte as an image).

    Parameters
    ----------
    outdir : str or os.PathLike
        A run's output directory.
    output : str or os.PathLike
        ``*.gif`` (Pillow) or ``*.mp4`` (ffmpeg, which must be on the PATH); written atomically.
        Pillow merges identical consecutive GIF frames (it cannot happen while times differ).
    quantity : {"density", "temperature", "velocity", "dm_density"}
        As in :func:`galsph.analysis.maps.plot_map`.
    axis : {"x", "y", "z"}
    pixels : int
        Pixels per side of a frame.
    fps : float
        Frames per second.
    mu : float
        Mean molecular weight for the temperature.
    progress : bool
        Show a tqdm progress bar (on stderr).
    thickness : float, optional
        Project a slab of this thickness (display length units: comoving Mpc/h for a
        comoving box) about the centre, as :func:`galsph.analysis.maps.plot_map`.

    Returns
    -------
    dict
        ``output``, ``frames``, ``times``, ``limits``, ``centre``, ``width`` (internal units).

    Raises
    ------
    FileNotFoundError
        When ``outdir`` holds no snapshots.
    ValueError
        For an output suffix other than .gif / .mp4, or an unknown quantity or axis.
    RuntimeError
        For .mp4 without ffmpeg on the PATH, or when ffmpeg fails.
    """
    _check_quantity(quantity)
    _check_axis(axis)
    output = Path(output)
    suffix = output.suffix.lower()
    if suffix not in MOVIE_SUFFIXES:
        raise ValueError(f"make_movie: {output}: unknown movie format {output.suffix!r}; "
                         f"options: {', '.join(MOVIE_SUFFIXES)}")
    ffmpeg = shutil.which("ffmpeg") if suffix == ".mp4" else None
    if suffix == ".mp4" and ffmpeg is None:
        raise RuntimeError(f"make_movie: {output}: writing MP4 needs ffmpeg on the PATH, and "
                           "there is none; install ffmpeg or write a .gif")
    found = snapshot_times(outdir)
    if not found:
        raise FileNotFoundError(f"make_movie: {outdir}: no snapshot_*.hdf5 snapshots")
    times = [time for time, _ in found]
    paths = [path for _, path in found]
    centre, width = _movie_view(paths, axis)

    fields, captions, scale = [], [], "log"
    for path in tqdm(paths, desc="rendering", unit="frame", disable=not progress):
        gas = _read_snapshot(path, quantity)
        slab = None if thickness is None else float(thickness) / gas["units"]["length"]
        grid = frame_grid(gas, quantity, axis, centre, width, pixels, mu, thickness=slab)
        fields.append(grid["field"].astype(np.float32))
        captions.append(_time_text(gas["time"], gas["units"]))
        scale = grid["scale"]
    limits = colour_limits(np.stack(fields), scale)
    font = _font(pixels)
    images = [frame_image(field, limits, scale, caption, font)
              for field, caption in zip(fields, captions)]
    if suffix == ".gif":
        _write_atomically(output, lambda path: _write_gif(images, path, fps))
    else:
        _write_atomically(output, lambda path: _write_mp4(images, path, fps, ffmpeg))
    return {"output": output, "frames": len(images), "times": times, "limits": limits,
            "centre": centre, "width": width}

__all__ = ["frame_image", "make_movie"]
