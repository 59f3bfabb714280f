"""Image sources (docs/image_sources.md): natural scenes, generated objects, COIL-100 loader."""

from __future__ import annotations

import socket

import cv2
import numpy as np
import pytest

from sim import coil, image_sources, objects, scenes

# ----------------------------------------------------------------- scenes


def test_every_scene_loads_offline_as_rgb(monkeypatch):
    def no_network(*args, **kwargs):
        raise AssertionError("scenes must load from the installed wheel, without network")

    monkeypatch.setattr(socket.socket, "connect", no_network)
    scenes._photo.cache_clear()  # really read the files again, with the network blocked
    names = scenes.list_scenes()
    assert len(names) >= 16
    assert names == list(scenes.SCENES) == scenes.list_scenes()  # stable order
    for name in names:
        image = scenes.load_scene(name)
        assert image.shape == (480, 640, 3), name
        assert image.dtype == np.uint8, name
        assert image.std() > 10, name  # a picture, not a blank
        assert scenes.SCENES[name], name  # every scene has an attribution


def test_first_sixteen_scenes_are_distinct_and_rich_in_sift_keypoints():
    sift = cv2.SIFT_create()
    names = scenes.list_scenes()[:16]
    images = [scenes.load_scene(name) for name in names]
    for name, image in zip(names, images, strict=True):
        keypoints = sift.detect(cv2.cvtColor(image, cv2.COLOR_RGB2GRAY), None)
        assert len(keypoints) >= 90, name
    flat = np.stack(images).reshape(16, -1).astype(np.int16)
    for i in range(16):
        for j in range(i + 1, 16):
            assert np.abs(flat[i] - flat[j]).mean() > 10, (i, j)


def test_scene_size_is_width_height_and_grey_photos_become_rgb():
    image = scenes.load_scene("camera", size=(100, 50))
    assert image.shape == (50, 100, 3)
    assert np.array_equal(image[..., 0], image[..., 1])
    assert np.array_equal(image[..., 1], image[..., 2])
    colour = scenes.load_scene("astronaut", size=(64, 64))
    assert not np.array_equal(colour[..., 0], colour[..., 2])


def test_load_scene_returns_a_new_writable_array():
    first = scenes.load_scene("coffee", size=(64, 48))
    first[:] = 0
    assert scenes.load_scene("coffee", size=(64, 48)).any()


def test_unknown_scene_or_bad_size_raises():
    with pytest.raises(ValueError, match="valid names are astronaut"):
        scenes.load_scene("lena")
    with pytest.raises(ValueError, match="positive"):
        scenes.load_scene("coffee", size=(0, 480))


def test_transformed_views_are_deterministic_for_a_seed_and_differ_from_the_image():
    image = scenes.load_scene("chelsea", size=(160, 120))
    views = scenes.transformed_views(image, 5, np.random.default_rng(7))
    again = scenes.transformed_views(image, 5, np.random.default_rng(7))
    other = scenes.transformed_views(image, 5, np.random.default_rng(8))
    assert len(views) == 5
    for view, view_again, view_other in zip(views, again, other, strict=True):
        assert view.shape == image.shape and view.dtype == image.dtype
        assert np.array_equal(view, view_again)
        assert not np.array_equal(view, view_other)
        assert np.abs(view.astype(int) - image).mean() > 5  # a major transformation
    assert all(not np.array_equal(views[0], view) for view in views[1:])


def test_transformed_views_with_no_freedom_are_the_image():
    image = scenes.load_scene("coins", size=(80, 60))
    (view,) = scenes.transformed_views(
        image,
        1,
        np.random.default_rng(0),
        max_shift=0.0,
        scale_range=(1.0, 1.0),
        max_rotation_deg=0.0,
    )
    assert np.array_equal(view, image)


