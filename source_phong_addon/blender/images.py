"""core ``Texture`` -> Blender image, without per-texel Python.

Images hold the texels exactly as stored. Textures decoded from an 8-bit-per-channel VTF format
(every value is k/255) become PNG files packed into the .blend (``core.png``: encoded from the
decoded array, no per-texel Python), which both engines read back as exactly k/255. Everything
else (float VTFs, PNG/TGA sources) is a full-precision float buffer filled with one
``foreach_set`` (no half floats on the GPU) and packed at once as 32-bit OpenEXR (lossless:
``_pack_float``). Cube atlases follow the same rule, and a float cube of float16 texels is
packed as half-float OpenEXR (``cube_atlas``). Every image is packed when it is created, so every import path (operator,
drag and drop, panel, batch) survives a save and reopen texel for texel. Blender never
converts an in-memory float buffer's colour space, and it would do so in a different order in
each engine for byte images, so the sRGB decode of base textures (spec §2.14) is done by nodes,
on each texel before the bilinear blend (spec Q5; nodes/sampling.py, ``bilinear(srgb=True)``):
every image is tagged Non-Color, and ``image["source_phong_colour_space"]`` records the role's space.
Alpha is channel-packed (never premultiplied: it carries the Phong mask or exponent data, not
coverage). A file used by several materials becomes one image.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from contextlib import contextmanager
from typing import Any

import numpy as np

from ..core.png import encode_png, to_bytes
from ..core.texture import Texture

KEY = "source_phong_texture"
DEFER_TEXELS = 1 << 16  # images at least this big are encoded on the pool inside ``batch()``
_pending: list[tuple[Any, Future]] | None = None  # inside batch(): images waiting for their PNG
_pool: ThreadPoolExecutor | None = None


def image_name(texture: Texture) -> str:
    """A stable image name: the engine path (Blender names are limited to 63 characters)."""
    name = texture.path or texture.source_file or texture.role
    return name[-63:]


def image_key(texture: Texture) -> str:
    return f"{texture.source_file or texture.path}|{texture.colour_space}|{texture.size}"


def texture_image(texture: Texture, frame: int = 0) -> Any:
    """The bpy image of ``texture`` (created once per file and colour space, then shared)."""
    import bpy

    key = image_key(texture)
    name = image_name(texture)
    for candidate in (bpy.data.images.get(name), *_images_by_key(bpy, key)):
        if candidate is not None and candidate.get(KEY) == key:
            return candidate
    w, h = texture.size
    byte = is_8bit(texture)
    img = bpy.data.images.new(name, width=w, height=h, alpha=True, float_buffer=not byte)
    img[KEY] = key
    img["source_phong_colour_space"] = texture.colour_space
    texels = texture.pixels[frame % texture.frames]
    if byte:  # a PNG, row 0 at the top as stored (Blender flips it on reading)
        if _pending is not None and w * h >= DEFER_TEXELS:
            _pending.append((img, _pool.submit(_png_of, texels)))
        else:
            _attach_png(img, _png_of(texels))
        return img
    _set_up(img)
    # core textures store row 0 at the top (D3D); Blender's row 0 is the bottom.
    px = np.ascontiguousarray(texels[::-1], dtype=np.float32)
    img.pixels.foreach_set(px.ravel())
    img.update()
    _pack_float(img)
    return img


def _pack_float(img: Any) -> None:
    """Pack a float image now (OpenEXR, float32: lossless); a generated image left unpacked is
    blank after the .blend is saved and reopened. The path names the file ``unpack`` would write."""
    import bpy

    img.pack()
    img.filepath_raw = "//textures/" + bpy.path.clean_name(img.name) + ".exr"


def _set_up(img: Any) -> None:
    img.colorspace_settings.name = "Non-Color"  # values as stored; decode in nodes (see above)
    img.alpha_mode = "CHANNEL_PACKED"
    if hasattr(img, "use_half_precision"):
        img.use_half_precision = False  # EEVEE would otherwise upload RGBA16F


def _png_of(texels: np.ndarray) -> bytes:
    return encode_png(to_bytes(texels))


def _attach_png(img: Any, data: bytes) -> None:
    """Make ``img`` the packed PNG ``data`` (a file image: Blender decodes it when it is drawn)."""
    _attach_file(img, data, "png", "PNG")


def _attach_file(img: Any, data: bytes, ext: str, file_format: str) -> None:
    import bpy

    img.pack(data=data, data_len=len(data))
    img.source = "FILE"
    img.filepath_raw = "//textures/" + bpy.path.clean_name(img.name) + "." + ext
    img.file_format = file_format
    _set_up(img)


@contextmanager
def batch(workers: int | None = None) -> Iterator[None]:
    """Inside, big PNGs are encoded on a thread pool (zlib releases the GIL) while the caller
    goes on building nodes; every image is complete when the block ends."""
    global _pending, _pool
    if _pending is not None:  # nested: the outer block finishes the work
        yield
        return
    _pending, _pool = [], ThreadPoolExecutor(max_workers=workers or min(4, os.cpu_count() or 1))
    try:
        yield
    finally:
        pending, pool = _pending, _pool
        _pending = _pool = None
        try:
            for img, future in pending:
                data = future.result()
                try:
                    _attach_png(img, data)
                except ReferenceError:  # removed before its PNG was ready: nothing to do
                    pass
        finally:
            pool.shutdown()


def frame_atlas(texture: Texture) -> Any:
    """Every frame of an animated texture in one image, frame 0 at the top and frame k below
    frame k - 1 (``nodes.sampling.bilinear`` with ``frames``); created once, then shared."""
    if texture.frames < 2:
        return texture_image(texture)
    f, h, w, c = texture.pixels.shape
    atlas = dataclasses.replace(
        texture, pixels=texture.pixels.reshape(1, f * h, w, c), path=f"{texture.path}#frames",
        source_file=f"{texture.source_file or texture.path}#frames", cube_faces=None)
    return texture_image(atlas)


# VTF formats whose decoded texels are all k/255 (the 4-6 bit ones expand to 8 bits).
EIGHT_BIT_FORMATS = frozenset({
    "DXT1", "DXT1_ONEBITALPHA", "DXT3", "DXT5", "RGBA8888", "ABGR8888", "RGB888", "BGR888", "RGB565",
    "BGR565", "I8", "IA88", "A8", "ARGB8888", "BGRA8888", "BGRX8888", "BGRA4444", "BGRX5551", "BGRA5551",
    "RGB888_BLUESCREEN", "BGR888_BLUESCREEN", "UV88", "UVWQ8888", "UVLX8888", "ATI1N", "ATI2N",
})


def is_8bit(texture: Texture) -> bool:
    """A byte buffer holds this texture exactly (its VTF format has 8 bits per channel or fewer)."""
    return texture.format.upper() in EIGHT_BIT_FORMATS and not texture.stand_in


def _images_by_key(bpy: Any, key: str) -> list[Any]:
    return [im for im in bpy.data.images if im.get(KEY) == key]


def cube_atlas(texture: Texture, frame: int = 0) -> Any:
    """The envmap cube as one image: the six faces (+X,-X,+Y,-Y,+Z,-Z, core.texture) stacked,
    face f's D3D row r (row 0 at the top of the face) at Blender row f * H + r, so that
    ``nodes.sampling.cube`` addresses texels directly. The texels are stored as decoded, at the
    size their source needs and no more: an 8-bit VTF's (all k/255) as a byte image packed as
    PNG (``_attach_png``, encoded on the pool inside ``batch()``), exactly k/255 in both
    engines; a float cube whose texels are all float16 values (RGBA16161616F) as a half-float
    OpenEXR (``_pack_half``); any other as 32-bit OpenEXR (``_pack_float``). An sRGB-space
    envmap (LDR, spec §2.14) is decoded per texel before filtering, as core.model does for
    cubes, by the lookup (``sampling.cube``, which reads ``CUBE_DECODE``), never here."""
    import bpy

    if texture.cube_faces is None:
        raise ValueError(f"{texture.path}: not a cubemap")
    key = "cube|" + image_key(texture)
    for candidate in _images_by_key(bpy, key):
        return candidate
    src = texture.cube_faces[frame % texture.cube_faces.shape[0]]
    n, h, w, _ = src.shape
    name = ("cube " + image_name(texture))[-63:]
    byte = is_8bit(texture)
    img = bpy.data.images.new(name, width=w, height=n * h, alpha=True, float_buffer=not byte)
    img["source_phong_colour_space"] = texture.colour_space
    img[CUBE_DECODE] = texture.colour_space  # what sampling.cube decodes per texel
    img[KEY] = key
    if byte:
        # One uint8 copy, filled a face at a time; PNG row 0 is the atlas's top (Blender's last
        # row), so the rows go in reverse: face n - 1's last D3D row first.
        atlas = np.empty((n * h, w, 4), np.uint8)
        for f in range(n):
            atlas[(n - 1 - f) * h:(n - f) * h] = to_bytes(src[f])[::-1]
        if _pending is not None and n * h * w >= DEFER_TEXELS:
            _pending.append((img, _pool.submit(encode_png, atlas)))
        else:
            _attach_png(img, encode_png(atlas))
        return img
    # One float32 copy, filled a face at a time (as core.model's _finite_texture: no NaN/inf).
    faces = np.empty((n, h, w, 4), np.float32)
    for f in range(n):
        faces[f] = np.nan_to_num(np.asarray(src[f], dtype=np.float32), nan=0.0, posinf=3.4e38, neginf=-3.4e38)
    _set_up(img)
    img.pixels.foreach_set(faces.ravel())
    img.update()
    if _half_exact(faces):
        del faces
        _pack_half(img)
    else:
        _pack_float(img)
    return img


CUBE_DECODE = "source_phong_cube_decode"  # on cube atlases: "sRGB" = decode each texel in the lookup
HALF_MAX = 65504.0


def _half_exact(px: np.ndarray) -> bool:
    """Every value of ``px`` (float32) is a float16 value: a half-float file holds it exactly."""
    step = 1 << 20  # a chunk at a time: the check costs a fraction of the image, not a copy
    flat = px.reshape(-1)
    for i in range(0, flat.size, step):
        part = flat[i:i + step]
        if np.abs(part).max(initial=0.0) > HALF_MAX or not np.array_equal(part.astype(np.float16), part):
            return False
    return True


def _pack_half(img: Any) -> None:
    """Pack a float image as half-float OpenEXR (ZIP, lossless for float16 values). ``Image.pack``
    always writes 32-bit EXR, so the file is written through a scratch scene's render settings
    (the user's scene is not touched) and its bytes are packed as for ``_attach_png``."""
    import tempfile

    import bpy

    scene = bpy.data.scenes.new("source_phong_exr_half")
    try:
        s = scene.render.image_settings
        s.file_format, s.color_mode, s.color_depth, s.exr_codec = "OPEN_EXR", "RGBA", "16", "ZIP"
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "atlas.exr")
            img.save_render(path, scene=scene)
            with open(path, "rb") as fh:
                data = fh.read()
    finally:
        bpy.data.scenes.remove(scene)
    _attach_file(img, data, "exr", "OPEN_EXR")
