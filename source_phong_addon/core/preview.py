"""A material preview without a render: the engine model on an exact, ray-cast sphere.

The Source-exact node group renders the same picture as the model (both are spec §7; the render
tests compare them), so a preview computed here is what the viewport shows, for a few
milliseconds instead of a render.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from functools import cache

import numpy as np

from .ambient_cube import AmbientCube
from .lights import Light
from .model import evaluate, linear_to_srgb
from .params import SourceMaterial
from .scene import analytic_sphere
from .texture import Texture

# A key light above-left of the camera and a dim cool fill, in engine units; a grey-blue sky cube.
PREVIEW_LIGHTS = (
    Light("point", color=(6.0, 5.6, 5.0), position=(-2.0, -3.0, 2.5), attenuation=(0.0, 0.0, 1.0), name="key"),
    Light("directional", color=(0.15, 0.18, 0.25), direction=(-0.5, -0.3, 0.2), name="fill"),
)
_SIDE = (0.05, 0.05, 0.06)
PREVIEW_AMBIENT = AmbientCube((_SIDE, _SIDE, _SIDE, _SIDE, (0.12, 0.13, 0.16), (0.03, 0.03, 0.03)))  # +Z sky


def thumbnail(texture: Texture, limit: int = 128) -> Texture:
    """Every n-th texel up to ``limit`` per side: a preview needs no more, and the model's lookup
    tables are built per texel."""
    h, w = texture.pixels.shape[1:3]
    step = max(1, -(-max(h, w) // limit))
    if step == 1:
        return texture
    small = np.ascontiguousarray(texture.pixels[:1, ::step, ::step])
    faces = texture.cube_faces
    if faces is not None:
        faces = np.ascontiguousarray(faces[:1, :, ::step, ::step])
    return replace(texture, pixels=small, cube_faces=faces)


@cache
def _sphere(size: int):
    """The same G-buffer for every preview of a batch, frozen so no caller can change it."""
    gbuffer, camera = analytic_sphere(size, size)
    for value in vars(gbuffer).values():
        if isinstance(value, np.ndarray):
            value.flags.writeable = False
    return gbuffer, camera


def model_preview(material: SourceMaterial, textures: Mapping[str, Texture], size: int = 64) -> np.ndarray:
    """sRGB-encoded RGBA float32 (size, size, 4), row 0 at the BOTTOM (Blender's image order)."""
    gbuffer, camera = _sphere(size)
    small = {role: thumbnail(t) for role, t in textures.items()}
    result = evaluate(material, small, gbuffer, camera.position, PREVIEW_LIGHTS, PREVIEW_AMBIENT)
    coverage = gbuffer.coverage > 0.5
    rgb = linear_to_srgb(np.clip(result.rgb, 0.0, 1.0))
    rgba = np.zeros((size, size, 4), dtype=np.float32)
    rgba[..., :3] = np.where(coverage[..., None], rgb, 0.0)
    rgba[..., 3] = coverage
    return rgba[::-1].copy()
