"""Make the e-puck arena's wall and floor textures from scikit-image's bundled photos.

The paper's visual-servoing arena (section III.E, Fig. 8a) is "carpeted with natural
scenes"; the project takes them from the CC0 / public-domain photos shipped inside
the scikit-image wheel (docs/image_sources.md, 'Natural scenes'), so nothing is
downloaded. Each wall gets one photo and
the floor another. The PNGs are generated once and checked in under
``assets/textures/`` together with ``ATTRIBUTION.md``; run this script again only to
change them::

    python scripts/make_textures.py            # writes assets/textures/

Walls take a 2:1 crop of their photo at 512x256 pixels; the wall face is 4:1
(1.04 m x 0.25 m, see ``sim/arena.py``), so MuJoCo stretches the image twice as much
horizontally as vertically. The floor takes a 512x512 square crop.

The mosaic walls of the ``walls="mosaic"`` arena (``assets/textures/mosaic/``) are, per
wall, a 1536x512 grid of 12 x 4 tiles of 128x128 pixels (about 2070 pixels per metre
on the 0.74 m x 0.25 m face: a tile is 6.2 cm, some 45 camera pixels across at 0.5 m),
each tile a random square crop of one of twelve bundled photos times a random gain per
colour channel, so that no two places on the walls look alike. A tile whose mean
colour is a colour of the goal (a yellow or amber) or the obstacle (a blue), within
``MOSAIC_HUE_MARGIN`` of their hues and more saturated than ``MOSAIC_GREY_CHROMA``, is
drawn again, so the goal and the obstacle still read as themselves.

The named arena variations (sim/registration.py ``VARIATIONS``, docs/variations.md) show
images no training room shows, under ``assets/textures/variations/``: blurred coloured
noise (uniform random colours on a coarse grid, bicubically enlarged; fixed seed), one
for a wall at the walls' 512x256 and a finer one for the floor at 256x256.
"""

from __future__ import annotations

import argparse
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import skimage.data
from PIL import Image
from skimage.color import rgb2lab
from skimage.transform import resize

from sim.arena import (
    CHECKER_DARK_RGB,
    GOAL_RGBA,
    OBSTACLE_RGBA,
    TEXTURE_DIR,
    VARIATION_TEXTURE_SUBDIR,
    WALL_SIDES,
    wall_texture,
)


@dataclass(frozen=True)
class TextureSource:
    """One texture file: which photo, where to crop it, how large to store it."""

    file_name: str
    """PNG file name under ``assets/textures/``."""
    photo: str
    """Name of the ``skimage.data`` function that loads the photo."""
    top: float
    """Top of the crop as a fraction of the rows the crop leaves free (0 top, 1 bottom)."""
    size: tuple[int, int]
    """Stored (width, height) in pixels; also the crop's aspect ratio."""
    credit: str
    """Author and licence as scikit-image documents them."""


TEXTURES = (
    TextureSource(
        "wall_north.png",
        "chelsea",
        0.1,
        (512, 256),
        "Chelsea the cat; CC0 by the photographer, Stefan van der Walt.",
    ),
    TextureSource(
        "wall_east.png",
        "coffee",
        0.5,
        (512, 256),
        "Coffee cup, courtesy of Pikolo Espresso Bar; CC0 by the photographer, Rachel Michetti.",
    ),
    TextureSource(
        "wall_south.png",
        "rocket",
        0.3,
        (512, 256),
        "Falcon 9 launching DSCOVR, by SpaceX; released into the public domain.",
    ),
    TextureSource(
        "wall_west.png",
        "astronaut",
        0.05,
        (512, 256),
        "Astronaut Eileen Collins, NASA Great Images database; public domain.",
    ),
    TextureSource(
        "floor.png",
        "gravel",
        0.5,
        (512, 512),
        "Gravel04 from CC0Textures (grey crop by scikit-image); CC0.",
    ),
)


@dataclass(frozen=True)
class TilePhoto:
    """A photo the mosaic walls cut their tiles from."""

    photo: str
    """Name of the ``skimage.data`` function that loads the photo."""
    credit: str
    """Author and licence as scikit-image documents them."""
    inset: float = 0.0
    """Fraction of each side left out of the crops (the retina's dark corners)."""


