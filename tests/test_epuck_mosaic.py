"""The mosaic walls of the e-puck arena (``walls="mosaic"``; sim/arena.py, docs/epuck.md)."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from experiments import make_textures
from experiments.epuck import EpuckTask
from sim import arena
from sim.epuck import EpuckServoEnv
from sim.rendering import import_mujoco

mujoco = import_mujoco()

WALLS = [f"wall_{side}" for side in arena.WALL_SIDES]
MOSAIC_SHAPE = (  # (height, width) of a mosaic wall texture
    make_textures.MOSAIC_GRID[1] * make_textures.MOSAIC_TILE,
    make_textures.MOSAIC_GRID[0] * make_textures.MOSAIC_TILE,
)


def wall_texture_shapes(model) -> dict[str, tuple[int, int]]:
    """(height, width) of the texture each wall geom's material shows."""
    shapes = {}
    for name in WALLS:
        texture = model.mat_texid[model.geom(name).matid[0]][mujoco.mjtTextureRole.mjTEXROLE_RGB]
        shapes[name] = (int(model.tex_height[texture]), int(model.tex_width[texture]))
    return shapes


def test_mosaic_arena_builds_with_the_mosaic_textures_on_its_walls():
    objects = {item.name: item for item in arena.arena_objects("mosaic")}
    assert [objects[name].texture for name in WALLS] == [f"mosaic/{name}.png" for name in WALLS]
    default = {item.name: item for item in arena.arena_objects()}
    assert set(objects) == set(default)  # the same room: only the walls' pictures change
    for name, item in default.items():
        if name not in WALLS:
            assert objects[name] == item, name
    assert set(wall_texture_shapes(arena.load_arena_model("mosaic")).values()) == {MOSAIC_SHAPE}
    assert set(wall_texture_shapes(arena.load_arena_model()).values()) == {(256, 512)}


def test_mosaic_views_differ_from_the_photos_at_the_same_pose_but_not_the_obstacle():
    pose = (-0.25, 0.0, 0.0)  # facing the obstacle, walls either side of it
    images = {}
    for walls in arena.WALL_STYLES:
        env = EpuckServoEnv(walls=walls)
        images[walls] = env.reset(seed=0, options={"pose": pose})[0]["image"]
        assert env.walls == walls
        env.close()
    photos, mosaic = images["photos"], images["mosaic"]
    assert photos.shape == mosaic.shape == (240, 320, 3)
    assert np.abs(photos.astype(int) - mosaic.astype(int)).mean() > 5
    np.testing.assert_array_equal(photos[100:140, 140:180], mosaic[100:140, 140:180])


@pytest.mark.parametrize(
    "make",
    [
        lambda: arena.arena_objects("tiles"),
        lambda: arena.build_arena("tiles"),
        lambda: EpuckServoEnv(walls="tiles"),
        lambda: EpuckTask(walls="tiles"),
    ],
    ids=["arena_objects", "build_arena", "env", "task"],
)
def test_an_unknown_wall_style_is_refused_naming_the_choices(make):
    with pytest.raises(ValueError, match=r"walls must be one of \('photos', 'mosaic'\).*'tiles'"):
        make()


def test_the_task_passes_its_walls_to_the_env_and_defaults_to_the_photos():
    assert EpuckTask().walls == "photos"
    env = EpuckTask(walls="mosaic").make_env()
    assert env.unwrapped.walls == "mosaic"
    env.close()


def test_mosaic_texture_files_exist_modest_and_attributed():
    attribution = (arena.TEXTURE_DIR / "ATTRIBUTION.md").read_text()
    for side in arena.WALL_SIDES:
        name = arena.wall_texture(side, "mosaic")
        path = arena.TEXTURE_DIR / name
        assert path.is_file(), path
        assert path.stat().st_size < 2_000_000
        with Image.open(path) as image:
            assert image.mode == "RGB" and image.size[::-1] == MOSAIC_SHAPE
        assert f"`{name}`" in attribution
    for source in make_textures.MOSAIC_PHOTOS:
        assert f"| `{source.photo}` | {source.credit} |" in attribution


def test_no_mosaic_tile_takes_the_goals_or_the_obstacles_hue():
    reserved = make_textures._reserved_hues()
    tile = make_textures.MOSAIC_TILE
    for side in arena.WALL_SIDES:
        with Image.open(arena.TEXTURE_DIR / arena.wall_texture(side, "mosaic")) as image:
            wall = np.asarray(image, dtype=float) / 255
        tiles = wall.reshape(wall.shape[0] // tile, tile, wall.shape[1] // tile, tile, 3)
        for mean in tiles.mean(axis=(1, 3)).reshape(-1, 3):
            hue, chroma = make_textures._hue_and_chroma(mean)
            difference = np.abs((reserved - hue + 180) % 360 - 180).min()
            # the stored tile is the resized crop: allow a little slack on the drawn rule
            assert chroma <= make_textures.MOSAIC_GREY_CHROMA + 2 or difference >= (
                make_textures.MOSAIC_HUE_MARGIN - 3
            ), (side, hue, chroma)
