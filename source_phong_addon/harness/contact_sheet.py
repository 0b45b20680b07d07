"""A contact sheet PNG of renders: one tile per material, display-encoded over a grey card.

With labels and matplotlib (the command line's ``report`` extra) each tile is labelled under it
(harness/figures.py); otherwise the tiles are packed edge to edge and the caller lists them in
the same row-major order. Either way core.png writes the file.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..core.model import linear_to_srgb
from ..core.png import write_png

BACKGROUND = 0.18  # linear grey behind transparent pixels
COLUMNS = 5


def tile(beauty: np.ndarray) -> np.ndarray:
    """(H, W, 4) premultiplied linear -> (H, W, 3) sRGB in 0..1 over the grey card."""
    rgb = np.clip(beauty[..., :3], 0.0, None) + BACKGROUND * (1.0 - np.clip(beauty[..., 3:4], 0.0, 1.0))
    return linear_to_srgb(np.clip(rgb, 0.0, 1.0))


def contact_sheet(tiles: Sequence[np.ndarray], path: str | Path, columns: int = COLUMNS, gap: int = 4,
                  labels: Sequence[str] | None = None) -> Path:
    """Write the tiles (each (H, W, 3) sRGB 0..1, same size) in a grid to ``path`` (PNG), row-major in
    the order given (the command prints the same order with each material's accuracy line).
    ``labels`` (one per tile, e.g. the material and its error) are drawn when matplotlib imports."""
    from . import figures

    if not tiles:
        raise ValueError("contact sheet: no tiles")
    if labels is not None and len(labels) != len(tiles):
        raise ValueError(f"contact sheet: {len(labels)} labels for {len(tiles)} tiles")
    columns = max(1, min(columns, len(tiles)))
    if labels is not None and figures.available():
        figures.save(figures.contact_sheet(tiles, labels, columns), Path(path))
        return Path(path)
    h, w = tiles[0].shape[:2]
    rows = -(-len(tiles) // columns)
    sheet = np.full((rows * (h + gap) + gap, columns * (w + gap) + gap, 3), 0.1, dtype=np.float32)
    for i, t in enumerate(tiles):
        r, c = divmod(i, columns)
        y, x = gap + r * (h + gap), gap + c * (w + gap)
        sheet[y : y + h, x : x + w] = t[..., :3]
    return write_png(path, sheet)