MOSAIC_PHOTOS = (
    TilePhoto("astronaut", "Astronaut Eileen Collins, NASA Great Images database; public domain."),
    TilePhoto(
        "coffee",
        "Coffee cup, courtesy of Pikolo Espresso Bar; CC0 by the photographer, Rachel Michetti.",
    ),
    TilePhoto("chelsea", "Chelsea the cat; CC0 by the photographer, Stefan van der Walt."),
    TilePhoto("rocket", "Falcon 9 launching DSCOVR, by SpaceX; released into the public domain."),
    TilePhoto("camera", "Grey-level camera photo; CC0 by the photographer, Lav Varshney."),
    TilePhoto(
        "coins",
        "Greek coins from Pompeii, Brooklyn Museum Collection; no known copyright restrictions.",
    ),
    TilePhoto(
        "cell",
        "Cell floating in saline, a quantitative phase image (Paul Müller et al.); CC0.",
    ),
    TilePhoto(
        "immunohistochemistry",
        "IHC staining of colonic glands, Center for Microscopy And Molecular Imaging; "
        "no known copyright restrictions.",
    ),
    TilePhoto(
        "retina",
        "Fundus photograph of a normal left eye, Mikael Häggström (Wikimedia Commons); CC0.",
        inset=0.2,
    ),
    TilePhoto("brick", "Bricks25 from CC0Textures (grey crop by scikit-image); CC0."),
    TilePhoto("grass", "Grass 01 by linolafett (DeviantArt; grey crop by scikit-image); CC0."),
    TilePhoto(
        "clock",
        "Motion-blurred wall clock; public domain by the photographer, Stefan van der Walt.",
    ),
)
MOSAIC_GRID = (12, 4)
"""Tiles per wall, (across, up)."""
MOSAIC_TILE = 128
"""Side of a tile in pixels: a wall texture is 1536x512."""
MOSAIC_CROP = (0.15, 0.45)
"""Side of a tile's square crop, as a fraction of its photo's shorter side (uniform)."""
MOSAIC_GAIN = (0.6, 1.4)
"""Range of the random gain on each colour channel of a tile (uniform)."""
MOSAIC_HUE_MARGIN = 30.0
"""Least CIELAB hue difference (degrees) of a saturated tile's mean colour from the goal's
yellow and amber and the obstacle's blue (hue, not distance: the light darkens a wall
and the goal alike, which moves L* but keeps the hue)."""
MOSAIC_GREY_CHROMA = 15.0
"""A tile's mean colour of at most this CIELAB chroma is grey enough to take any hue."""
MOSAIC_LIGHTNESS = (20.0, 92.0)
"""Range of a tile's mean L*: no near-black tile (the deep field, the retina's rim)."""
MOSAIC_SEED = 8


def _rgb_photo(name: str) -> np.ndarray:
    photo = getattr(skimage.data, name)()
    if photo.ndim == 2:
        photo = np.stack([photo] * 3, axis=-1)
    return photo[..., :3]


def _hue_and_chroma(rgb: np.ndarray) -> tuple[float, float]:
    """CIELAB hue (degrees) and chroma of one RGB colour in [0, 1]."""
    _, a, b = rgb2lab(np.asarray(rgb, float).reshape(1, 1, 3))[0, 0]
    return float(np.degrees(np.arctan2(b, a))), float(np.hypot(a, b))


def _reserved_hues() -> np.ndarray:
    """CIELAB hues (degrees) only the goal and the obstacle may show."""
    colours = (GOAL_RGBA[:3], CHECKER_DARK_RGB, OBSTACLE_RGBA[:3])
    return np.array([_hue_and_chroma(rgb)[0] for rgb in colours])


