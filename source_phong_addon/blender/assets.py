"""Mark the Source Phong node groups as assets, with previews, so artists can reuse them by hand."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ..core.params import SourceMaterial
from ..core.preview import model_preview
from ..core.texture import Texture

PREVIEW_SIZE = 64


def mark_group_asset(group: Any, material: SourceMaterial, textures: Mapping[str, Texture]) -> None:
    """Mark ``group`` as an asset (once) with a preview of the first material that uses it."""
    if group.asset_data is None:
        group.asset_mark()
        group.asset_data.description = (
            "Source engine VertexLitGeneric Phong (skin shader) in Source-exact mode; "
            f"first imported from {material.path}"
        )
        for tag in ("Source Phong", material.shader, material.profile):
            group.asset_data.tags.new(tag, skip_if_exists=True)
    if group.get("source_phong_preview"):
        return
    pixels = model_preview(material, textures, PREVIEW_SIZE)
    preview = group.preview_ensure()
    preview.image_size = (PREVIEW_SIZE, PREVIEW_SIZE)
    preview.image_pixels_float.foreach_set(np.ascontiguousarray(pixels, dtype=np.float32).ravel())
    group["source_phong_preview"] = material.path