def test_transformed_views_keep_grey_and_single_channel_shapes():
    grey = scenes.load_scene("brick", size=(40, 30))[..., 0]
    for image in (grey, grey[..., None]):
        (view,) = scenes.transformed_views(image, 1, np.random.default_rng(1))
        assert view.shape == image.shape


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        ({"n_views": 0}, "n_views"),
        ({"max_shift": 1.0}, "max_shift"),
        ({"scale_range": (1.2, 0.8)}, "scale_range"),
        ({"scale_range": (0.0, 1.0)}, "scale_range"),
        ({"max_rotation_deg": -1.0}, "max_rotation_deg"),
    ],
)
def test_transformed_views_reject_bad_arguments(arguments, message):
    image = np.zeros((10, 10, 3), np.uint8)
    options = {"n_views": 1, **arguments}
    with pytest.raises(ValueError, match=message):
        scenes.transformed_views(image, rng=np.random.default_rng(0), **options)


def test_scene_views_follow_the_seed():
    first = scenes.scene_views("rocket", 2, seed=3, size=(80, 60))
    second = scenes.scene_views("rocket", 2, seed=3, size=(80, 60))
    assert [view.shape for view in first] == [(60, 80, 3)] * 2
    assert all(np.array_equal(a, b) for a, b in zip(first, second, strict=True))


# ---------------------------------------------------------------- objects


@pytest.fixture(scope="module")
def shared_cache(tmp_path_factory):
    """One cache for the tests that only read objects, so each object renders once."""
    return tmp_path_factory.mktemp("objects-cache")


@pytest.fixture
def object_cache(shared_cache, monkeypatch):
    monkeypatch.setenv("SACCADE_TREE_CACHE", str(shared_cache))
    return shared_cache / "objects-v1"


def test_object_views_are_black_background_rgb_turntable_images(object_cache):
    views = objects.object_views(0)
    assert views.shape == (objects.N_VIEWS, 128, 128, 3) and views.dtype == np.uint8
    corners = views[:, [0, 0, -1, -1], [0, -1, 0, -1]]
    assert corners.max() <= 5  # black background
    foreground = views.max(axis=3) > 10
    for view in foreground:  # centred, filling most of the frame, never cut off
        rows, columns = np.nonzero(view)
        extent = max(np.ptp(rows), np.ptp(columns)) + 1
        assert 0.5 * 128 <= extent <= 0.95 * 128
        assert not (view[[0, -1]].any() or view[:, [0, -1]].any())
        assert abs(rows.mean() - 63.5) < 20 and abs(columns.mean() - 63.5) < 20
    assert np.abs(views[0].astype(int) - views[18]).mean() > 3  # the turntable turns


def test_objects_differ_and_have_sift_keypoints(object_cache):
    images = [objects.object_image(index) for index in range(3)]
    sift = cv2.SIFT_create()
    for image in images:
        assert len(sift.detect(cv2.cvtColor(image, cv2.COLOR_RGB2GRAY), None)) >= 10
    for i in range(3):
        for j in range(i + 1, 3):
            assert np.abs(images[i].astype(int) - images[j]).mean() > 5


def test_views_select_angles_and_dataset_stacks_objects(object_cache):
    every = objects.object_views(1)
    assert np.array_equal(objects.object_views(1, [9, 0]), every[[9, 0]])
    assert np.array_equal(objects.object_image(1, view=5), every[5])
    dataset = objects.object_dataset(n_objects=2, views=(0, 36))
    assert dataset.shape == (2, 2, 128, 128, 3)
    assert np.array_equal(dataset[1], every[[0, 36]])
    assert np.array_equal(dataset[0, 0], objects.object_image(0))


def test_views_come_from_the_cache_once_rendered(object_cache, monkeypatch):
    rendered = objects.object_views(0)
    assert (object_cache / "obj000.npz").is_file()
    assert not list(object_cache.glob("*.tmp"))  # atomic write leaves no temporary file

    def no_rendering(index):
        raise AssertionError("a cached object must not be rendered again")

    monkeypatch.setattr(objects, "_render_views", no_rendering)
    assert np.array_equal(objects.object_views(0), rendered)


def test_rendering_is_deterministic(object_cache, tmp_path, monkeypatch):
    cached = objects.object_views(2)
    monkeypatch.setenv("SACCADE_TREE_CACHE", str(tmp_path))  # empty cache: render again
    assert np.array_equal(objects.object_views(2), cached)


