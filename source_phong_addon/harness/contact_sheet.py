"""A contact sheet PNG of renders: one tile per material, display-encoded over a grey card."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..core.model import linear_to_srgb
from ..core.oiio import openimageio

BACKGROUND = 0.18  # linear grey behind transparent pixels
COLUMNS = 5


def tile(beauty: np.ndarray) -> np.ndarray:
    """(H, W, 4) premultiplied linear -> (H, W, 3) sRGB in 0..1 over the grey card."""
    rgb = np.clip(beauty[..., :3], 0.0, None) + BACKGROUND * (1.0 - np.clip(beauty[..., 3:4], 0.0, 1.0))
    return linear_to_srgb(np.clip(rgb, 0.0, 1.0))


def contact_sheet(tiles: Sequence[np.ndarray], path: str | Path, columns: int = COLUMNS, gap: int = 4) -> Path:
    """Write the tiles (each (H, W, 3) sRGB 0..1, same size) in a grid to ``path`` (PNG), row-major in
    the order given (the command prints the same order with each material's accuracy line)."""
    if not tiles:
        raise ValueError("contact sheet: no tiles")
    h, w = tiles[0].shape[:2]
    columns = max(1, min(columns, len(tiles)))
    rows = -(-len(tiles) // columns)
    sheet = np.full((rows * (h + gap) + gap, columns * (w + gap) + gap, 3), 0.1, dtype=np.float32)
    for i, t in enumerate(tiles):
        r, c = divmod(i, columns)
        y, x = gap + r * (h + gap), gap + c * (w + gap)
        sheet[y : y + h, x : x + w] = t[..., :3]
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    oiio = openimageio()
    if oiio is None:
        raise RuntimeError("OpenImageIO is needed to write the contact sheet")
    buf = oiio.ImageBuf(np.ascontiguousarray(sheet))
    if not buf.write(str(path), "uint8"):
        raise RuntimeError(f"{path}: {buf.geterror()}")
    return path