def _draw_tile(
    photo: np.ndarray, inset: float, reserved: np.ndarray, rng: np.random.Generator
) -> np.ndarray | None:
    """A random tile of ``photo``, or None if its mean colour has a hue of ``reserved``
    (the goal's or the obstacle's) or is too dark or too light."""
    rows, columns = photo.shape[:2]
    row_low, column_low = round(inset * rows), round(inset * columns)
    free_rows, free_columns = rows - 2 * row_low, columns - 2 * column_low
    side = round(rng.uniform(*MOSAIC_CROP) * min(rows, columns))
    row0 = row_low + int(rng.integers(free_rows - side + 1))
    column0 = column_low + int(rng.integers(free_columns - side + 1))
    crop = photo[row0 : row0 + side, column0 : column0 + side] * rng.uniform(*MOSAIC_GAIN, size=3)
    mean = np.clip(crop, 0, 255).mean(axis=(0, 1)) / 255
    hue, chroma = _hue_and_chroma(mean)
    difference = np.abs((reserved - hue + 180) % 360 - 180)
    if chroma > MOSAIC_GREY_CHROMA and difference.min() < MOSAIC_HUE_MARGIN:
        return None
    lightness = rgb2lab(mean.reshape(1, 1, 3))[0, 0, 0]
    if not MOSAIC_LIGHTNESS[0] <= lightness <= MOSAIC_LIGHTNESS[1]:
        return None
    tile = resize(
        crop, (MOSAIC_TILE, MOSAIC_TILE), order=3, anti_aliasing=True, preserve_range=True
    )
    return np.rint(np.clip(tile, 0, 255)).astype(np.uint8)


