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
"""

from __future__ import annotations

import argparse
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import skimage.data
from PIL import Image
from skimage.transform import resize

from sim.arena import TEXTURE_DIR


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


def make_texture(source: TextureSource) -> np.ndarray:
    """Return the texture of ``source`` as an RGB ``uint8`` array of shape (h, w, 3)."""
    if not 0.0 <= source.top <= 1.0:
        raise ValueError(f"crop top must lie in [0, 1], got {source.top!r}")
    photo = getattr(skimage.data, source.photo)()
    if photo.ndim == 2:
        photo = np.stack([photo] * 3, axis=-1)
    photo = photo[..., :3]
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
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """Write the textures and their attribution."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, default=TEXTURE_DIR, help="output folder")
    arguments = parser.parse_args(argv)
    outputs = {source.file_name: png_bytes(make_texture(source)) for source in TEXTURES}
    outputs["ATTRIBUTION.md"] = attribution_text().encode()
    arguments.out.mkdir(parents=True, exist_ok=True)
    for name, data in outputs.items():
        (arguments.out / name).write_bytes(data)
        print(f"wrote {arguments.out / name} ({len(data) / 1024:.0f} KiB)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