@pytest.mark.parametrize("damage", ["garbage", "truncated", "stale", "wrong shape"])
def test_corrupt_or_stale_cache_file_is_rendered_again(damage, tmp_path, monkeypatch):
    monkeypatch.setenv("SACCADE_TREE_CACHE", str(tmp_path))
    good = objects.object_views(3)
    path = objects.cache_dir() / "obj003.npz"
    with np.load(path) as archive:
        fingerprint = archive["fingerprint"]
    if damage == "garbage":
        path.write_bytes(b"not an npz file")
    elif damage == "truncated":
        path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    elif damage == "stale":  # made by another object design or MuJoCo version
        np.savez_compressed(path, views=np.zeros_like(good), fingerprint=np.array("older design"))
    else:
        np.savez_compressed(
            path, views=np.zeros((2, 128, 128, 3), np.uint8), fingerprint=fingerprint
        )
    assert np.array_equal(objects.object_views(3), good)
    with np.load(path) as archive:  # and the file is repaired
        assert np.array_equal(archive["views"], good)
        assert archive["fingerprint"] == fingerprint


@pytest.mark.parametrize("index", [-1, 100, 1.5, True, "0"])
def test_bad_object_index_raises(index, object_cache):
    with pytest.raises(ValueError, match="object index"):
        objects.object_views(index)


@pytest.mark.parametrize("views", [[72], [-1], [0.0]])
def test_bad_view_raises(views, object_cache):
    with pytest.raises(ValueError, match="view"):
        objects.object_views(0, views)


@pytest.mark.parametrize("n_objects", [0, 101, 2.0])
def test_bad_dataset_size_raises(n_objects, object_cache):
    with pytest.raises(ValueError, match="n_objects"):
        objects.object_dataset(n_objects=n_objects)


def test_object_design_depends_on_the_index_only():
    assert objects.object_xml(5) == objects.object_xml(5)
    assert objects.object_xml(5) != objects.object_xml(6)


# ------------------------------------------------------------------- COIL


def write_fake_coil(folder, object_numbers=(1, 2, 3), angles=(0, 5)):
    """Tiny COIL-100 look-alike: object i at angle a is one colour, written as BGR PNG."""
    folder.mkdir(parents=True, exist_ok=True)
    for obj in object_numbers:
        for angle in angles:
            rgb = np.zeros((128, 128, 3), np.uint8)
            rgb[..., 0] = 200  # red in RGB
            rgb[..., 1] = obj * 10
            rgb[..., 2] = angle
            assert cv2.imwrite(str(folder / f"obj{obj}__{angle}.png"), rgb[..., ::-1])
    return folder


def test_load_coil_reads_rgb_images_in_the_requested_order(tmp_path):
    folder = write_fake_coil(tmp_path / "coil-100")
    images = coil.load_coil(folder, objects=[3, 1], angles=(5, 0))
    assert images.shape == (2, 2, 128, 128, 3) and images.dtype == np.uint8
    assert (images[..., 0] == 200).all()  # converted from OpenCV's BGR
    assert images[0, 0, 0, 0].tolist() == [200, 30, 5]
    assert images[1, 1, 0, 0].tolist() == [200, 10, 0]
    assert coil.coil_objects(folder) == [1, 2, 3]
    assert coil.load_coil(str(folder), objects=[2]).shape == (1, 1, 128, 128, 3)


def test_load_coil_names_a_missing_folder(tmp_path):
    with pytest.raises(FileNotFoundError, match="nowhere.*does not exist.*obj\\{i\\}__\\{angle\\}"):
        coil.load_coil(tmp_path / "nowhere", objects=[1])


def test_load_coil_rejects_a_file_as_folder(tmp_path):
    path = tmp_path / "coil.zip"
    path.write_bytes(b"zip")
    with pytest.raises(NotADirectoryError, match="coil.zip"):
        coil.load_coil(path, objects=[1])