def make_mosaics(seed: int = MOSAIC_SEED) -> dict[str, np.ndarray]:
    """The mosaic wall textures: ``wall_texture(side, "mosaic")`` -> RGB ``uint8`` array.

    Every wall holds ``MOSAIC_GRID`` tiles; each wall's tiles take the photos of
    ``MOSAIC_PHOTOS`` in a fresh shuffled order, four times round, so every photo shows
    four times on every wall, each time at another crop, scale and colour gain.
    """
    rng = np.random.default_rng(seed)
    photos = [(_rgb_photo(source.photo), source.inset) for source in MOSAIC_PHOTOS]
    reserved = _reserved_hues()
    across, up = MOSAIC_GRID
    textures = {}
    for side in WALL_SIDES:
        order = np.concatenate(
            [rng.permutation(len(photos)) for _ in range(-(-across * up // len(photos)))]
        )
        wall = np.zeros((up * MOSAIC_TILE, across * MOSAIC_TILE, 3), np.uint8)
        for index in range(across * up):
            photo, inset = photos[order[index]]
            for _ in range(1000):
                tile = _draw_tile(photo, inset, reserved, rng)
                if tile is not None:
                    break
            else:
                raise RuntimeError(f"no admissible tile from {MOSAIC_PHOTOS[order[index]].photo}")
            row, column = divmod(index, across)
            wall[
                row * MOSAIC_TILE : (row + 1) * MOSAIC_TILE,
                column * MOSAIC_TILE : (column + 1) * MOSAIC_TILE,
            ] = tile
        textures[wall_texture(side, "mosaic")] = wall
    return textures


@dataclass(frozen=True)
class NoiseTexture:
    """One image of the named variations: blurred coloured noise."""

    file_name: str
    """PNG file name under ``assets/textures/variations/``."""
    size: tuple[int, int]
    """Stored (width, height) in pixels."""
    cells: int
    """Random colours across the width (the blobs' scale: 512 / cells pixels)."""


NOISE_TEXTURES = (
    NoiseTexture("noise_wall.png", (512, 256), 16),
    NoiseTexture("noise_floor.png", (256, 256), 24),
)
NOISE_SEED = 34
"""Seed of the variations' noise (issue 34)."""


def make_noise_textures(seed: int = NOISE_SEED) -> dict[str, np.ndarray]:
    """The variations' images: ``variations/<file_name>`` -> RGB ``uint8`` array, each a grid
    of uniform random colours enlarged bicubically (smooth blobs of every hue)."""
    rng = np.random.default_rng(seed)
    textures = {}
    for noise in NOISE_TEXTURES:
        width, height = noise.size
        grid = rng.uniform(0, 255, (max(1, noise.cells * height // width), noise.cells, 3))
        smooth = resize(grid, (height, width), order=3, preserve_range=True)
        textures[f"{VARIATION_TEXTURE_SUBDIR}/{noise.file_name}"] = np.clip(
            np.rint(smooth), 0, 255
        ).astype(np.uint8)
    return textures


def make_texture(source: TextureSource) -> np.ndarray:
    """Return the texture of ``source`` as an RGB ``uint8`` array of shape (h, w, 3)."""
    if not 0.0 <= source.top <= 1.0:
        raise ValueError(f"crop top must lie in [0, 1], got {source.top!r}")
    photo = _rgb_photo(source.photo)
    width, height = source.size
    rows, columns = photo.shape[:2]
    crop_columns = min(columns, round(rows * width / height))
    crop_rows = round(crop_columns * height / width)
    row0 = round(source.top * (rows - crop_rows))
    column0 = (columns - crop_columns) // 2
    crop = photo[row0 : row0 + crop_rows, column0 : column0 + crop_columns]
    resized = resize(crop, (height, width), order=3, anti_aliasing=True, preserve_range=True)
    return np.clip(np.rint(resized), 0, 255).astype(np.uint8)


def png_bytes(image: np.ndarray) -> bytes:
    """Encode ``image`` as an optimised PNG."""
    buffer = io.BytesIO()
    Image.fromarray(image).save(buffer, format="PNG", optimize=True)
    return buffer.getvalue()


def attribution_text() -> str:
    """The ``ATTRIBUTION.md`` that sits beside the textures."""
    lines = [
        "# Texture attribution",
        "",
        "Made by `scripts/make_textures.py` from photos bundled in scikit-image",
        "(`skimage.data`; credits and licences as the scikit-image docstrings give them).",
        "Walls: 2:1 crop at 512x256; floor: square crop at 512x512; bicubic resampling.",
        "",
        "| File | Photo | Credit and licence |",
        "| --- | --- | --- |",
    ]
    for source in TEXTURES:
        lines.append(f"| `{source.file_name}` | `{source.photo}` | {source.credit} |")
    across, up = MOSAIC_GRID
    files = ", ".join(f"`{wall_texture(side, 'mosaic')}`" for side in WALL_SIDES)
    lines += [
        "",
        '## Mosaic walls (`walls="mosaic"`)',
        "",
        f"Files {files}.",
        "",
        f"Each is {across * MOSAIC_TILE}x{up * MOSAIC_TILE}, a grid of {across} x {up} tiles "
        f"of {MOSAIC_TILE}x{MOSAIC_TILE}, each a random",
        "square crop (bicubic) of one of the photos below times a random gain per colour",
        f"channel in [{MOSAIC_GAIN[0]}, {MOSAIC_GAIN[1]}] (seed {MOSAIC_SEED}); "
        "every photo shows on every wall.",
        "",
        "| Photo | Credit and licence |",
        "| --- | --- |",
    ]
    for source in MOSAIC_PHOTOS:
        lines.append(f"| `{source.photo}` | {source.credit} |")
    files = ", ".join(f"`{VARIATION_TEXTURE_SUBDIR}/{noise.file_name}`" for noise in NOISE_TEXTURES)
    lines += [
        "",
        "## The named variations' images (docs/variations.md)",
        "",
        f"Files {files}: blurred coloured noise made by the script (numpy seed {NOISE_SEED}),",
        "no photo; no rights reserved.",
    ]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """Write the textures and their attribution."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, default=TEXTURE_DIR, help="output folder")
    arguments = parser.parse_args(argv)
    outputs = {source.file_name: png_bytes(make_texture(source)) for source in TEXTURES}
    outputs.update({name: png_bytes(image) for name, image in make_mosaics().items()})
    outputs.update({name: png_bytes(image) for name, image in make_noise_textures().items()})
    outputs["ATTRIBUTION.md"] = attribution_text().encode()
    for name, data in outputs.items():
        (arguments.out / name).parent.mkdir(parents=True, exist_ok=True)
        (arguments.out / name).write_bytes(data)
        print(f"wrote {arguments.out / name} ({len(data) / 1024:.0f} KiB)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
