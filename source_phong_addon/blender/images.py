"""core ``Texture`` -> Blender image, without per-texel Python.

Images are filled with one ``foreach_set`` from the decoded numpy array, holding the texels
exactly as stored: textures decoded from an 8-bit-per-channel VTF format (every value is k/255)
become byte buffers, which both engines read back as exactly k/255 and which pack 4x smaller
(PNG); everything else is a full-precision float buffer (no half floats on the GPU). Blender never
converts an in-memory float buffer's colour space, and it would do so in a different order in
each engine for byte images, so the sRGB decode of base textures (spec §2.14) is done by nodes
after the bilinear lookup, exactly as core.model does (material.py, ``srgb_decode``): every
image is tagged Non-Color, and ``image["source_phong_colour_space"]`` records the role's space.
Alpha is channel-packed (never premultiplied: it carries the Phong mask or exponent data, not
coverage). A file used by several materials becomes one image.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..core.texture import Texture

KEY = "source_phong_texture"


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
    img = bpy.data.images.new(name, width=w, height=h, alpha=True, float_buffer=not is_8bit(texture))
    img.colorspace_settings.name = "Non-Color"  # values as stored; decode in nodes (see above)
    img["source_phong_colour_space"] = texture.colour_space
    img.alpha_mode = "CHANNEL_PACKED"
    if hasattr(img, "use_half_precision"):
        img.use_half_precision = False  # EEVEE would otherwise upload RGBA16F
    # core textures store row 0 at the top (D3D); Blender's row 0 is the bottom.
    px = np.ascontiguousarray(texture.pixels[frame % texture.frames][::-1], dtype=np.float32)
    img.pixels.foreach_set(px.ravel())
    img.update()
    img[KEY] = key
    return img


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
    """The envmap cube as one float image: the six faces (+X,-X,+Y,-Y,+Z,-Z, core.texture) stacked,
    face f's D3D row r (row 0 at the top of the face) at Blender row f * H + r, so that
    ``nodes.sampling.cube`` addresses texels directly. Linear: an sRGB-space envmap (LDR,
    spec §2.14) is decoded per texel *before* filtering, as core.model does for cubes."""
    import bpy

    from ..core.model import srgb_to_linear

    if texture.cube_faces is None:
        raise ValueError(f"{texture.path}: not a cubemap")
    key = "cube|" + image_key(texture)
    for candidate in _images_by_key(bpy, key):
        return candidate
    faces = np.asarray(texture.cube_faces[frame % texture.cube_faces.shape[0]], dtype=np.float64)
    faces = np.nan_to_num(faces, nan=0.0, posinf=3.4e38, neginf=-3.4e38)  # as core.model's _finite_texture
    if texture.colour_space == "sRGB":
        faces = np.concatenate([srgb_to_linear(faces[..., :3]), faces[..., 3:]], axis=-1)
    n, h, w, _ = faces.shape
    name = ("cube " + image_name(texture))[-63:]
    img = bpy.data.images.new(name, width=w, height=n * h, alpha=True, float_buffer=True)
    img.colorspace_settings.name = "Non-Color"
    img["source_phong_colour_space"] = texture.colour_space
    img.alpha_mode = "CHANNEL_PACKED"
    if hasattr(img, "use_half_precision"):
        img.use_half_precision = False
    img.pixels.foreach_set(np.ascontiguousarray(faces.reshape(n * h, w, 4), dtype=np.float32).ravel())
    img.update()
    img[KEY] = key
    return img