def test_load_coil_names_an_empty_folder(tmp_path):
    with pytest.raises(FileNotFoundError, match="is empty"):
        coil.load_coil(tmp_path, objects=[1])


def test_load_coil_names_a_folder_without_coil_files(tmp_path):
    (tmp_path / "readme.txt").write_text("not COIL")
    with pytest.raises(FileNotFoundError, match=r"no files matching obj\*__\*\.png.*readme.txt"):
        coil.load_coil(tmp_path, objects=[1])
    with pytest.raises(FileNotFoundError, match="obj"):
        coil.coil_objects(tmp_path)


def test_load_coil_names_every_missing_file(tmp_path):
    folder = write_fake_coil(tmp_path)
    with pytest.raises(
        FileNotFoundError,
        match=r"lacks 3 requested file\(s\): obj3__10.png, obj4__0.png, obj4__10.png",
    ):
        coil.load_coil(folder, objects=[3, 4], angles=(0, 10))
    with pytest.raises(FileNotFoundError, match=r"lacks 97 .* and 87 more"):
        coil.load_coil(folder)  # all 100 objects by default


def test_load_coil_names_an_undecodable_or_wrongly_sized_image(tmp_path):
    folder = write_fake_coil(tmp_path)
    (folder / "obj2__0.png").write_bytes(b"not a png")
    with pytest.raises(ValueError, match="cannot decode .*obj2__0.png"):
        coil.load_coil(folder, objects=[2])
    cv2.imwrite(str(folder / "obj3__0.png"), np.zeros((64, 64, 3), np.uint8))
    with pytest.raises(ValueError, match="obj3__0.png is 64 x 64"):
        coil.load_coil(folder, objects=[3])


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        ({"objects": [0]}, "objects"),
        ({"objects": [101]}, "objects"),
        ({"objects": []}, "objects"),
        ({"objects": [1], "angles": (7,)}, "angles"),
        ({"objects": [1], "angles": (360,)}, "angles"),
    ],
)
def test_load_coil_rejects_bad_objects_and_angles(arguments, message, tmp_path):
    folder = write_fake_coil(tmp_path)
    with pytest.raises(ValueError, match=message):
        coil.load_coil(folder, **arguments)


# ---------------------------------------------------- the environments' door


def test_source_counts_and_indices():
    assert image_sources.IMAGE_SOURCES == ("objects", "coil", "scenes")
    assert image_sources.source_image_count("objects") == objects.N_OBJECTS == 100
    assert image_sources.source_image_count("coil", coil_dir="/any") == 100
    assert image_sources.source_image_count("scenes") == image_sources.N_SOURCE_SCENES == 16
    assert image_sources.N_SOURCE_SCENES <= len(scenes.list_scenes())
    with pytest.raises(ValueError, match="needs coil_dir"):
        image_sources.source_image_count("coil")
    with pytest.raises(ValueError, match="image_source must be one of"):
        image_sources.load_source_images("photos", [0])
    with pytest.raises(ValueError, match=r"outside 0..15 of 'scenes'"):
        image_sources.load_source_images("scenes", [16])


def test_scene_views_do_not_depend_on_the_other_scenes_loaded():
    alone = image_sources.load_source_images("scenes", [3], n_views=2, image_seed=1)
    together = image_sources.load_source_images("scenes", [0, 3], n_views=2, image_seed=1)
    assert alone.shape == (1, 2, 480, 640, 3) and alone.dtype == np.uint8
    np.testing.assert_array_equal(together[1], alone[0])
    other_seed = image_sources.load_source_images("scenes", [3], n_views=2, image_seed=2)
    assert not np.array_equal(other_seed, alone)


def test_coil_images_come_from_the_folder_by_index(tmp_path):
    folder = write_fake_coil(tmp_path, object_numbers=(1, 2), angles=(0, 5))
    images = image_sources.load_source_images("coil", [1, 0], views=(1,), coil_dir=folder)
    np.testing.assert_array_equal(images, coil.load_coil(folder, objects=[2, 1], angles=[5]))
