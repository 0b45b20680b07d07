"""Cube atlases are stored at the size their source needs (blender/images.py ``cube_atlas``).

An 8-bit cube becomes a byte image packed as the PNG of its texels (core.png, the writer of the
8-bit 2D textures), which reads back as exactly k/255 after a save and reopen; a cube of float16
texels (RGBA16161616F) a half-float EXR, any other float cube a 32-bit EXR, both exact.
"""

from __future__ import annotations

import numpy as np
import pytest

from source_phong_addon.core.png import encode_png
from source_phong_addon.core.texture import Texture

N = 32  # face size: 6 x 32 x 32 texels, small enough for a quick save and reopen


def _cube(faces: np.ndarray, fmt: str, space: str = "sRGB", name: str = "t/cube") -> Texture:
    return Texture(name, "envmap", space, faces[:1].copy(), source_file=name, format=fmt, cube_faces=faces[None])


def _byte_faces(seed: int = 0) -> np.ndarray:
    k = np.random.default_rng(seed).integers(0, 256, (6, N, N, 4))
    return (k / 255.0).astype(np.float32)  # as vtf.decode: RGBA8888 bytes scaled by 1/255


def _atlas_faces(img) -> np.ndarray:
    """The atlas's texels as (6, H, W, 4): face f's D3D row r at Blender row f * H + r."""
    w, h = (int(v) for v in img.size)
    px = np.empty(w * h * 4, np.float32)
    img.pixels.foreach_get(px)
    return px.reshape(6, h // 6, w, 4)


def _assert_bytes(px: np.ndarray, faces: np.ndarray) -> None:
    """``px`` holds the bytes k of ``faces`` (= k/255): Blender's float view of a byte image is
    k * (1/255) in float32, within one float32 ulp of k/255, so k itself is compared exactly."""
    assert np.array_equal(np.rint(px * 255.0), np.rint(faces * 255.0))
    np.testing.assert_array_max_ulp(px, faces, maxulp=1)


def _reopen(bpy, tmp_path, name: str):
    bpy.data.images[name].use_fake_user = True  # no material uses it here: keep it in the file
    path = tmp_path / "cube.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path), compress=False)
    bpy.ops.wm.read_factory_settings(use_empty=True)  # nothing survives in memory
    bpy.ops.wm.open_mainfile(filepath=str(path))
    return bpy.data.images[name]


@pytest.mark.parametrize("batched", [False, True])
def test_8bit_cube_atlas_is_its_png_and_survives_save(empty_scene, tmp_path, batched):
    import bpy

    from source_phong_addon.blender import images

    faces = _byte_faces()
    tex = _cube(faces, "RGBA8888")
    if batched:  # the batch import path: the PNG is encoded on the pool (this small cube only
        images_defer = images.DEFER_TEXELS  # with the bar lowered for the test)
        images.DEFER_TEXELS = 1
        try:
            with images.batch(workers=2):
                img = images.cube_atlas(tex)
        finally:
            images.DEFER_TEXELS = images_defer
    else:
        img = images.cube_atlas(tex)
    assert not img.is_float and img.packed_file is not None
    assert img.colorspace_settings.name == "Non-Color" and img[images.CUBE_DECODE] == "sRGB"
    # the packed file is the PNG of the texels themselves: PNG row 0 is the atlas's top row
    k = np.rint(faces * 255.0).astype(np.uint8)
    png = encode_png(np.ascontiguousarray(k.reshape(6 * N, N, 4)[::-1]))
    assert img.packed_file.size == len(png)
    assert img.packed_file.size < 6 * N * N * 4 + 1024  # a byte per channel (random: incompressible)
    _assert_bytes(_atlas_faces(img), faces)
    name = img.name
    again = _reopen(bpy, tmp_path, name)
    assert not again.is_float
    _assert_bytes(_atlas_faces(again), faces)  # exactly the bytes k after the reopen


def test_half_float_cube_atlas_is_half_exr_and_exact(empty_scene, tmp_path):
    import bpy

    from source_phong_addon.blender import images

    rng = np.random.default_rng(1)  # HDR: above 1 and below 0, as RGBA16161616F decodes
    faces = (rng.random((6, N, N, 4)) * 40.0 - 4.0).astype(np.float16).astype(np.float32)
    img = images.cube_atlas(_cube(faces, "RGBA16161616F", "raw"))
    assert img.is_float and img.packed_file is not None
    assert img.packed_file.size < faces.nbytes * 0.6  # half floats: 8 bytes a texel, not 16
    assert np.array_equal(_atlas_faces(img), faces)
    again = _reopen(bpy, tmp_path, img.name)
    assert again.is_float and np.array_equal(_atlas_faces(again), faces)


def test_float32_cube_atlas_keeps_every_bit(empty_scene, tmp_path):
    import bpy

    from source_phong_addon.blender import images

    faces = _byte_faces(2) * np.float32(1.0 / 3.0) + np.float32(1e-4)  # not float16 values
    assert not np.array_equal(faces.astype(np.float16).astype(np.float32), faces)
    img = images.cube_atlas(_cube(faces, "RGBA32323232F", "raw"))
    assert img.is_float and img.packed_file.size > faces.nbytes * 0.6  # 32-bit EXR
    again = _reopen(bpy, tmp_path, img.name)
    assert np.array_equal(_atlas_faces(again), faces)


def test_half_exact_check():
    from source_phong_addon.blender.images import _half_exact

    assert _half_exact(np.array([0.0, -2.5, 65504.0, 1.0 / 1024.0], np.float32))
    assert not _half_exact(np.array([0.1], np.float32))
    assert not _half_exact(np.array([65520.0], np.float32))  # rounds to inf in float16
    assert not _half_exact(np.array([3.4e38], np.float32))  # a non-finite texel made finite
