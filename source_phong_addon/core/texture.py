"""A decoded texture as the shader sees it, and how it is sampled at UVs.

Pixels are stored as decoded from the file (sRGB-encoded for base textures, raw data for the
others), float32, unpremultiplied RGBA, shape (frames, height, width, 4), row 0 = top of the
image as stored in the VTF (V = 0 at the top, as in the engine's D3D convention).

Cubemaps (VTF ENVMAP flag) also carry ``cube_faces``, float32 (frames, 6, H, W, 4) in the
Source face order right (+X), left (-X), back (+Y), front (-Y), up (+Z), down (-Z);
``pixels`` is then face 0 (a view, no copy).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .params import ColourSpace


@dataclass(frozen=True, eq=False)
class Texture:
    path: str  # normalised engine path, or the file path for loose images
    role: str
    colour_space: ColourSpace
    pixels: np.ndarray  # float32 (frames, H, W, 4)
    source_file: str = ""  # the file it was decoded from ("" for a stand-in)
    format: str = ""  # e.g. "DXT5", "RGBA16161616F", "PNG", "stand-in"
    clamp_s: bool = False  # VTF CLAMPS flag
    clamp_t: bool = False  # VTF CLAMPT flag
    stand_in: bool = False  # the engine's substitute for a missing texture
    flags: int = 0  # the raw VTF flags (0 for loose images and stand-ins)
    srgb: bool = False  # the VTF SRGB flag (0x40); informational: the role decides (spec §2.14)
    cube_faces: np.ndarray | None = None  # cubemaps: float32 (frames, 6, H, W, 4), see above

    @property
    def size(self) -> tuple[int, int]:
        return int(self.pixels.shape[2]), int(self.pixels.shape[1])

    @property
    def frames(self) -> int:
        return int(self.pixels.shape[0])

    @property
    def is_cubemap(self) -> bool:
        return self.cube_faces is not None


def solid(path: str, role: str, colour_space: ColourSpace, rgba: tuple[float, ...]) -> Texture:
    """A 1×1 stand-in (spec §1.1: flat normal 127,127,255 / alpha 1; white exponent)."""
    px = np.asarray(rgba, dtype=np.float32).reshape(1, 1, 1, 4)
    return Texture(path, role, colour_space, px, format="stand-in", stand_in=True)


def sample(texture: Texture, uv: np.ndarray, frame: int = 0) -> np.ndarray:
    """Bilinear lookup at ``uv`` (…, 2) with texel centres at (i + 0.5)/size, repeat wrap
    (or clamp per the VTF flags), as Blender's Image Texture node with Linear interpolation.

    UV follows Blender (v = 0 at the bottom); the stored image has row 0 at the top.
    Returns float64 (…, 4). Filters the values as stored: the shader's sampler decodes an sRGB
    texture per texel first (spec Q5; core.sampler.linear_texels), so sample a decoded copy to
    get what the model reads.
    """
    img = texture.pixels[frame % texture.frames].astype(np.float64)
    h, w = img.shape[:2]
    uv = np.asarray(uv, dtype=np.float64)
    x = uv[..., 0] * w - 0.5
    y = (1.0 - uv[..., 1]) * h - 0.5
    x0 = np.floor(x)
    y0 = np.floor(y)
    fx = (x - x0)[..., None]
    fy = (y - y0)[..., None]
    x0 = x0.astype(np.int64)
    y0 = y0.astype(np.int64)

    def wrap(i: np.ndarray, n: int, clamp: bool) -> np.ndarray:
        return np.clip(i, 0, n - 1) if clamp else np.mod(i, n)

    xa, xb = wrap(x0, w, texture.clamp_s), wrap(x0 + 1, w, texture.clamp_s)
    ya, yb = wrap(y0, h, texture.clamp_t), wrap(y0 + 1, h, texture.clamp_t)
    top = img[ya, xa] * (1 - fx) + img[ya, xb] * fx
    bottom = img[yb, xa] * (1 - fx) + img[yb, xb] * fx
    return top * (1 - fy) + bottom * fy
